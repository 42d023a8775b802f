"""The PettingZoo parallel-loop PPO example of docs/interop.md (``<!-- pettingzoo-example -->``) learns."""

from __future__ import annotations

import os
import re

import pytest
import torch

pytest.importorskip("pettingzoo")
pytest.importorskip("gymnasium")

from _helpers import still_evader_capture_rate  # noqa: E402

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def example_code() -> str:
    text = open(os.path.join(REPO, "docs", "interop.md")).read()
    m = re.search(r"<!-- pettingzoo-example -->\s*```python\n(.*?)```", text, re.S)
    assert m, "docs/interop.md lost its PettingZoo example"
    code = m.group(1)
    for part in ("NUM_GAMES = ", "ITERATIONS = ", "PROGRESS = 0.25", 'ParallelGameBatch("orbit_2v1", num_games=',
                 'cone="curriculum"', "env.game.curriculum.set_progress(PROGRESS)", "while any(env.agents)"):
        assert part in code, part
    return code


def actor_after(code: str, iterations: int, seed: int = 0):
    """The example's ``actor`` after ``iterations`` PPO iterations (torch seeded with ``seed``)."""
    lines = []
    torch.manual_seed(seed)
    ns = {"print": lambda *a, **k: lines.append(" ".join(map(str, a)))}
    exec(compile(re.sub(r"ITERATIONS = \d+", f"ITERATIONS = {iterations}", code), "docs/interop.md", "exec"), ns)
    assert len(lines) == iterations and all(s.startswith(f"iteration {i}: ") for i, s in enumerate(lines)), lines
    return ns["actor"]


def test_pettingzoo_loop_example_learns_to_capture_a_still_evader():
    """The PettingZoo parallel loop of docs/interop.md, as written (64 games played to their end per iteration, the
    pursuers sharing one actor and critic, the evader sent zero actions, progress 0.25), 20 iterations, torch seeded:
    it learns. Its deterministic actor, scored through ``OneSideVectorEnv`` against ref:idle at the same progress
    over the first 256 pursuer rows whose game ended, captures at least 90% of them, where pursuers that do not
    thrust capture under 60% and the same actor before training under half. Measured on the 2-core CPU
    (OMP_NUM_THREADS=1, beside other jobs): 100%, 40% and 19%; torch seeds 0 and 1 both 100% at 20 iterations
    (first 100% after 14 and 12 iterations, steadily from 14 and 15; seeds 2 to 4 also 100%); the test about 25 s."""
    code = example_code()
    still = still_evader_capture_rate(lambda obs: torch.zeros(obs.shape[0], 3))
    before, after = still_evader_capture_rate(actor_after(code, 0)), still_evader_capture_rate(actor_after(code, 20))
    assert still < 0.6 and before < 0.5 and after >= 0.9, (still, before, after)
