"""Evaluation: scripted match-ups with known answers, the Wilson interval, cross-play, checkpoints, figures."""

from __future__ import annotations

import math
import os

import numpy as np
import pytest
import torch

from pewarp import evaluate as E
from pewarp import figures as FIG
from pewarp import opponents as O
from pewarp.config import load_task
from pewarp.game import kernels as K

G = 6


@pytest.fixture(scope="module")
def cfg():
    return E.eval_config(load_task("orbit_2v1"))


def place(offsets):
    """A setup placing pursuer i at the evader + offsets[i] [km] on a closed relative CW orbit."""

    def setup(game):
        t = game.t
        n_motion = game.domain_params.mean_motion
        re, ve = t.pos[:, -1].clone(), t.vel[:, -1].clone()
        t.ref_pos.copy_(re)
        game.t.ref_vel.copy_(ve)
        for i, off in enumerate(offsets):
            d = torch.tensor(off, dtype=torch.float32)
            t.pos[:, i] = re + d
            t.vel[:, i] = ve + torch.tensor([0.0, -2.0 * n_motion * off[0], 0.0])

    return setup


IN_CONE = place([(20.0, 0.0, 0.0), (0.0, 0.0, -60.0)])  # pursuer 0 on the +x axis at 20 km < L = 50
FAR = place([(-90.0, 0.0, 0.0), (-100.0, 0.0, 0.0)])  # behind the evader: |r| >= 90 km on its closed orbit


def constant(a):
    def act(obs):
        rows = obs["policy"].shape[0]
        return torch.tensor(a, dtype=torch.float32).expand(rows, 3).contiguous()

    return act


def test_wilson_against_hand_computed():
    # 8 of 10: centre (0.8 + 1.92/10) / 1.38415, half 1.96/1.38415 * sqrt(0.016 + 0.009604)
    lo, hi = E.wilson_interval(8, 10)
    assert lo == pytest.approx(0.4902, abs=1e-4) and hi == pytest.approx(0.9433, abs=1e-4)
    lo, hi = E.wilson_interval(0, 20)
    assert lo == 0.0 and hi == pytest.approx(3.8415 / (20 + 3.8415), abs=1e-4)
    lo, hi = E.wilson_interval(50, 100)
    assert 0.5 - lo == pytest.approx(hi - 0.5) and lo == pytest.approx(0.4038, abs=1e-4)


def test_pursuer_inside_cone_holding_still_is_captured_at_first_decision(cfg):
    res = E.evaluate(cfg, O.idle(cfg), O.idle(cfg), num_games=G, setup=IN_CONE)
    assert (res.cause == K.CAPTURE).all() and (res.steps == 1).all()
    assert res.time == pytest.approx(np.full(G, cfg["game"]["decision_interval"]))
    assert (res.dv_p == 0).all() and (res.dv_e == 0).all()
    s = res.summary
    assert s["success_rate"] == 1.0 and s["capture_time"] == pytest.approx(600.0) and s["dv_pursuers"] == 0.0
    assert s["rate_collision"] == s["rate_keepin"] == s["rate_timeout"] == 0.0


def test_delta_v_is_the_engines_applied_control(cfg):
    # both pursuers thrust 0.5 of dv_max = 1 m/s each; every game ends at the first decision, so the
    # engine's statistics hold exactly these first games; an over-long action is norm-clipped
    res = E.evaluate(cfg, constant([0.5, 0.0, 0.0]), constant([0.0, 0.0, 3.0]), num_games=G, setup=IN_CONE)
    assert (res.cause == K.CAPTURE).all()
    assert res.dv_p == pytest.approx(np.full(G, 2.0), rel=1e-5)
    assert res.dv_e == pytest.approx(np.full(G, 2.0), rel=1e-5)  # clipped to evader_u_max
    assert res.engine_stats["games"] == G
    assert res.summary["dv_pursuers"] == pytest.approx(res.engine_stats["dv_pursuers_captured"], rel=1e-5)


