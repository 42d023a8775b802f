"""Ratings over a league (pewarp/league.py, train/eval.py --league): scripted policies of known order get ratings
in that order, the batched league plays exactly the games of separate evaluations, references are fixed anchors,
and the snapshots of a run are rated over training."""

from __future__ import annotations

import os

import numpy as np
import pytest
import torch

from pewarp import evaluate as E
from pewarp import league as L
from pewarp.config import load_task
from pewarp.game import kernels as K
from pewarp.game import outcome as O

from _helpers import eval_cli as cli
from _helpers import train_tiny_run

pytest.importorskip("openskill")

REFS = ["ref:guidance", "ref:guidance*0.1", "ref:idle", "ref:flee"]


@pytest.fixture(scope="module")
def cfg():
    return E.eval_config(load_task("orbit_2v1"))


@pytest.fixture(scope="module")
def ref_league(cfg):
    P, V = L.parse(REFS, cfg)
    res = L.play(cfg, P, V, num_games=100)
    L.fit(res)
    return res


def test_the_batched_league_plays_the_games_of_separate_evaluations(cfg, ref_league):
    """Every pairing's block of the one batched evaluation equals evaluate(cfg, p, e) on the same scenarios, game by
    game (the same causes, lengths and delta-v)."""
    res = ref_league
    assert [p.name for p in res.pursuers] == ["ref:guidance", "ref:guidance*0.1", "ref:idle"]
    assert [v.name for v in res.evaders] == ["ref:idle", "ref:flee"]
    for i, p in enumerate(res.pursuers):
        for j, v in enumerate(res.evaders):
            alone = E.evaluate(cfg, p.policy, v.policy, num_games=100)
            assert np.array_equal(alone.cause, res.cause[i, j]), (p.name, v.name)
            s = res.summaries[i][j]
            assert s["success_rate"] == alone.summary["success_rate"]
            assert s["dv_pursuers_all"] == pytest.approx(alone.summary["dv_pursuers_all"], rel=1e-6)


def test_references_of_known_order_are_rated_in_that_order(ref_league):
    """Full CW guidance > guidance at a tenth of its authority > pursuers that never thrust; an evader fleeing within
    its zone > one that holds still (measured here: guidance*0.1 captures 32% of ref:flee and 100% of ref:idle)."""
    r = ref_league.ratings
    wins = ref_league.outcomes()
    assert (wins[0] == 1).mean() == 1.0 and (wins[2] == 1).mean() < 0.1
    assert (wins[1, 1] == 1).mean() < 0.6 < (wins[1, 0] == 1).mean()
    order_p = sorted(["ref:guidance", "ref:guidance*0.1", "ref:idle"], key=lambda n: -r[(n, "pursuer")]["ordinal"])
    assert order_p == ["ref:guidance", "ref:guidance*0.1", "ref:idle"]
    assert r[("ref:flee", "evader")]["ordinal"] > r[("ref:idle", "evader")]["ordinal"]
    for k in r:  # the means too, separated by more than their uncertainty
        assert r[k]["anchor"] and r[k]["ordinal"] == pytest.approx(r[k]["mu"] - 3 * r[k]["sigma"])
    assert r[("ref:guidance", "pursuer")]["mu"] - r[("ref:guidance*0.1", "pursuer")]["mu"] > \
        2 * (r[("ref:guidance", "pursuer")]["sigma"] + r[("ref:guidance*0.1", "pursuer")]["sigma"])
    # another order of the games gives the same ranking
    res2 = L.LeagueResult(ref_league.cfg, ref_league.pursuers, ref_league.evaders, 100, ref_league.cause, [])
    r2 = L.fit(res2, seed=7)
    for side in ("pursuer", "evader"):
        rank = lambda rr: sorted((k for k in rr if k[1] == side), key=lambda k: -rr[k]["ordinal"])  # noqa: E731
        assert rank(r) == rank(r2)


def fake(name, side, anchor):
    return L.Player(name, side, None, anchor, name)


