"""League self-play: pool slots played in one batched call, exploiter phases, their schedule, pool and resume."""

from __future__ import annotations

import pytest
import torch

from pewarp.checkpoint import frozen
from pewarp.config import ConfigError, load_task
from pewarp.selfplay.pool import OpponentPool
from pewarp.checkpoint import load_checkpoint
from pewarp.selfplay.runner import SelfPlayRunner
from pewarp.selfplay.stacked import LoopPolicy, SlotPolicy, slot_rows

TINY = ["policy.hidden_dims=[16,8]", "train.num_steps_per_env=8", "ppo.num_mini_batches=1",
        "ppo.num_learning_epochs=1", "train.save_interval=1", "selfplay.warmup_iterations=2", "game.horizon=3000"]
QUIET = {"print_fn": lambda *a, **k: None}


def runner(extra=(), games=16, run_dir=None, seed=3):
    cfg = load_task("orbit_2v1", TINY + list(extra))
    return SelfPlayRunner(cfg, run_dir, "cpu", num_games=games, seed=seed, **QUIET)


def members(r, side, k):
    """k frozen actors of ``side`` with different random weights (and normalizer statistics)."""
    out = []
    for j in range(k):
        a = frozen(r.algs[side].get_policy())
        with torch.no_grad():
            for p in a.parameters():
                p.copy_(torch.randn_like(p) * 0.3)
            a.obs_normalizer._mean.normal_()
            a.obs_normalizer._std.uniform_(0.5, 2.0)
        out.append(a)
    return out


def test_slot_rows_cut_games_into_equal_slots_keeping_a_games_rows_together():
    games = torch.tensor([0, 2, 3, 5, 6, 7, 9])
    by_game = slot_rows(games, 3, 1)
    assert by_game.tolist() == [[0, 2, 3], [5, 6, 7], [9, -1, -1]]
    by_row = slot_rows(games, 3, 2)  # two pursuers per game: rows 2g, 2g + 1
    assert by_row.tolist() == [[0, 1, 4, 5, 6, 7], [10, 11, 12, 13, 14, 15], [18, 19, -1, -1, -1, -1]]


@pytest.mark.parametrize("side", ["pursuer", "evader"])
def test_slot_policy_equals_each_member_on_its_own_rows(side):
    """One batched call gives, row for row, what each member's own actor gives on its rows (float32 rounding), and
    zero on rows no slot holds; a member owning several slots plays all of them."""
    r = runner()
    acts = members(r, side, 3)
    obs = r.envs[side].get_observations()
    R = obs.batch_size[0]
    per = r.game.num_pursuers if side == "pursuer" else 1
    games = torch.tensor([g for g in range(16) if g % 5 != 0])  # games 0, 5, 10, 15 are an anchor's
    owner = [2, 0, 2, 1, 0]
    rows = slot_rows(games, len(owner), per)
    pol = SlotPolicy(acts[0], [a.state_dict() for a in acts], owner, rows)
    loop = LoopPolicy(acts, owner, rows)
    with torch.inference_mode():
        got, looped = pol(obs), loop(obs)
        for s, j in enumerate(owner):
            rr = rows[s][rows[s] >= 0]
            want = acts[j](obs[rr])
            torch.testing.assert_close(got[rr], want, rtol=1e-5, atol=1e-6)
            torch.testing.assert_close(looped[rr], want, rtol=1e-5, atol=1e-6)
    held = torch.zeros(R, dtype=torch.bool)
    held[rows[rows >= 0]] = True
    assert torch.all(got[~held] == 0) and held.sum() == len(games) * per


def test_slot_policy_samples_around_each_members_mean_with_its_std():
    r = runner()
    acts = members(r, "evader", 2)
    with torch.no_grad():
        acts[0].distribution.std_param.fill_(0.1)
        acts[1].distribution.std_param.fill_(0.4)
    obs = r.envs["evader"].get_observations()
    rows = slot_rows(torch.arange(16), 2, 1)
    pol = SlotPolicy(acts[0], [a.state_dict() for a in acts], [0, 1], rows)
    torch.manual_seed(0)
    with torch.inference_mode():
        mean = pol(obs)
        draws = torch.stack([pol(obs, stochastic_output=True) for _ in range(400)])
    noise = draws - mean
    assert noise[:, :8].std().item() == pytest.approx(0.1, rel=0.1)
    assert noise[:, 8:].std().item() == pytest.approx(0.4, rel=0.1)
    assert noise.mean().abs().item() < 0.02