def test_drone_delta_v_is_one_definition_in_m_per_s():
    """Drone delta-v is |a| T_d [m/s] per decision, the same in the engine's statistics (logged in training as
    Game/dv_*) and in evaluation: both pursuers hold 0.5 a_max = 2.5 m/s^2 for one 0.2 s decision and capture."""
    cfg = E.eval_config(load_task("drone_2v1", ["game.safety_filter=false"]))  # the commands as given, 3 m from it

    def setup(game):
        e = game.t.pos[:, -1].clone()
        game.t.vel.zero_()
        game.t.pos[:, 0] = e + torch.tensor([-3.0, 0.0, 0.0])  # in the tail cone of a still evader (axis -x)
        game.t.pos[:, 1] = e + torch.tensor([0.0, 6.0, 0.0])

    res = E.evaluate(cfg, constant([0.5, 0.0, 0.0]), O.idle(cfg), num_games=G, setup=setup)
    assert (res.cause == K.CAPTURE).all() and (res.steps == 1).all()
    want = 2 * 0.5 * cfg["game"]["pursuer_u_max"] * cfg["game"]["decision_interval"]  # 1.0 m/s for the team
    assert res.dv_p == pytest.approx(np.full(G, want), rel=1e-5)
    assert res.summary["dv_pursuers"] == pytest.approx(want, rel=1e-5)
    assert res.engine_stats["games"] == G
    assert res.engine_stats["dv_pursuers_captured"] == pytest.approx(want, rel=1e-5)
    assert res.engine_stats["dv_pursuers"] == pytest.approx(want, rel=1e-5)
    assert res.engine_stats["dv_evader"] == 0.0 and (res.dv_e == 0).all()


def test_pursuer_that_never_thrusts_from_far_never_captures(cfg):
    res = E.evaluate(cfg, O.idle(cfg), O.idle(cfg), num_games=G, setup=FAR)
    assert (res.cause == K.TIMEOUT).all() and (res.steps == res.cfg["game"]["horizon"] / 600.0).all()
    assert res.summary["success_rate"] == 0.0 and math.isnan(res.summary["capture_time"])
    assert res.final_dist.min() > 80.0


def test_cross_play_matrix_shape_and_values(cfg):
    pursuers = [O.idle(cfg), O.cw_guidance_pursuer(cfg)]
    evaders = [lambda c=cfg: O.idle(c), lambda: constant([0.0, 0.0, 1.0])]  # makers: fresh state per match
    mat = E.cross_play(cfg, pursuers, [m() for m in evaders], num_games=G, setup=FAR)
    assert len(mat) == 2 and all(len(r) == 2 for r in mat)
    assert mat[0][0]["success_rate"] == 0.0 and mat[0][0]["rate_timeout"] == 1.0  # nobody moves
    assert mat[0][1]["success_rate"] == 0.0 and mat[0][1]["rate_keepin"] == 1.0  # the evader flies out
    assert mat[1][0]["success_rate"] == 1.0  # CW targeting catches a passive evader
    for i, p in enumerate(pursuers):
        for j, m in enumerate(evaders):
            s = E.evaluate(cfg, p, m(), num_games=G, setup=FAR).summary
            assert s["success_rate"] == mat[i][j]["success_rate"]
            assert s["game_length"] == mat[i][j]["game_length"]


def test_reference_policies_on_default_scenarios(cfg):
    s = E.evaluate(cfg, O.make_reference("guidance", "pursuer", cfg), O.make_reference("flee", "evader", cfg),
                   num_games=16).summary
    assert s["games"] == 16 and s["unfinished"] == 0
    assert s["rate_keepin"] == 0.0  # the flee heuristic stays inside its keep-in zone
    obs = {"policy": torch.randn(10, 24)}
    for name, side in (("guidance", "pursuer"), ("flee", "evader"), ("idle", "pursuer")):
        a = O.make_reference(name, side, cfg)(obs)
        assert a.shape == (10, 3) and a.dtype == torch.float32 and (a.norm(dim=1) <= 1 + 1e-6).all()
    with pytest.raises(ValueError):
        O.make_reference("flee", "pursuer", cfg)