def test_references_are_fixed_anchors_and_learned_players_are_rated_against_them():
    """Synthetic outcomes: adding learned players leaves the references' ratings where the references' own games put
    them; a learned pursuer that beats everything is rated above the best reference, one that never wins below the
    worst, and a learned evader that always escapes above every evader."""
    G = 200
    rng = np.random.default_rng(0)
    refs_p = [fake("strong", "pursuer", True), fake("weak", "pursuer", True)]
    refs_e = [fake("idle", "evader", True), fake("flee", "evader", True)]
    p_win = {("strong", "idle"): 1.0, ("strong", "flee"): 0.9, ("weak", "idle"): 0.6, ("weak", "flee"): 0.2}

    def cause(p):
        return np.where(rng.random(G) < p, K.CAPTURE, K.TIMEOUT)

    base = np.array([[cause(p_win[(a.name, b.name)]) for b in refs_e] for a in refs_p])
    only = L.LeagueResult({}, refs_p, refs_e, G, base, [])
    r_ref = L.fit(only, seed=3)
    learned_p = [fake("ace", "pursuer", False), fake("dud", "pursuer", False)]
    learned_e = [fake("ghost", "evader", False)]
    P, V = refs_p + learned_p, refs_e + learned_e
    full = np.full((len(P), len(V), G), K.TIMEOUT)
    full[:2, :2] = base
    full[2, :2] = K.CAPTURE  # ace captures the references' evaders always
    full[3, :] = K.TIMEOUT  # dud never
    full[:2, 2] = K.TIMEOUT  # ghost escapes the reference pursuers ...
    full[2, 2] = np.where(rng.random(G) < 0.5, K.CAPTURE, K.KEEPIN)  # ... and ace wins every game (keep-in: its fault)
    r = L.fit(L.LeagueResult({}, P, V, G, full, []), seed=3)
    for k, v in r_ref.items():
        assert r[k]["mu"] == v["mu"] and r[k]["sigma"] == v["sigma"], k
    assert r[("ace", "pursuer")]["ordinal"] > r[("strong", "pursuer")]["ordinal"]
    assert r[("dud", "pursuer")]["ordinal"] < r[("weak", "pursuer")]["ordinal"]
    assert r[("ghost", "evader")]["mu"] > max(r[("flee", "evader")]["mu"], r[("idle", "evader")]["mu"])
    assert r[("ace", "pursuer")]["win_rate"] == 1.0 and not r[("ace", "pursuer")]["anchor"]


def test_outcome_rule_the_side_at_fault_loses():
    """Pursuers colliding with each other lose; a pursuer within d_safe_pe of the evader (best final distance below
    it) is both sides' fault: a draw, a tie in the ratings and a win for neither."""
    causes = np.array([K.NONE, K.CAPTURE, K.TIMEOUT, K.KEEPIN, K.COLLISION, K.COLLISION, K.P_CRASH, K.E_CRASH])
    dist = np.array([9.0, 9.0, 9.0, 9.0, 9.0, 0.5, 9.0, 9.0])
    assert O.outcomes(causes).tolist() == [-1, 1, 0, 1, 0, 0, 0, 1]
    o = O.outcomes(causes, dist < 1.0)  # the kernel's hit flag: a pursuer within d_safe_pe of the evader
    assert o.tolist() == [-1, 1, 0, 1, 0, O.DRAW, 0, 1]
    assert O.side_win_rate(o, "pursuer") == 3 / 7 and O.side_win_rate(o, "evader") == 3 / 7
    a, b = fake("p", "pursuer", False), fake("e", "evader", False)
    draws = L.LeagueResult({}, [a], [b], 50, np.full((1, 1, 50), K.COLLISION), [])
    draws.hit = np.ones((1, 1, 50), dtype=np.int32)
    r = L.fit(draws)
    assert r[("p", "pursuer")]["mu"] == pytest.approx(r[("e", "evader")]["mu"])  # ties only: no one is ahead
    assert r[("p", "pursuer")]["win_rate"] == r[("e", "evader")]["win_rate"] == 0.0


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory):
    """A tiny orbit_2v1 run with three phase snapshots (pursuer, evader, pursuer)."""
    run = str(tmp_path_factory.mktemp("runs") / "tiny")
    r = train_tiny_run(run, phases=3)
    return run, [label for label, _, _ in r.schedule(3, 1)]