def test_pool_slots_give_the_latest_main_its_share_and_the_rest_to_older_snapshots():
    pool = OpponentPool(16, 0.5, seed=1, sampling="pfsp")
    net = torch.nn.Linear(2, 2)
    with pytest.raises(RuntimeError, match="evader pool is empty"):
        pool.sample_slots("evader", 4)
    pool.add("evader", net, "init")
    assert pool.sample_slots("evader", 4) == [0, 0, 0, 0]  # alone, the latest owns every slot
    pool.add("evader", net, "x1", kind="exploiter")
    pool.add("evader", net, "phase2")
    pool.add("evader", net, "x3", kind="exploiter")
    assert pool.latest("evader") == 2  # the latest main snapshot, not the exploiter added after it
    assert pool.older("evader") == [0, 1, 3]
    pool.record("evader", 0, 50, 50)  # the learner always beats the initial policy: PFSP almost never draws it
    draws = [pool.sample_slots("evader", 10) for _ in range(200)]
    assert all(d[:5] == [2] * 5 for d in draws)  # round(0.5 x 10) slots for the latest
    rest = [x for d in draws for x in d[5:]]
    assert rest.count(0) < 0.02 * len(rest) and rest.count(1) > 0.3 * len(rest) and rest.count(3) > 0.3 * len(rest)


def test_schedule_inserts_exploiter_phases_after_the_phases_they_exploit():
    r = runner(["selfplay.exploiter_iterations=3"])
    assert r.schedule(4, 2) == [("warm-up", 2, 1.0), ("exploiter:evader", 3, 0.0), ("evader", 2, 0.5),
                                ("pursuer", 2, 0.5), ("exploiter:evader", 3, 0.0), ("evader", 2, 0.5),
                                ("pursuer", 2, 0.5)]  # none after the last pursuer phase: nobody would meet it
    r = runner(["selfplay.exploiter_iterations=3", "selfplay.exploiter_every=2", "selfplay.exploiter_sides=[pursuer]"])
    assert r.schedule(6, 2) == [("warm-up", 2, 1.0), ("evader", 2, 0.5), ("pursuer", 2, 0.5), ("evader", 2, 0.5),
                                ("exploiter:pursuer", 3, 0.0), ("pursuer", 2, 0.5), ("evader", 2, 0.5),
                                ("pursuer", 2, 0.5)]
    assert runner().schedule(2, 2) == [("warm-up", 2, 1.0), ("evader", 2, 0.5), ("pursuer", 2, 0.5)]


def test_exploiter_and_pool_slot_keys_are_validated():
    with pytest.raises(ConfigError, match="selfplay.exploiter_iterations.*alternating"):
        load_task("orbit_2v1", ["selfplay.exploiter_iterations=5", "selfplay.mode=simultaneous"])
    with pytest.raises(ConfigError, match="selfplay.exploiter_sides.*unknown name .referee.: valid are pursuer, evader"):
        load_task("orbit_2v1", ["selfplay.exploiter_sides=[referee]"])
    with pytest.raises(ConfigError, match="selfplay.pool_slots"):
        load_task("orbit_2v1", ["selfplay.pool_slots=0"])