def test_a_run_under_other_game_rules_is_named(tmp_path):
    """A drone run trained behind the safety filter, loaded for an evaluation without it: the spec names the rule that
    changed (and the report prints it beside the run), and nothing where the rules are the run's own."""
    from pewarp.selfplay.runner import SelfPlayRunner

    trained = load_task("drone_2v1", ["game.safety_filter=true"])
    run = SelfPlayRunner(trained, str(tmp_path / "run"), "cpu", num_games=16, print_fn=lambda *a, **k: None)
    os.makedirs(tmp_path / "run")
    run.save()
    own = E.load_policy(str(tmp_path / "run"), "pursuer", E.eval_config(trained))
    other = E.load_policy(str(tmp_path / "run"), "pursuer", E.eval_config(trained, ["game.safety_filter=false"]))
    assert own.rule_changes == ()
    assert other.rule_changes == ("game.safety_filter: trained True, played False",)
    assert E.rule_changes({"game": {"d_safe_pe": 2.0}}, {"game": {"d_safe_pe": 1.0, "horizon": 30.0}}) == (
        "game.d_safe_pe: trained 2.0, played 1.0", "game.horizon: trained None, played 30.0")


def test_checkpoint_actor_round_trip(tmp_path, cfg):
    from pewarp.rl.vecenv import observation_view
    from pewarp.selfplay.runner import SelfPlayRunner

    run = SelfPlayRunner(load_task("orbit_2v1"), str(tmp_path / "run"), "cpu", num_games=8, print_fn=lambda *a, **k: None)
    os.makedirs(tmp_path / "run")
    run.save()
    for side in ("pursuer", "evader"):
        spec = E.load_policy(str(tmp_path / "run"), side)
        obs = observation_view(run.game, side)
        with torch.inference_mode():
            want = run.algs[side].get_policy()(obs, stochastic_output=False)
            assert torch.allclose(spec.fn(obs), want)
    p, e = E.load_policy(str(tmp_path / "run"), "pursuer"), E.load_policy(str(tmp_path / "run"), "evader")
    s = E.evaluate(cfg, p, e, num_games=8).summary
    assert s["games"] == 8 and s["unfinished"] == 0
    with pytest.raises(ValueError, match="observes"):
        E.evaluate(E.eval_config(load_task("orbit_3v1")), p, O.idle(), num_games=2)
    # sampled actions: the Gaussian around the mean (std init_std), the same for the same evaluation seed
    ps = E.load_policy(str(tmp_path / "run"), "pursuer", stochastic=True)
    obs = observation_view(run.game, "pursuer")
    with torch.inference_mode():
        mean = p.fn(obs)
        draws = torch.stack([ps.fn(obs) for _ in range(200)])
    assert torch.allclose(draws.mean(0), mean, atol=0.15)
    assert draws.std(0).mean().item() == pytest.approx(load_task("orbit_2v1")["policy"]["init_std"], rel=0.1)
    a, b = (E.evaluate(cfg, ps, e, num_games=8, record=True) for _ in range(2))
    np.testing.assert_array_equal(a.traj_pos, b.traj_pos)


def test_figures_are_written(tmp_path, cfg):
    from torch.utils.tensorboard import SummaryWriter

    for side in ("pursuer", "evader"):
        w = SummaryWriter(str(tmp_path / "run" / side))
        for it in range(4):
            w.add_scalar("Game/success_rate", 0.1 * it, it)
            w.add_scalar("Train/mean_return", float(it), it)
        w.close()
    data = FIG.read_scalars(str(tmp_path / "run"))
    assert list(data["evader"]["Game/success_rate"][0]) == [0, 1, 2, 3]
    res = E.evaluate(cfg, O.cw_guidance_pursuer(cfg), O.idle(cfg), num_games=4, record=True)
    assert res.traj_pos.shape[1:] == (4, 3, 3)
    g = FIG.representative_game(res)
    t, d, ang = FIG.distance_angle(res, g)
    assert d.shape == (res.steps[g] + 1, 2) and ang.shape == d.shape
    if res.cause[g] == K.CAPTURE:  # the last recorded state is inside the cone
        assert ((d[-1] <= 50.0) & (ang[-1] <= 30.0)).any()
    paths = [FIG.plot_learning_curves(str(tmp_path / "run"), str(tmp_path / "lc.png")),
             FIG.plot_trajectory(res, str(tmp_path / "traj.png")),
             FIG.plot_distance_angle(res, str(tmp_path / "da.png"))]
    for pth in paths:
        assert os.path.getsize(pth) > 1000
        with open(pth, "rb") as f:
            assert f.read(8) == b"\x89PNG\r\n\x1a\n"