def test_cli_league_report_with_snapshots_over_training(tiny_run, tmp_path, capsys):
    run, labels = tiny_run
    out = tmp_path / "rep"
    rc, err = cli(capsys, "--league", os.path.join(run, "phase_*.pt"), "ref:guidance", "ref:flee", "ref:idle",
                  "--num_games", "20", "--report", str(out))
    assert rc == 0, err
    md = (out / "report.md").read_text()
    assert "## League ratings (openskill)" in md and "mu - 3 sigma" in md and "mismatch p95 [m]" in md
    for k in range(3):
        assert f"`tiny/phase_00{k}` | learned" in md
    assert (out / "league_ratings.png").stat().st_size > 5000
    import json

    res = json.loads((out / "results.json").read_text())
    (series,) = res["league"]["snapshots"].values()
    # the side each phase trained, read from the snapshots' weights, is the runner's own schedule
    assert series["trained"] == {"1": labels[1], "2": labels[2]} == {"1": "evader", "2": "pursuer"}
    assert len(res["league"]["pairings"]) == 5 * 5  # 3 snapshots + guidance + idle, 3 snapshots + flee + idle
    assert res["league"]["mismatch"]["mean_m"] > 0


@pytest.mark.parametrize("args,message", [
    (["--league", "ref:nope", "ref:idle", "--task", "orbit_2v1"], "unknown reference policy 'nope'"),
    (["--league", "ref:flee@pursuer", "ref:idle", "--task", "orbit_2v1"], "plays the evader, not the pursuer"),
    (["--league", "ref:guidance*2", "ref:idle", "--task", "orbit_2v1"], "must be in (0, 1]"),
    (["--league", "ref:guidance", "--task", "orbit_2v1"], "needs at least one pursuer and one evader"),
    (["--league", "no/such/run_*", "ref:idle", "--task", "orbit_2v1"], "no file matches"),
    (["--league", "{garbage}", "ref:idle"], "not a PyTorch checkpoint"),
])
def test_cli_league_bad_input_is_one_error_line(tmp_path, capsys, args, message):
    garbage = tmp_path / "garbage.pt"
    garbage.write_bytes(b"not a checkpoint at all")
    rc, err = cli(capsys, *[str(garbage) if a == "{garbage}" else a for a in args])
    assert rc == 2 and len(err) == 1 and err[0].startswith("error: ") and message in err[0], err


def test_reference_specs_take_the_laws_parameters_and_a_scale():
    """``ref:NAME(key=value)*K``: the law made with those keyword arguments, its actions times K; bad specs are one
    ValueError each, naming what is wrong."""
    from pewarp.engine import Game
    from pewarp.opponents import flee_evader, reference_from_spec, reference_spec
    from pewarp.rl.vecenv import observation_view

    cfg = load_task("orbit_2v1")
    assert reference_spec("ref:flee(margin=0.3, lookahead=10)*0.5") == ("flee", {"margin": 0.3, "lookahead": 10}, 0.5)
    assert reference_spec("ref:guidance") == ("guidance", {}, None)
    game = Game(cfg, 32, "cpu", seed=4)
    obs = observation_view(game, "evader")
    want = flee_evader(cfg, flee_speed=5e-4, lookahead=2)(obs)  # 0.5 m/s: a quarter of the authority
    got = reference_from_spec("ref:flee(flee_speed=5e-4,lookahead=2)*0.5", "evader", cfg)(obs)
    torch.testing.assert_close(got, 0.5 * want)
    torch.testing.assert_close(want.norm(dim=-1), torch.full((32,), 0.25))  # the parameter reached the law
    assert torch.allclose(flee_evader(cfg)(obs).norm(dim=-1), torch.ones(32))
    pobs = observation_view(game, "pursuer")
    g = reference_from_spec("ref:guidance(aim_frac=0.3)", "pursuer", cfg)(pobs)
    assert not torch.allclose(g, reference_from_spec("ref:guidance", "pursuer", cfg)(pobs))
    for bad, why in [("ref:flee(foo=1)", "not KEY=VALUE of a parameter of ref:flee"), ("ref:flee(margin=x)", "not a "
                     "valid value"), ("ref:flee*2", r"must be in \(0, 1\]"), ("ref:nope", "unknown reference policy"),
                     ("ref:guidance(foo=2)", "unexpected keyword argument 'foo'"), ("ref:flee(", "not a reference spec")]:
        with pytest.raises(ValueError, match=why):
            reference_from_spec(bad, "evader" if "flee" in bad or "nope" in bad else "pursuer", cfg)
