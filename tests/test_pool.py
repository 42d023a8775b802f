"""Opponent pool: eviction keeps the newest snapshot always and the initial policy where the size allows."""

from __future__ import annotations

import pytest
import torch

from pewarp.config import load_task
from pewarp.selfplay.pool import OpponentPool


def actor(value: float) -> torch.nn.Module:
    m = torch.nn.Linear(2, 1)
    with torch.no_grad():
        m.weight.fill_(value)
        m.bias.fill_(value)
    return m


@pytest.mark.parametrize("size,kept", [
    (1, ["phase19"]),  # the latest snapshot alone: the opponent follows the learner
    (2, ["init", "phase19"]),  # the initial yardstick and the latest
    (16, ["init"] + [f"phase{k}" for k in range(5, 20)]),  # the yardstick and the 15 latest
])
def test_eviction_keeps_the_newest_and_the_initial_policy_where_it_fits(size, kept):
    pool = OpponentPool(size, latest_prob=0.8, seed=3)
    pool.add("pursuer", actor(-1.0), "init")
    for k in range(20):
        pool.add("pursuer", actor(float(k)), f"phase{k}")
        tags = [s["tag"] for s in pool.snapshots["pursuer"]]
        assert len(tags) == min(size, k + 2)
        assert tags[-1] == f"phase{k}", "the snapshot just added must stay"
        if size >= 2:
            assert tags[0] == "init"
    assert [s["tag"] for s in pool.snapshots["pursuer"]] == kept
    # the latest snapshot is what the pool gives with probability latest_prob (always at size 1), with its weights
    picks = [pool.sample("pursuer") for _ in range(200)]
    latest = len(kept) - 1
    if size == 1:
        assert set(picks) == {0}
    else:
        assert 0.7 < picks.count(latest) / len(picks) < 0.9 and set(picks) <= set(range(len(kept)))
    target = actor(0.0)
    assert pool.load_into("pursuer", latest, target) == "phase19"
    assert torch.all(target.weight == 19.0)
    assert pool.snapshots["evader"] == []


def test_pool_size_one_opponent_follows_the_trained_side():
    """selfplay.pool_size 1: after the pursuers' phase, the evader trains against that phase's pursuers
    (not the initial ones, which the pool used to keep forever)."""
    from pewarp.selfplay.runner import SelfPlayRunner

    cfg = load_task("orbit_2v1", ["policy.hidden_dims=[8]", "train.num_steps_per_env=4", "ppo.num_mini_batches=1",
                                  "ppo.num_learning_epochs=1", "selfplay.pool_size=1",
                                  "selfplay.warmup_iterations=0"])
    r = SelfPlayRunner(cfg, None, "cpu", num_games=4, seed=1, print_fn=lambda *a, **k: None)
    r.learn(phases=2, iterations=1)
    assert [s["tag"] for s in r.pool.snapshots["pursuer"]] == ["phase0"]
    assert [s["tag"] for s in r.pool.snapshots["evader"]] == ["phase1"]
    trained = r.algs["pursuer"].get_policy().state_dict()
    faced = r.opponents["pursuer"].state_dict()  # the pursuers the evader played in phase 2
    for k, v in trained.items():
        assert torch.equal(faced[k], v.cpu()), k
