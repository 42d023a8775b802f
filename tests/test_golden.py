"""Bit-for-bit regression: fixed-seed CPU training and evaluation give the stored numbers.

A change that means to leave behaviour alone (a refactor, a move, a rename) must pass this test unchanged. A
change that means to alter behaviour (a rule, a default, a recipe) regenerates the stored values in the same
commit, and says so:

    python tests/test_golden.py --write

For each case a tiny run (16 games, a 16-unit network, seed 7) is trained for 3 alternating phases of 2 PPO
iterations in this process, then its learned pursuers play its learned evader and the scripted ``ref:flee``, and
the scripted ``ref:guidance`` plays ``ref:flee`` (games that end by every rule the engine has, without a learner),
on 32 fixed scenarios. Stored per case (``tests/golden.json``): a SHA-256 per group of the final checkpoint (each
side's actor, critic and optimizer, the opponent pool, the curriculum, the counters and RNG) and the evaluations'
end causes, capture times and delta-v, written with ``repr`` so that a change in the last bit shows.

Float results are bit-identical only on one platform: torch's CPU kernels pick their vector instructions (AVX2,
AVX-512) at run time, and sums change in the last bits with them. So the file records the platform it was made on
(versions, CPU); on that platform every digest and number must match exactly, on another the end causes must match
exactly and the numbers to a relative 1e-3, the digests being reported, not compared.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import platform
import sys

import numpy as np
import pytest
import torch

HERE = os.path.dirname(os.path.abspath(__file__))
GOLDEN = os.path.join(HERE, "golden.json")
CASES = ("orbit_2v1", "drone_2v1_obstacles")
TRAIN = ["policy.hidden_dims=[16]", "train.num_steps_per_env=4", "ppo.num_mini_batches=2",
         "ppo.num_learning_epochs=2", "selfplay.warmup_iterations=1", "selfplay.anchor_prob=0.5",
         "curriculum.by=games", "curriculum.episodes=50"]
EXTRA = {"drone_2v1_obstacles": ["selfplay.imitation_iterations=2", "selfplay.imitation_dagger_iterations=1",
                                 "game.horizon=3.0"]}
"""Tiny, but through the paths a full run takes: a warm-up iteration, scripted anchors, the curriculum, and for
the drone the imitation stage (cloning with a DAgger rollout) and the teacher loss of its task file, with games of 15
decisions so that they end (captures, crashes, time-outs) inside the tiny rollouts."""


def tensor_digest(tree) -> str:
    """SHA-256 over every tensor and number of a nested checkpoint, in key order (paths and clocks left out)."""
    h = hashlib.sha256()

    def walk(x, where):
        if isinstance(x, torch.Tensor):
            t = x.detach().cpu().contiguous()
            h.update(f"{where}:{t.dtype}:{tuple(t.shape)}".encode())
            h.update(t.numpy().tobytes())
        elif isinstance(x, dict):
            for k in sorted(x, key=str):
                walk(x[k], f"{where}/{k}")
        elif isinstance(x, (list, tuple)):
            for i, v in enumerate(x):
                walk(v, f"{where}[{i}]")
        elif isinstance(x, (int, float, bool, str)) or x is None:
            h.update(f"{where}={x!r}".encode())

    walk(tree, "")
    return h.hexdigest()


GROUPS = {"pursuer_actor": ("algs", "pursuer", "actor_state_dict"), "pursuer_critic": ("algs", "pursuer", "critic_state_dict"),
          "pursuer_optimizer": ("algs", "pursuer", "optimizer_state_dict"),
          "evader_actor": ("algs", "evader", "actor_state_dict"), "evader_critic": ("algs", "evader", "critic_state_dict"),
          "evader_optimizer": ("algs", "evader", "optimizer_state_dict"), "pool": ("pool",), "curriculum": ("curriculum",),
          "counters": ("iterations", "obs_dim", "critic_dim"), "torch_rng": ("torch_rng",)}
"""The checkpoint's groups, each digested on its own so that a failure names what moved."""


