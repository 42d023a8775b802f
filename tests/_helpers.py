"""Helpers that several test files share (imported as ``_helpers``: pytest puts tests/ on ``sys.path``).

* ``Life``: one ``train/run.py`` process whose stdout lines a thread collects (SIGKILL and resume tests).
* ``train_tiny_run``: a tiny orbit_2v1 run trained in this process (league and exploitability tests).
* ``eval_cli``: ``train/eval.py``'s ``main()`` in this process, its exit status and stderr lines.
* ``assert_identical``: two nested states (checkpoints, summaries) equal bit for bit.
* ``play_random``: step a Game with seeded random actions of both sides.
"""

from __future__ import annotations

import math
import os
import re
import signal
import subprocess
import sys
import threading
import time

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
PROGRESS = re.compile(r"\((\d+)/(\d+)\) \|")
"""The runner's progress line: ``(done/total) |``."""

TINY_RUN = ["policy.hidden_dims=[8]", "train.num_steps_per_env=4", "ppo.num_mini_batches=1",
            "ppo.num_learning_epochs=1", "selfplay.warmup_iterations=0"]
"""The overrides of ``train_tiny_run``'s task."""


class Life:
    """One train/run.py process whose stdout lines are collected by a thread."""

    def __init__(self, args: list[str], cwd: str):
        env = {**os.environ, "PYTHONPATH": REPO, "OMP_NUM_THREADS": "1"}
        self.p = subprocess.Popen([sys.executable, "-u", os.path.join(REPO, "train", "run.py")] + args, cwd=cwd,
                                  env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        self.lines: list[str] = []
        self.t = threading.Thread(target=self._read, daemon=True)
        self.t.start()

    def _read(self):
        for line in self.p.stdout:
            self.lines.append(line)

    def done(self) -> list[int]:
        """The iterations the process reported done, in the order of its progress lines."""
        return [int(m.group(1)) for ln in list(self.lines) if (m := PROGRESS.search(ln))]

    def wait_for_progress(self, timeout: float = 120.0) -> None:
        t0 = time.monotonic()
        while not self.done():
            if self.p.poll() is not None or time.monotonic() - t0 > timeout:
                self.t.join(5)
                raise AssertionError(f"no training progress (rc {self.p.poll()}):\n{''.join(self.lines)}"
                                     f"{self.p.stderr.read()}")
            time.sleep(0.005)

    def wait(self, timeout: float = 240.0) -> int:
        rc = self.p.wait(timeout)
        self.t.join(30)
        return rc

    def kill(self) -> None:
        self.p.send_signal(signal.SIGKILL)
        self.p.wait(30)
        self.t.join(30)
        self.p.stderr.close()


def train_tiny_run(run: str, phases: int):
    """Train a tiny orbit_2v1 run (8 games, seed 1, ``TINY_RUN``) in ``run`` for ``phases`` phases of one
    iteration each; returns the (closed) runner."""
    from pewarp.config import load_task
    from pewarp.selfplay.runner import SelfPlayRunner

    cfg = load_task("orbit_2v1", TINY_RUN)
    r = SelfPlayRunner(cfg, run, "cpu", num_games=8, seed=1, print_fn=lambda *a, **k: None)
    r.write_config()
    r.learn(phases=phases, iterations=1)
    r.close()
    return r


def eval_cli(capsys, *args):
    """train/eval.py's main() in this process: (exit status, stderr lines)."""
    from train.eval import main

    capsys.readouterr()
    rc = main(list(args))
    return rc, [ln for ln in capsys.readouterr().err.splitlines() if ln.strip()]


def assert_identical(a, b, where: str = "state", skip: tuple = ()) -> None:
    """``a`` and ``b`` identical: tensors bit for bit (dtype too), containers key by key (the keys in ``skip`` not
    compared), NaN equal to NaN, everything else by ``==``."""
    import torch

    if isinstance(a, torch.Tensor):
        assert isinstance(b, torch.Tensor) and a.dtype == b.dtype and torch.equal(a, b), where
    elif isinstance(a, dict):
        assert set(a) == set(b), (where, set(a) ^ set(b))
        for k in a:
            if k not in skip:
                assert_identical(a[k], b[k], f"{where}[{k!r}]", skip)
    elif isinstance(a, (list, tuple)):
        assert len(a) == len(b), where
        for i, (x, y) in enumerate(zip(a, b)):
            assert_identical(x, y, f"{where}[{i}]", skip)
    elif isinstance(a, float) and math.isnan(a):
        assert isinstance(b, float) and math.isnan(b), where
    else:
        assert a == b, (where, a, b)


def play_random(game, steps: int, seed: int = 1):
    """Step ``game`` ``steps`` times with standard-normal actions of both sides from a torch generator seeded with
    ``seed`` (some games end and restart); returns the generator, for draws that follow."""
    import torch

    gen = torch.Generator().manual_seed(seed)
    G, n = game.num_games, game.num_pursuers
    for _ in range(steps):
        game.set_actions("pursuer", torch.randn(G * n, 3, generator=gen))
        game.set_actions("evader", torch.randn(G, 3, generator=gen))
        game.step()
    return gen


def still_evader_capture_rate(actor) -> float:
    """The client tests' yardstick: the capture rate of the deterministic ``actor`` (its mean action, clamped to
    [-1, 1]) over the first 256 orbit_2v1 pursuer rows whose game ended, against a still evader (ref:idle) a quarter
    of the way through the curriculum (zero thrust captures about 40% there: the start's drift brings some in)."""
    import torch

    from pewarp.interop import OneSideVectorEnv

    env = OneSideVectorEnv("orbit_2v1", opponent="ref:idle", num_games=128, array_type="torch", seed=7,
                           cone="curriculum")
    env.game.curriculum.set_progress(0.25)
    obs, _ = env.reset(seed=7)
    ends = captures = 0
    for _ in range(3000):
        with torch.no_grad():
            obs, _, _, _, info = env.step(actor(obs).clamp(-1, 1))
        if "cause" in info:
            ends += int(info["_cause"].sum())
            captures += int((info["cause"] == "capture").sum())
        if ends >= 256:
            break
    assert ends >= 256
    return captures / ends


def sync() -> None:
    """Wait for all GPU work: every Game has its own stream and torch's current stream is the last Game's, so a test
    that holds several Games orders its host reads and writes explicitly."""
    import torch
    import warp as wp

    if wp.is_cuda_available():
        torch.cuda.synchronize()
        wp.synchronize()


def host(t):
    """float64 host copy of a torch tensor (after ``sync``)."""
    import numpy as np

    sync()
    return t.detach().cpu().numpy().astype(np.float64)


def assign(view, x) -> None:
    """Write the array ``x`` into the torch view ``view`` (float32, on its device), ordered by ``sync``."""
    import torch

    sync()
    view.copy_(torch.tensor(x, dtype=torch.float32, device=view.device))
    sync()