@pytest.mark.skipif(not os.path.exists(os.path.join(os.path.dirname(__file__), "..", "tasks", "drone_2v1.yaml")),
                    reason="no drone task")
def test_drone_reference_policies():
    cfg = E.eval_config(load_task("drone_2v1"))
    s = E.evaluate(cfg, O.make_reference("guidance", "pursuer", cfg), O.idle(cfg), num_games=8).summary
    assert s["success_rate"] >= 0.75 and s["unfinished"] == 0
    s = E.evaluate(cfg, O.idle(cfg), O.make_reference("flee", "evader", cfg), num_games=8).summary
    assert s["success_rate"] == 0.0 and s["rate_evader_crash"] == 0.0 and s["rate_keepin"] == 0.0


def test_stateful_reference_repeats_across_evaluations():
    """ref:flee keeps per-row memory between calls; evaluate() clears it, so the same evaluation gives the
    same numbers whatever was evaluated before with the same instance."""
    from pewarp import opponents as O

    cfg = E.eval_config(load_task("orbit_2v1"))
    flee = O.make_reference("flee", "evader", cfg)
    guide = O.make_reference("guidance", "pursuer", cfg)
    first = E.evaluate(cfg, guide, flee, num_games=32)
    E.evaluate(cfg, O.cw_guidance_pursuer(cfg), flee, num_games=32, seed=3)  # other games in the memory
    again = E.evaluate(cfg, guide, flee, num_games=32)
    assert np.array_equal(first.cause, again.cause) and np.array_equal(first.steps, again.steps)
    assert np.allclose(first.dv_e, again.dv_e)


def test_recorded_obstacles_are_the_games_spheres(tmp_path):
    """A recorded evaluation keeps each game's spheres as placed at its start: inside the task's region, radii
    within its range at the final size, every start position at least radius + clearance from each centre; the
    trajectory figure draws them. Tasks without spheres record none."""
    cfg = E.eval_config(load_task("drone_2v1_obstacles"))
    res = E.evaluate(cfg, O.make_reference("guidance", "pursuer", cfg), O.idle(cfg), num_games=16, record=True)
    ob, oc = res.obstacles, cfg["obstacles"]
    assert ob.shape == (16, oc["count"], 4)
    placed = ob[..., 3] > 0
    assert placed.mean() > 0.8  # (a sphere that found no free place in 64 draws has radius 0)
    lo, hi = np.asarray(oc["region_lo"]), np.asarray(oc["region_hi"])
    c, r = ob[..., :3][placed], ob[..., 3][placed]
    assert ((c >= lo - 1e-4) & (c <= hi + 1e-4)).all()
    assert ((r >= oc["radius"][0] - 1e-4) & (r <= oc["radius"][1] + 1e-4)).all()
    gap = np.linalg.norm(res.traj_pos[0][:, None, :, :] - ob[:, :, None, :3], axis=-1) - ob[:, :, None, 3]
    assert (gap[placed] >= oc["clearance"] - 1e-3).all()
    assert os.path.getsize(FIG.plot_trajectory(res, str(tmp_path / "traj.png"))) > 1000
    bare = E.eval_config(load_task("drone_2v1"))
    assert E.evaluate(bare, O.idle(bare), O.idle(bare), num_games=2, record=True).obstacles is None