def platform_record() -> dict:
    """What float results depend on: the versions of the numeric stack and the CPU's vector instructions."""
    import warp as wp

    flags = set()
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("flags"):
                    flags = set(line.split(":", 1)[1].split())
                    break
    except OSError:
        pass
    return {"python": platform.python_version(), "torch": torch.__version__, "warp": wp.__version__,
            "numpy": np.__version__, "machine": platform.machine(),
            "cpu_isa": sorted(f for f in flags if f in ("avx", "avx2", "fma", "avx512f", "avx512_bf16", "amx_tile")),
            "torch_cpu_capability": torch.backends.cpu.get_cpu_capability()}


def _group(ck: dict, path: tuple):
    if len(path) > 1 and path[0] != "algs":
        return {k: ck[k] for k in path}
    x = ck
    for k in path:
        x = x[k]
    return x


def run_case(task: str, tmp: str) -> dict:
    from pewarp.config import load_task
    from pewarp.evaluate import evaluate, load_policy
    from pewarp.checkpoint import load_checkpoint
    from pewarp.selfplay.runner import SelfPlayRunner

    cfg = load_task(task, TRAIN + EXTRA.get(task, []))
    run = os.path.join(tmp, task)
    r = SelfPlayRunner(cfg, run, "cpu", num_games=16, seed=7, print_fn=lambda *a, **k: None)
    r.write_config()
    r.learn(phases=3, iterations=2)
    r.close()
    ck = load_checkpoint(run)
    out = {"checkpoint": {name: tensor_digest(_group(ck, path)) for name, path in GROUPS.items()}}
    ecfg = load_task(task)
    for key, pursuer, evader in (("eval_own", run, run), ("eval_ref:flee", run, "ref:flee"),
                                 ("eval_guidance_flee", "ref:guidance", "ref:flee")):
        res = evaluate(ecfg, load_policy(pursuer, "pursuer", ecfg), load_policy(evader, "evader", ecfg),
                       num_games=32, seed=99)
        s = res.summary
        out[key] = {"causes": np.bincount(res.cause, minlength=8).tolist(),
                               "capture_time": repr(s["capture_time"]), "dv_pursuers_all": repr(s["dv_pursuers_all"]),
                               "dv_evader": repr(s["dv_evader"]), "final_distance": repr(s["final_distance"])}
    return out


def differences(stored: dict, got: dict, exact: bool) -> list[str]:
    """What differs between two cases' values: every digest group and number (exact), or, across platforms, the end
    causes exactly and the numbers to a relative 1e-3 (digests not compared)."""
    out = []
    if exact:
        out += [f"checkpoint group {k} moved" for k in stored["checkpoint"] if got["checkpoint"].get(k) != stored["checkpoint"][k]]
    for ev in (k for k in stored if k.startswith("eval_")):
        for key, want in stored[ev].items():
            have = got[ev][key]
            if key == "causes" or exact:
                same = have == want
            else:
                a, b = float(have), float(want)
                same = (math.isnan(a) and math.isnan(b)) or math.isclose(a, b, rel_tol=1e-3, abs_tol=1e-9)
            if not same:
                out.append(f"{ev}.{key}: stored {want}, got {have}")
    return out


@pytest.mark.parametrize("task", CASES)
def test_fixed_seed_training_and_evaluation_match_the_stored_values(task, tmp_path):
    with open(GOLDEN) as f:
        golden = json.load(f)
    stored, made_on, here = golden["cases"][task], golden["platform"], platform_record()
    exact = made_on == here
    got = run_case(task, str(tmp_path))
    moved = differences(stored, got, exact)
    where = "this platform" if exact else f"another platform (stored on {made_on}, running on {here}: compared to 1e-3)"
    assert not moved, (f"{task} on {where}: training or evaluation changed: {'; '.join(moved)}. If that is meant, "
                       f"regenerate with `python tests/test_golden.py --write` and say why in the commit")


if __name__ == "__main__":
    import tempfile

    if sys.argv[1:] != ["--write"]:
        sys.exit("usage: python tests/test_golden.py --write   (regenerates tests/golden.json)")
    sys.path.insert(0, os.path.dirname(HERE))
    with tempfile.TemporaryDirectory() as tmp:
        values = {"platform": platform_record(), "cases": {task: run_case(task, tmp) for task in CASES}}
    with open(GOLDEN, "w") as f:
        json.dump(values, f, indent=1)
        f.write("\n")
    print(f"wrote {GOLDEN}")
