"""Bit-for-bit regression: fixed-seed CPU training and evaluation give the stored numbers.

A change that means to leave behaviour alone (a refactor, a move, a rename) must pass this test unchanged. A
change that means to alter behaviour (a rule, a default, a recipe) regenerates the stored values in the same
commit, and says so:

    python tests/test_golden.py --write

For each case a tiny run (16 games, a 16-unit network, seed 7) is trained for 3 alternating phases of 2 PPO
iterations in this process, then its learned pursuers play its learned evader and the scripted ``ref:flee`` on 32
fixed scenarios. Stored per case (``tests/golden.json``): a SHA-256 of every tensor of the final checkpoint
(both sides' actor, critic and optimizer states, the opponent pool, the curriculum) and the evaluations'
end causes, capture times and delta-v, written with ``repr`` so that a change in the last bit shows.
"""

from __future__ import annotations

import hashlib
import json
import os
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


def run_case(task: str, tmp: str) -> dict:
    from pewarp.config import load_task
    from pewarp.evaluate import evaluate, load_policy
    from pewarp.selfplay.runner import SelfPlayRunner, load_checkpoint

    cfg = load_task(task, TRAIN + EXTRA.get(task, []))
    run = os.path.join(tmp, task)
    r = SelfPlayRunner(cfg, run, "cpu", num_games=16, seed=7, print_fn=lambda *a, **k: None)
    r.write_config()
    r.learn(phases=3, iterations=2)
    r.close()
    ck = load_checkpoint(run)
    kept = {k: ck[k] for k in ("algs", "pool", "curriculum", "iterations", "obs_dim", "critic_dim", "torch_rng")}
    out = {"checkpoint_sha256": tensor_digest(kept)}
    ecfg = load_task(task)
    p = load_policy(run, "pursuer", ecfg)
    for name in ("own", "ref:flee"):
        e = load_policy(run if name == "own" else name, "evader", ecfg)
        res = evaluate(ecfg, p, e, num_games=32, seed=99)
        s = res.summary
        out[f"eval_{name}"] = {"causes": np.bincount(res.cause, minlength=8).tolist(),
                               "capture_time": repr(s["capture_time"]), "dv_pursuers_all": repr(s["dv_pursuers_all"]),
                               "dv_evader": repr(s["dv_evader"]), "final_distance": repr(s["final_distance"])}
    return out


@pytest.mark.parametrize("task", CASES)
def test_fixed_seed_training_and_evaluation_match_the_stored_values(task, tmp_path):
    with open(GOLDEN) as f:
        stored = json.load(f)[task]
    got = run_case(task, str(tmp_path))
    assert got == stored, (f"{task}: training or evaluation changed; if that is meant, regenerate with "
                           f"`python tests/test_golden.py --write` and say why in the commit\n"
                           f"stored {json.dumps(stored, indent=1)}\ngot {json.dumps(got, indent=1)}")


if __name__ == "__main__":
    import tempfile

    if sys.argv[1:] != ["--write"]:
        sys.exit("usage: python tests/test_golden.py --write   (regenerates tests/golden.json)")
    sys.path.insert(0, os.path.dirname(HERE))
    with tempfile.TemporaryDirectory() as tmp:
        values = {task: run_case(task, tmp) for task in CASES}
    with open(GOLDEN, "w") as f:
        json.dump(values, f, indent=1)
        f.write("\n")
    print(f"wrote {GOLDEN}")
