"""Prioritized fictitious self-play (selfplay.opponent_sampling: pfsp): the pool draws older snapshots by the
learner's win rate against them, and the runner records those outcomes from the games of each phase."""

from __future__ import annotations

import collections

import pytest
import torch

from pewarp.config import ConfigError, load_task
from pewarp.selfplay.pool import OpponentPool


def actor(value: float) -> torch.nn.Module:
    m = torch.nn.Linear(2, 1)
    with torch.no_grad():
        m.weight.fill_(value)
    return m


def test_pfsp_draws_older_snapshots_in_proportion_to_one_minus_the_win_rate_squared():
    pool = OpponentPool(8, latest_prob=0.25, seed=5, sampling="pfsp")
    for k in range(4):
        pool.add("evader", actor(k), f"s{k}")
    # the pursuers beat s0 in 98 of 98 games, s1 in 8 of 98, s2 never played; s3 is the latest
    pool.record("evader", 0, 98, 98)
    pool.record("evader", 1, 4, 48)
    pool.record("evader", 1, 4, 50)  # outcomes add up over phases
    assert pool.snapshots["evader"][1]["games"] == 98 and pool.snapshots["evader"][1]["wins"] == 8
    # independent arithmetic: x = (wins + 1) / (games + 2), weight (1 - x)^2
    w = [(1 - 99 / 100) ** 2, (1 - 9 / 100) ** 2, (1 - 1 / 2) ** 2]
    older = [(1 - 0.25) * wi / sum(w) for wi in w]
    expect = older + [0.25]
    N = 40000
    counts = collections.Counter(pool.sample("evader") for _ in range(N))
    for i, p in enumerate(expect):
        assert abs(counts[i] / N - p) < 4 * (p * (1 - p) / N) ** 0.5 + 1e-3, (i, counts[i] / N, p)
    assert counts[0] / N < 0.001  # a snapshot always beaten almost never comes back


def test_latest_sampling_is_unchanged_by_recorded_outcomes():
    """The default draws older snapshots uniformly, whatever was recorded (and the same sequence as before)."""
    a, b = OpponentPool(8, 0.5, seed=9), OpponentPool(8, 0.5, seed=9)
    for k in range(4):
        a.add("pursuer", actor(k), f"s{k}")
        b.add("pursuer", actor(k), f"s{k}")
    a.record("pursuer", 0, 50, 50)
    assert [a.sample("pursuer") for _ in range(300)] == [b.sample("pursuer") for _ in range(300)]


def test_the_key_is_validated_with_its_reason():
    assert load_task("orbit_2v1")["selfplay"]["opponent_sampling"] == "latest"
    assert load_task("orbit_2v1", ["selfplay.opponent_sampling=pfsp"])["selfplay"]["opponent_sampling"] == "pfsp"
    with pytest.raises(ConfigError, match="opponent_sampling.*must be one of latest, pfsp"):
        load_task("orbit_2v1", ["selfplay.opponent_sampling=elo"])
    from pewarp.config import schema_field

    assert "(1 - x)^2" in schema_field("selfplay.opponent_sampling", "test").doc
    with pytest.raises(ValueError, match="valid are latest, pfsp"):
        OpponentPool(4, 0.5, sampling="uniform")


TINY = ["policy.hidden_dims=[8]", "train.num_steps_per_env=8", "ppo.num_mini_batches=1", "ppo.num_learning_epochs=1",
        "selfplay.warmup_iterations=0", "selfplay.opponent_sampling=pfsp", "selfplay.latest_prob=0.5",
        "game.horizon=3000"]  # 5-decision games: several end in every rollout


@pytest.mark.parametrize("anchor_prob", [0.0, 0.5])
def test_runner_records_each_phase_outcomes_against_its_snapshot(anchor_prob):
    """Without anchors, what the pool records for a phase is exactly what the engine's own statistics counted over
    that phase's iterations (games ended; the learner's wins: captures plus the evader's faults for the pursuers);
    with anchors, only the games against the snapshot count (fewer, and more than none)."""
    from pewarp.selfplay.runner import SelfPlayRunner

    cfg = load_task("orbit_2v1", TINY + [f"selfplay.anchor_prob={anchor_prob}"])
    r = SelfPlayRunner(cfg, None, "cpu", num_games=16, seed=2, print_fn=lambda *a, **k: None)
    recorded = []
    orig = r.pool.record
    r.pool.record = lambda side, i, w, g: (recorded.append((side, i, w, g)), orig(side, i, w, g))
    r.learn(phases=3, iterations=2)
    assert [x[0] for x in recorded] == ["evader", "pursuer", "evader"]  # the opponents of pursuer, evader, pursuer
    for k, (side, idx, wins, games) in enumerate(recorded):
        rows = [h for h in r.history if h["phase"] == k]
        ended = sum(h["stats"]["games"] for h in rows)
        learner = rows[0]["sides"][0]
        if learner == "pursuer":
            won = sum(h["stats"]["games"] * (h["stats"]["success_rate"] + h["stats"]["rate_keepin"]
                                             + h["stats"]["rate_evader_crash"]) for h in rows)
            low = won
        else:  # a collision with the evader is a win for neither: between the two counts
            low = sum(h["stats"]["games"] * (h["stats"]["rate_timeout"] + h["stats"]["rate_pursuer_crash"]) for h in rows)
            won = low + sum(h["stats"]["games"] * h["stats"]["rate_collision"] for h in rows)
        if anchor_prob == 0.0:
            assert games == round(ended) and round(low) <= wins <= round(won), (k, wins, games, low, won, ended)
        else:
            assert 0 < games < ended
    snaps = r.pool.snapshots["evader"]
    assert sum(s.get("games", 0) for s in snaps) == recorded[0][3] + recorded[2][3]