def test_exploiter_trains_against_the_main_policy_alone_and_joins_the_pool():
    """The exploiter phase leaves both main learners untouched, plays every game against the pursuers' latest main
    snapshot (no anchors), and its result joins the evader pool as an exploiter with the main pursuers' outcomes
    against it over its last quarter; the next main pursuer phase plays the pool in its slots."""
    r = runner(["selfplay.exploiter_iterations=2", "selfplay.pool_slots=4", "selfplay.latest_prob=0.5",
                "selfplay.opponent_sampling=pfsp"])
    plays, weights = [], {}
    orig = r.opponent_fn

    def spy(side, anchors=None, slots=None):
        plays.append((r.phase, side, len(anchors or []), slots))
        return orig(side, anchors, slots)

    def copy(alg):
        return {k: v.clone() for k, v in alg.get_policy().state_dict().items()}

    def callback(run, row):
        if len(run.history) in (2, 4):  # the end of the warm-up, the end of the exploiter phase
            weights[len(run.history)] = {s: copy(run.algs[s]) for s in ("pursuer", "evader")}

    r.opponent_fn = spy
    r.learn(phases=2, iterations=2, callback=callback)  # warm-up, exploiter, evader, pursuer
    assert [h["phase"] for h in r.history] == [0, 0, 1, 1, 2, 2, 3, 3]
    assert [h[h["sides"][0]]["exploiter"] for h in r.history] == [False, False, True, True, False, False, False, False]
    assert r.exploiter_iterations == {"pursuer": 0, "evader": 2}
    same = [all(torch.equal(weights[2][s][k], weights[4][s][k]) for k in weights[2][s]) for s in ("pursuer", "evader")]
    assert same == [True, True]  # neither main learner moved during the exploiter phase
    assert (1, "pursuer", 0, None) in plays  # its opponent: one snapshot, every game, no anchors
    latest = r.pool.snapshots["pursuer"][1]  # the warm-up's pursuers, the snapshot the exploiter played
    assert latest["tag"] == "warmup" and all(torch.equal(latest["state"][k], weights[2]["pursuer"][k])
                                             for k in latest["state"])
    kinds = [(s["tag"], s.get("kind", "main")) for s in r.pool.snapshots["evader"]]
    assert kinds == [("init", "main"), ("exploiter1", "exploiter"), ("phase2", "main")]
    assert r.pool.snapshots["evader"][1].get("games", 0) > 0  # its PFSP prior
    slot_plays = [p for p in plays if p[0] == 3]  # the main pursuers: the evader pool on 4 slots beside the anchors
    assert slot_plays and slot_plays[0][1] == "evader" and slot_plays[0][2] == 3 and slot_plays[0][3] is not None


def test_the_curriculum_holds_during_an_exploiter_phase():
    r = runner(["selfplay.exploiter_iterations=3", "curriculum.until=1.0"])
    r.learn(phases=2, iterations=2)
    L = [h["curriculum"]["L"] for h in r.history]
    labels = [h["phase"] for h in r.history]
    assert labels == [0, 0, 1, 1, 1, 2, 2, 3, 3]  # warm-up, exploiter, evader, pursuer
    # progress = main iterations done / 6 before each iteration: 0, 1, then 2 through the exploiter phase and the
    # evader's first iteration, 3, 4, 5
    assert L[0] > L[1] > L[2] == L[3] == L[4] == L[5] > L[6] > L[7] > L[8]
    c = r.cfg["curriculum"]["L"]
    assert L[2] == pytest.approx(c[0] + (c[1] - c[0]) * 2 / 6, rel=1e-6)


def test_resume_inside_an_exploiter_phase_continues_that_exploiter(tmp_path):
    """A run killed inside an exploiter phase resumes with the same exploiter (its weights and optimizer) and ends
    with the checkpoint an uninterrupted run writes."""
    extra = ["selfplay.exploiter_iterations=3", "selfplay.pool_slots=4", "selfplay.opponent_sampling=pfsp"]
    whole = runner(extra, run_dir=str(tmp_path / "whole"))
    whole.learn(phases=2, iterations=2)
    lines = []

    def killer(*a, **k):
        lines.append(a[0])
        if len(lines) == 4:  # warm-up 2, exploiter iteration 2 of 3
            raise KeyboardInterrupt

    cfg = load_task("orbit_2v1", TINY + extra)
    cut = SelfPlayRunner(cfg, str(tmp_path / "cut"), "cpu", num_games=16, seed=3, print_fn=killer)
    with pytest.raises(KeyboardInterrupt):
        cut.learn(phases=2, iterations=2)
    ck = load_checkpoint(str(tmp_path / "cut"))
    assert (ck["phase"], ck["iter_in_phase"]) == (1, 2) and ck["exploiter"]["side"] == "evader"
    again = SelfPlayRunner.resume(str(tmp_path / "cut"), "cpu", **QUIET)
    assert again.exploiter is not None
    saved = ck["exploiter"]["alg"]["actor_state_dict"]
    now = again.exploiter["alg"].get_policy().state_dict()
    assert all(torch.equal(saved[k], now[k]) for k in saved)
    again.learn(phases=2, iterations=2)
    assert again.exploiter is None
    assert [s["tag"] for s in again.pool.snapshots["evader"]] == [s["tag"] for s in whole.pool.snapshots["evader"]]
    assert again.exploiter_iterations == whole.exploiter_iterations == {"pursuer": 0, "evader": 3}
