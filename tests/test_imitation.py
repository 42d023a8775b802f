"""The avoiding pure pursuit (ref:guidance of the obstacle tasks) and the imitation stage that clones it into the
pursuers' PPO learner (selfplay.imitation_iterations)."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch

from pewarp import evaluate as E
from pewarp.config import ConfigError, load_task
from pewarp.game import kernels as K
from pewarp.opponents import brake_and_slide, pure_pursuit_pursuer

MLP_ONLY = "policy.residual_scale=0"  # the cloning's and the teacher loss's mechanics on the plain MLP actor (an
# untrained one far from the teacher); the obstacle task's residual actor starts at the teacher (tests/test_residual.py)


def test_brake_and_slide_closed_form():
    """Hand-checked rows: the speed towards the surface is capped at sqrt(2 a (d - margin)) and what is taken off
    goes into the tangent plane; far away (or moving away) nothing changes."""
    toward = torch.tensor([[1.0, 0.0, 0.0]] * 4)
    v_des = torch.tensor([[10.0, 0.0, 0.0], [6.0, 8.0, 0.0], [10.0, 0.0, 0.0], [-5.0, 3.0, 0.0]])
    dist = torch.tensor([[6.5], [4.5], [60.0], [3.0]])
    v_now = torch.tensor([[10.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]])
    out = brake_and_slide(v_des, toward, dist, v_now, a_brake=2.5, margin=2.0)
    # row 0: allowed sqrt(2 * 2.5 * 4.5) = 4.743; straight at it, no tangent in v_des or v_now: a perpendicular
    allowed = math.sqrt(2 * 2.5 * 4.5)
    assert out[0, 0].item() == pytest.approx(allowed, rel=1e-5)
    assert out[0, 1:].norm().item() == pytest.approx(10.0 - allowed, rel=1e-5)
    # row 1: allowed sqrt(2 * 2.5 * 2.5) = 3.536; the excess 2.464 goes along +y (the tangent of v_des)
    allowed = math.sqrt(2 * 2.5 * 2.5)
    torch.testing.assert_close(out[1], torch.tensor([allowed, 8.0 + 6.0 - allowed, 0.0]))
    torch.testing.assert_close(out[2], v_des[2])  # 60 m out: 17 m/s allowed
    torch.testing.assert_close(out[3], v_des[3])  # moving away from the surface
    # inside the margin nothing may approach any more
    out = brake_and_slide(torch.tensor([[3.0, 1.0, 0.0]]), toward[:1], torch.tensor([[1.0]]), v_now[:1], 2.5, 2.0)
    assert out[0, 0].item() == pytest.approx(0.0, abs=1e-6)


def test_avoiding_pursuit_beats_plain_pursuit_among_spheres():
    """Scripted outcome: among the spheres the avoiding pursuit (the obstacle task's ref:guidance) crashes far less
    and captures far more of a still evader than the same pursuit without avoidance (the task file states
    97.2% against 56.2% on 500 games)."""
    cfg = load_task("drone_2v1_obstacles")
    from pewarp.opponents import idle

    res = {avoid: E.evaluate(cfg, pure_pursuit_pursuer(cfg, avoid=avoid), idle(cfg), num_games=200, seed=7)
           for avoid in (False, True)}
    crash = {a: float(np.mean(r.cause == K.P_CRASH)) for a, r in res.items()}
    cap = {a: float(np.mean(r.cause == K.CAPTURE)) for a, r in res.items()}
    assert crash[False] > 0.25 and crash[True] < 0.04, crash
    assert cap[True] > 0.92 and cap[True] > cap[False] + 0.3, cap


def test_avoiding_pursuit_slides_round_the_evader():
    """Scripted geometry: pursuer 0 starts 10 m in front of a still evader whose tail cone opens along -x, so the
    straight line to its aim point crosses the evader's safety sphere (d_safe_pe = 2 m). The avoiding pursuit
    goes round it and captures every game; the same pursuit without avoidance flies into it in most games.
    The spheres are moved out of the arena so that only the evader is in the way."""
    cfg = load_task("drone_2v1_obstacles")
    from pewarp.opponents import idle

    def setup(game):
        e = game.t.pos[:, -1].clone()
        game.t.vel.zero_()
        game.t.pos[:, 0] = e + torch.tensor([10.0, 0.3, 0.0])
        game.t.pos[:, 1] = e + torch.tensor([0.0, -30.0, 0.0])
        game.t.obstacles[:, :, 2] = 1.0e4  # centres far above the arena

    res = {avoid: E.evaluate(cfg, pure_pursuit_pursuer(cfg, avoid=avoid), idle(cfg), num_games=64, seed=3,
                             setup=setup) for avoid in (False, True)}
    coll = {a: float(np.mean(r.cause == K.COLLISION)) for a, r in res.items()}
    assert coll[False] > 0.5 and (res[True].cause == K.CAPTURE).all(), (coll, np.bincount(res[True].cause))


def _drone_rows(cfg, rel_own, rel_mate, axis=(-1.0, 0.0, 0.0)):
    """One pursuer observation row of drone_2v1 (obs_value's layout): own and teammate positions relative to a
    still evader [m], zero velocities, the final cone (L 5 m, theta 45 deg) with the given axis, time left 1."""
    g = cfg["game"]
    o = torch.zeros(1, K.obs_dims_of(cfg)[0])
    o[0, 0:3] = torch.tensor(rel_own) / g["pos_scale"]
    o[0, 6:9] = torch.tensor(rel_mate) / g["pos_scale"]
    b = 12
    o[0, b + 6] = 1.0
    o[0, b + 7] = 5.0 / g["pos_scale"]
    o[0, b + 8] = math.radians(45.0)
    o[0, b + 9:b + 12] = torch.tensor(axis)
    return o


def test_team_aim_points_from_observed_geometry():
    """Hand-checked: the cone axis is -x, the aim point 0.6 L = 3 m along it, the cone radius there 3 m, the
    sideways offset 0.7 of that (2.1 m), away from the team's centroid across the axis. Pursuers at +y and -y
    aim at (-3, +2.1, 0) and (-3, -2.1, 0) m; a team bunched on the axis falls back to the index's direction;
    'index' ignores the geometry (row 0 and row 1 of the same observation aim apart)."""
    from pewarp.opponents.common import _Layout, aim_points

    cfg = load_task("drone_2v1")
    ps = cfg["game"]["pos_scale"]
    up = _drone_rows(cfg, [-20.0, 8.0, 0.0], [-20.0, -8.0, 0.0])
    down = _drone_rows(cfg, [-20.0, -8.0, 0.0], [-20.0, 8.0, 0.0])
    obs = torch.cat([up, down, up, up])
    aims = aim_points(_Layout(obs, cfg), 4, "cpu", 0.6, 0.7, by="team") * ps
    want = torch.tensor([[-3.0, 2.1, 0.0], [-3.0, -2.1, 0.0], [-3.0, 2.1, 0.0], [-3.0, 2.1, 0.0]])
    torch.testing.assert_close(aims, want, atol=1e-4, rtol=0)
    by_index = aim_points(_Layout(obs, cfg), 4, "cpu", 0.6, 0.7, by="index") * ps
    assert (by_index[2] - by_index[3]).norm() > 4.0  # the same observation, rows 2 and 3: apart
    bunched = _drone_rows(cfg, [-20.0, 0.0, 0.0], [-30.0, 0.0, 0.0]).repeat(2, 1)
    torch.testing.assert_close(aim_points(_Layout(bunched, cfg), 2, "cpu", 0.6, 0.7, by="team"),
                               aim_points(_Layout(bunched, cfg), 2, "cpu", 0.6, 0.7, by="index"))
    with pytest.raises(ValueError, match="by must be"):
        aim_points(_Layout(obs, cfg), 4, "cpu", 0.6, 0.7, by="nearest")


@pytest.mark.parametrize("theta_deg", [30.0, 45.0, 60.0, 75.0, 90.0])
def test_aim_points_stay_inside_the_capture_cone(theta_deg):
    """Every aim point lies in the capture region of its cone (distance from the evader in [d_safe_pe, L], angle
    from the axis at most theta) at every half-angle a curriculum passes through, for both laws' settings (pure
    pursuit 0.6 / 0.7, CW guidance 0.6 / 0.35); at the final cones (45 deg, and 30-60 for CW) the reach cap
    moves no point: the uncapped closed form 0.6 L (axis + spread tan(theta) across) is returned as it is."""
    from pewarp.opponents.common import AIM_REACH, _Layout, aim_points

    cfg = load_task("drone_2v1")
    ps, L = cfg["game"]["pos_scale"], 5.0
    o = _drone_rows(cfg, [-20.0, 8.0, 0.0], [-20.0, -8.0, 0.0], axis=(-0.6, 0.0, 0.8))
    o[:, 12 + 7] = L / ps
    o[:, 12 + 8] = math.radians(theta_deg)
    axis = torch.tensor([-0.6, 0.0, 0.8])
    for aim_frac, spread in ((0.6, 0.7), (0.6, 0.35)):
        aim = aim_points(_Layout(o.repeat(2, 1), cfg), 2, "cpu", aim_frac, spread, by="index") * ps
        dist = aim.norm(dim=-1)
        ang = torch.rad2deg(torch.acos((aim @ axis) / dist))
        assert (dist <= AIM_REACH * L + 1e-5).all() and (dist >= cfg["game"]["d_safe_pe"]).all()
        assert (ang <= theta_deg + 1e-3).all()
        uncapped = aim_frac * L * math.sqrt(1.0 + (spread * math.tan(min(math.radians(theta_deg), 1.5))) ** 2)
        if uncapped <= AIM_REACH * L:
            torch.testing.assert_close(dist, torch.full_like(dist, uncapped), atol=1e-4, rtol=0)
        else:
            torch.testing.assert_close(dist, torch.full_like(dist, AIM_REACH * L), atol=1e-4, rtol=0)


@pytest.mark.parametrize("L, theta", [(10.0, 90.0), (7.5, 67.5), (5.0, 45.0)])
def test_pursuit_captures_at_every_curriculum_cone(L, theta):
    """drone_2v1_obstacles' curriculum starts at L 10 m, theta 90 deg and ends at 5 m, 45 deg: a wider cone is an
    easier capture, and the avoiding pursuit that the residual pursuers add to catches a still evader at each
    (its aim point once left the wide cones, and it caught none at 90 deg while it caught 98% at 45)."""
    from pewarp.opponents import idle

    cfg = load_task("drone_2v1_obstacles", [f"curriculum.L=[{L},{L}]", f"curriculum.theta=[{theta},{theta}]"])
    res = E.evaluate(cfg, pure_pursuit_pursuer(cfg, mates=True), idle(cfg), num_games=100, seed=11)
    assert float(np.mean(res.cause == K.CAPTURE)) > 0.9


def test_drone_teacher_acts_on_the_observation_alone():
    """The imitation teacher (pure pursuit) gives the same action for the same observation in any row, so a
    shared pursuer policy can learn it; on drone_2v1's 500 evaluation games its pursuers no longer meet each other
    (the index-spread teacher collided in 0.6% / 1.4% of games against a still / fleeing evader)."""
    cfg = load_task("drone_2v1")
    row = _drone_rows(cfg, [-20.0, 8.0, 3.0], [-25.0, -6.0, 1.0])
    act = pure_pursuit_pursuer(cfg)(row.repeat(4, 1))
    torch.testing.assert_close(act, act[:1].expand(4, 3))
    from pewarp.opponents import flee_evader, idle

    for evader in (idle(cfg), flee_evader(cfg)):
        res = E.evaluate(cfg, pure_pursuit_pursuer(cfg), evader, num_games=200, seed=11)
        assert float(np.mean(res.cause == K.CAPTURE)) > 0.97 and not (res.cause == K.COLLISION).any()


def test_avoidance_is_off_without_obstacles():
    """drone_2v1 (no spheres): the default pursuit is the plain one, action for action."""
    cfg = load_task("drone_2v1")
    obs = torch.randn(64, 6 * 2 + 15) * 0.5
    torch.testing.assert_close(pure_pursuit_pursuer(cfg)(obs), pure_pursuit_pursuer(cfg, avoid=False)(obs))


def test_imitation_clones_the_teacher():
    """A few rollouts of cloning bring the pursuers' actor from the untrained near-zero mean to the teacher's
    actions on games it has not seen, and the critic to the teacher's returns; a resumed run does not clone again."""
    from pewarp.opponents import make_reference
    from pewarp.rl.vecenv import observation_view
    from pewarp.selfplay.runner import SelfPlayRunner

    # 20 rollouts: the teacher that slows near spheres plays longer games, and its critic took more than 12
    # rollouts of 32 games to come within half of the returns' scale (0.91-0.95 of 1.75 after 12)
    cfg = load_task("drone_2v1_obstacles", ["selfplay.imitation_iterations=20", "ppo.num_mini_batches=4",
                                            "ppo.learning_rate=1e-3", MLP_ONLY])
    runner = SelfPlayRunner(cfg, None, "cpu", 32, seed=3, print_fn=lambda *a, **k: None)
    teacher = make_reference("guidance", "pursuer", cfg)
    actor = runner.algs["pursuer"].get_policy()

    def error() -> float:
        runner.game.curriculum.set_progress(1.0)
        runner.game.reset(seed=99)  # other games than the cloning's
        obs = observation_view(runner.game, "pursuer")
        with torch.no_grad():
            return float((actor(obs) - teacher(obs)).pow(2).sum(-1).mean())

    def value_error() -> float:
        """The critic at the starts of fresh games against the teacher's discounted return from there (Monte
        Carlo, the learner's reward scale), the teacher playing each game to its first end."""
        error()  # fresh games at the final values
        env, alg = runner.envs["pursuer"], runner.algs["pursuer"]
        with torch.no_grad():
            v0 = alg.critic(env.get_observations()).squeeze(-1)
        ret = torch.zeros_like(v0)
        live = torch.ones_like(v0)
        gamma, disc = cfg["ppo"]["gamma"], 1.0
        obs = env.get_observations()
        with torch.inference_mode():
            for _ in range(runner.game.horizon_steps):
                obs, rew, dones, _ = env.step(teacher(obs))
                ret += live * disc * rew * cfg["ppo"]["reward_scale"]
                live = live * (1.0 - dones.float())
                disc *= gamma
        assert float(live.sum()) == 0.0  # every game ended (the time-out at the latest)
        return float((v0 - ret).abs().mean()), float(ret.abs().mean())

    before = error()
    assert runner.imitation_due()
    rows = runner.imitate(print_fn=lambda *a, **k: None)  # (it sets the pursuers' opponents to the anchors)
    assert len(rows) == cfg["selfplay"]["imitation_iterations"]
    after = error()
    assert before > 0.3 and after < 0.3 * before, (before, after)
    v_err, scale = value_error()
    assert scale > 0.5 and v_err < 0.5 * scale, (v_err, scale)  # an untrained critic (about 0) errs by `scale`
    assert runner.imitated and not runner.imitation_due()
    assert runner.state_dict()["imitated"] is True


def test_imitation_config_errors():
    with pytest.raises(ConfigError, match="selfplay.imitation_teacher"):
        load_task("drone_2v1_obstacles", ["selfplay.imitation_iterations=3", "selfplay.imitation_teacher=cw"])
    with pytest.raises(ConfigError, match="selfplay.imitation_teacher.*unexpected keyword argument 'foo'"):
        load_task("drone_2v1_obstacles", ["selfplay.imitation_teacher=guidance(foo=1)"])
    with pytest.raises(ConfigError, match="selfplay.imitation_iterations"):
        load_task("drone_2v1_obstacles", ["selfplay.imitation_iterations=3", "selfplay.mode=simultaneous"])
    with pytest.raises(ConfigError, match="selfplay.imitation_iterations"):
        load_task("drone_2v1_obstacles", ["selfplay.imitation_iterations=-1"])
    with pytest.raises(ConfigError, match="selfplay.teacher_loss_coef"):  # the key that asks, not the stage's
        load_task("drone_2v1", ["selfplay.teacher_loss_coef=1", "selfplay.mode=simultaneous"])
    with pytest.raises(ConfigError, match="selfplay.imitation_dagger_iterations"):
        load_task("drone_2v1", ["selfplay.imitation_dagger_iterations=2", "train.algo=sac"])
    # the task file's own teacher gives way where a user switches to SAC or simultaneous play without naming it
    for task, switch in (("orbit_2v1", "train.algo=sac"), ("drone_2v1_obstacles", "selfplay.mode=simultaneous")):
        assert load_task(task)["selfplay"]["teacher_loss_coef"] > 0
        sp = load_task(task, [switch])["selfplay"]
        assert (sp["teacher_loss_coef"], sp["imitation_iterations"], sp["imitation_dagger_iterations"]) == (0, 0, 0)
    # and so does its residual actor where the switch is to SAC (a user's own residual key keeps its error)
    assert load_task("drone_2v1_obstacles")["policy"]["residual_scale"] > 0
    assert load_task("drone_2v1_obstacles", ["train.algo=sac"])["policy"]["residual_scale"] == 0
    assert load_task("drone_2v1_obstacles", ["selfplay.mode=simultaneous"])["policy"]["residual_scale"] > 0
    # empty pursuer anchors: the error names the keys that make the pursuers meet anchors, and the teacher loss
    # alone (it needs no scripted evader) is not one of them
    no_anchors = ["selfplay.pursuer_anchors=[]", "selfplay.anchor_prob=0", "selfplay.warmup_iterations=0"]
    with pytest.raises(ConfigError, match=r"pursuer_anchors': empty, but selfplay.imitation_iterations asks"):
        load_task("drone_2v1_obstacles", no_anchors)
    cfg = load_task("drone_2v1", no_anchors + ["selfplay.imitation_iterations=0"])
    assert cfg["selfplay"]["teacher_loss_coef"] > 0 and cfg["selfplay"]["pursuer_anchors"] == []


def test_dagger_step_regresses_onto_the_teacher_at_the_learners_own_states():
    """dagger_step relabels the states of the rollout just collected (by the learner's own, untrained policy) with
    the teacher's actions: a few steps bring the actor's mean towards them there, which PPO alone does not aim at."""
    from pewarp.opponents import make_reference
    from pewarp.selfplay.imitation import dagger_step
    from pewarp.selfplay.runner import SelfPlayRunner

    cfg = load_task("drone_2v1_obstacles", ["selfplay.imitation_dagger_iterations=5", "ppo.num_mini_batches=4", MLP_ONLY])
    runner = SelfPlayRunner(cfg, None, "cpu", 32, seed=4, print_fn=lambda *a, **k: None)
    anchors = runner.anchor_groups("pursuer", 1.0, 0)
    runner.envs["pursuer"].opponent = runner.opponent_fn("evader", anchors)
    runner._rollout(("pursuer",))
    alg = runner.algs["pursuer"]
    obs = alg.storage.observations.flatten(0, 1)
    teacher = make_reference("guidance", "pursuer", cfg)
    with torch.no_grad():
        labels = teacher(obs)

    def error() -> float:
        with torch.no_grad():
            return float((alg.actor(obs) - labels).pow(2).sum(-1).mean())

    before = error()
    errs = [dagger_step(runner) for _ in range(8)]
    assert before > 0.3 and error() < 0.5 * before, (before, error())
    assert errs[0] == pytest.approx(before, rel=0.3)  # its reported error is that of the same states and labels


def test_teacher_coef_schedule():
    """Hand-checked: held without teacher_loss_iterations, else a linear fade to zero, zero after it."""
    from pewarp.selfplay.imitation import teacher_coef

    held = load_task("drone_2v1_obstacles", ["selfplay.teacher_loss_coef=4"])
    assert [teacher_coef(held, k) for k in (0, 7, 10**6)] == [4.0, 4.0, 4.0]
    fade = load_task("drone_2v1_obstacles", ["selfplay.teacher_loss_coef=4", "selfplay.teacher_loss_iterations=8"])
    assert [teacher_coef(fade, k) for k in (0, 2, 6, 8, 20)] == [4.0, 3.0, 1.0, 0.0, 0.0]


def test_teacher_loss_pulls_ppo_towards_the_teacher():
    """selfplay.teacher_loss_coef puts the squared error to the teacher's actions at the rollout's own states into
    PPO's loss: two pursuer updates bring the untrained actor's mean to the teacher at the first rollout's states,
    which PPO alone (coef 0) does not aim at; the update reports the term's weight."""
    from pewarp.opponents import make_reference
    from pewarp.selfplay.runner import SelfPlayRunner

    errors, first = {}, {}  # per coef: the error before and after two updates; the first update's losses
    for coef in (0.0, 20.0):
        cfg = load_task("drone_2v1_obstacles", [f"selfplay.teacher_loss_coef={coef}", "selfplay.imitation_iterations=0",
                                                "ppo.num_mini_batches=4", "ppo.learning_rate=1e-3", MLP_ONLY])
        runner = SelfPlayRunner(cfg, None, "cpu", 32, seed=5, print_fn=lambda *a, **k: None)
        runner.envs["pursuer"].opponent = runner.opponent_fn("evader", runner.anchor_groups("pursuer", 1.0, 0))
        teacher = make_reference("guidance", "pursuer", cfg)
        alg = runner.algs["pursuer"]
        runner._rollout(("pursuer",))  # fixed states of the untrained learner, measured on after each update
        obs = alg.storage.observations.flatten(0, 1).clone()
        alg.storage.clear()

        def error() -> float:
            with torch.no_grad():
                return float((alg.actor(obs) - teacher(obs)).pow(2).sum(-1).mean())

        before = error()
        first[coef] = runner._iteration(("pursuer",))["pursuer"]["losses"]
        runner._iteration(("pursuer",))
        errors[coef] = (before, error())
    assert "teacher" not in first[0.0]  # no term without a weight
    assert first[20.0]["teacher_coef"] == 20.0
    assert errors[0.0][0] > 0.5 and errors[0.0][1] > 0.8 * errors[0.0][0], errors  # PPO alone: near-zero mean kept
    assert errors[20.0][1] < 0.4 * errors[20.0][0], errors
    assert first[20.0]["teacher"] > 0.0
