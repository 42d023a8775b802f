"""Tests of the drone domain: pewarp/dynamics/drone/ and tasks/drone_2v1*.yaml through the generic kernels.

Every test compares with an independent reference: a NumPy float64 implementation of the same
formula, a closed form, a hand-made table, or a constraint stated by the task. Parametrized over the
Warp devices present (``cpu``, plus ``cuda:0`` when a GPU is available).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch
import warp as wp
from _helpers import sync

from pewarp.config import ConfigError, load_task
from pewarp.dynamics import get_domain
from pewarp.dynamics.drone import funcs as drone
from pewarp.engine import Game
from pewarp.game import kernels as K
from pewarp.game.params import params_from_config
from pewarp.game.spec import GameSpec

wp.init()
DEVICES = ["cpu"] + (["cuda:0"] if wp.is_cuda_available() else [])

AMAX = 5.0  # [m/s^2] both sides (Table 10)
VMAX = 10.0  # [m/s]
DT = 0.1  # [s]
LO = np.array([-200.0, -200.0, 0.0])
HI = np.array([200.0, 200.0, 50.0])
FALLBACK = np.array([-1.0, 0.0, 0.0])
L_F, TH_F = 5.0, math.radians(45.0)  # final cone


# ------------------------------------------------------------------ helpers


# The tests step the physics one 0.1 s integration step per decision (the tasks hold each decision for
# several such substeps; test_substeps_repeat_the_decision checks that equivalence).
TIMING = ["game.decision_interval=0.1", "game.substeps=1"]
# ... and with one speed limit for every drone (test_evader_speed_limit_is_its_own covers the evader's own).
SAME_LIMIT = [f"drone.evader_speed_max={VMAX}"]
# ... and the pursuers' commands applied as given, the cone at theta at every speed: the task's safety filter
# (tests/test_safety_filter.py) and its slow-evader cone (tests/test_tail_speed.py) are off.
RAW = ["game.safety_filter=false", "drone.tail_speed=0"]


def make_game(task="drone_2v1", G=16, device="cpu", overrides=(), seed=None, final=True) -> Game:
    g = Game(load_task(task, TIMING + SAME_LIMIT + RAW + list(overrides)), G, device=device, seed=seed)
    if final:
        g.curriculum.set_final()
    return g


def npy(t) -> np.ndarray:
    """float64 host copy of a torch tensor or a Warp array."""
    sync()
    if isinstance(t, torch.Tensor):
        return t.detach().cpu().numpy().astype(np.float64)
    return t.numpy().astype(np.float64)


def set_state(g: Game, pos: np.ndarray, vel: np.ndarray) -> None:
    dev = g.t.pos.device
    sync()
    g.t.pos.copy_(torch.tensor(pos, dtype=torch.float32, device=dev))
    g.t.vel.copy_(torch.tensor(vel, dtype=torch.float32, device=dev))
    sync()


def set_actions(g: Game, a: np.ndarray) -> None:
    sync()
    g.t.actions.copy_(torch.tensor(a, dtype=torch.float32, device=g.t.actions.device))
    sync()


def ref_substep(r, v, a, h, vmax=VMAX):
    """Reference drone update (float64): v' = clip_speed(v + a h), r' = r + (v + v') h / 2."""
    v1 = v + a * h
    s = np.linalg.norm(v1, axis=-1, keepdims=True)
    v1 = np.where(s > vmax, v1 * vmax / np.maximum(s, 1e-300), v1)
    return r + 0.5 * h * (v + v1), v1


def ref_axis(ve, vmin=0.5, fallback=FALLBACK):
    s = np.linalg.norm(ve, axis=-1, keepdims=True)
    return np.where((s >= vmin) & (s > 0), -ve / np.maximum(s, 1e-300), fallback)


def ref_angle(r, u):
    return np.arctan2(np.linalg.norm(np.cross(r, u), axis=-1), (r * u).sum(-1))


def ref_out_of_box(r):
    return ((r < LO) | (r > HI)).any(-1)


def ref_nearest(r, ob):
    """Signed distance to the nearest sphere surface and the vector to it; r [N,3], ob [N,k,4]."""
    c, rad = ob[..., :3], ob[..., 3]
    dc = c - r[:, None]
    dist = np.linalg.norm(dc, axis=-1)
    s = np.where(rad > 0, dist - rad, np.inf)
    k = np.argmin(s, axis=1)
    i = np.arange(len(r))
    best = s[i, k]
    vec = dc[i, k] * (best / np.where(dist[i, k] > 0, dist[i, k], 1.0))[:, None]
    vec = np.where(np.isfinite(best)[:, None] & (dist[i, k] > 0)[:, None], vec, 0.0)
    return vec, np.where(np.isfinite(best), best, 1.0e3)


def ref_terminal_error(rtp, axis, L=L_F, th=TH_F, wd=0.5, wa=0.5):
    d = np.linalg.norm(rtp, axis=-1)
    ang = ref_angle(rtp, axis)
    return wd * np.maximum(0.0, d - L) / L + wa * np.maximum(0.0, ang - th) / th


K_L = load_task("drone_2v1")["rewards"]["k_L"]  # the task's scale of the distance term (not Table 3's 5)


def ref_shaped(r, axis, L=L_F, th=TH_F, wd=0.5, wa=0.5, kL=K_L, kth=5.0):
    ed = np.maximum(0.0, np.linalg.norm(r, axis=-1) - L) / L
    ea = np.maximum(0.0, ref_angle(r, axis) - th) / th
    return wd * np.exp(-kL * ed * ed) + wa * np.exp(-kth * ea * ea)


def drone_params(overrides=()):
    """The drone's own kernel parameters (its ``Params``) of drone_2v1."""
    return drone.make_params(load_task("drone_2v1", list(overrides)))


# ------------------------------------------------------------------ test kernels


@wp.kernel
def k_dynamics(
    p: drone.Params,
    r: wp.array(dtype=wp.vec3),
    v: wp.array(dtype=wp.vec3),
    u: wp.array(dtype=wp.vec3),
    w: wp.array(dtype=wp.vec3),
    h: wp.array(dtype=float),
    tp: wp.array(dtype=float),
    r1: wp.array(dtype=wp.vec3),
    v1: wp.array(dtype=wp.vec3),
    vb: wp.array(dtype=wp.vec3),
    rp: wp.array(dtype=wp.vec3),
    v0: wp.array(dtype=wp.vec3),
    off: wp.array(dtype=wp.vec3),
    viol: wp.array(dtype=wp.int32),
    oob: wp.array(dtype=wp.int32),
):
    i = wp.tid()
    a, b = drone.substep(r[i], v[i], u[i], w[i], h[i], 0, p)
    r1[i] = a
    v1[i] = b
    vb[i] = drone.begin_decision(v[i], u[i], p)
    rp[i] = drone.predict(r[i], v[i], tp[i], p)
    v0[i] = drone.initial_velocity(r[i], p)
    o = drone.keepin_offset(r[i], v[i], p)
    off[i] = o
    viol[i] = 0
    if drone.keepin_violated(o):
        viol[i] = 1
    oob[i] = 0
    if drone.out_of_bounds(r[i], p):
        oob[i] = 1


@wp.kernel
def k_cone(
    p: drone.Params,
    r: wp.array(dtype=wp.vec3),
    ve: wp.array(dtype=wp.vec3),
    L: float,
    th: float,
    d_min: float,
    inside: wp.array(dtype=wp.int32),
    axis: wp.array(dtype=wp.vec3),
):
    i = wp.tid()
    u = drone.cone_axis(ve[i], p)
    axis[i] = u
    inside[i] = 0
    if K.in_cone(r[i], u, L, th, d_min):
        inside[i] = 1


@wp.kernel
def k_nearest(
    r: wp.array(dtype=wp.vec3),
    ob: wp.array2d(dtype=wp.vec4),
    k_max: int,
    vec: wp.array(dtype=wp.vec3),
    d: wp.array(dtype=float),
):
    g = wp.tid()
    a, b = K.nearest_obstacle(r[g], ob, g, k_max)
    vec[g] = a
    d[g] = b


def vec3_array(x, device):
    return wp.array(np.asarray(x, dtype=np.float32), dtype=wp.vec3, device=device)


# ------------------------------------------------------------------ the domain module


def test_domain_interface():
    mod = get_domain("drone")
    orbit = get_domain("orbit")
    assert mod is drone
    assert (mod.NAME, mod.CONTROL_TO_SI, mod.IMPULSIVE) == ("drone", 1.0, False)
    for name in ("begin_decision", "substep", "predict", "cone_axis", "initial_velocity", "keepin_offset",
                 "keepin_violated", "out_of_bounds"):
        f, ref = getattr(mod, name), getattr(orbit, name)
        assert type(f) is type(ref), name  # a Warp function with the orbit domain's signature
        assert list(f.input_types) == list(ref.input_types), name
    p = params_from_config(load_task("drone_2v1"), drone)
    d = drone_params()
    # Table 10 / DESIGN.md values reach the kernel parameters (the game's and the domain's) in kernel units (m, s)
    assert (p.num_pursuers, p.horizon_steps, p.substeps) == (2, 150, 2)  # 30 s of 0.2 s decisions, 0.1 s steps
    assert p.decision_dt == pytest.approx(0.2)
    assert (p.u_max_p, p.u_max_e, p.u_to_si, d.speed_max) == (5.0, 5.0, 1.0, 10.0)
    assert (p.d_safe_pp, p.d_safe_pe) == (2.0, 2.0)
    assert tuple(d.arena_lo) == (-200.0, -200.0, 0.0) and tuple(d.arena_hi) == (200.0, 200.0, 50.0)
    q = params_from_config(load_task("drone_2v1", ["game.perturbation=0.05"]), drone)
    assert q.sigma_a == pytest.approx(0.05 * 5.0)  # a fraction of a_max, not of a_max / dt


@pytest.mark.parametrize("device", DEVICES)
def test_dynamics_closed_form(device):
    rng = np.random.default_rng(1)
    N = 4096
    r = rng.uniform(-250, 250, (N, 3)) * np.array([1, 1, 0.2]) + np.array([0, 0, 25])
    v = rng.normal(0, 5, (N, 3))  # some start above the speed limit
    u = rng.normal(0, 3, (N, 3))
    w = rng.normal(0, 0.5, (N, 3))
    h = rng.uniform(0.01, 0.3, N)
    tp = rng.uniform(0, 2, N)
    # explicit boundary points: on the ground / walls / ceiling (inside), just beyond them (outside)
    edge = np.array([[0, 0, 0], [0, 0, -0.01], [200, 0, 10], [200.01, 0, 10], [-200, -200, 0], [0, -200.01, 5],
                     [0, 0, 50], [0, 0, 50.01], [-200.5, 0, 10], [0, 199.99, 49.99]], dtype=np.float64)
    r[: len(edge)] = edge
    v[len(edge):len(edge) + 4] = 0.0  # zero velocity, zero control: stays put
    u[len(edge):len(edge) + 4] = 0.0
    w[len(edge):len(edge) + 4] = 0.0
    r, v, u, w = (x.astype(np.float32).astype(np.float64) for x in (r, v, u, w))
    h = h.astype(np.float32).astype(np.float64)
    tp = tp.astype(np.float32).astype(np.float64)
    outs = [wp.zeros(N, dtype=wp.vec3, device=device) for _ in range(6)] + [wp.zeros(N, dtype=wp.int32, device=device)
                                                                             for _ in range(2)]
    wp.launch(k_dynamics, N, inputs=[drone_params(), vec3_array(r, device), vec3_array(v, device), vec3_array(u, device),
                                     vec3_array(w, device), wp.array(h.astype(np.float32), device=device),
                                     wp.array(tp.astype(np.float32), device=device)], outputs=outs, device=device)
    r1, v1, vb, rp, v0, off, viol, oob = (o.numpy().astype(np.float64) for o in outs)
    # constant acceleration over the step, then the speed clip
    a = u + w
    vfree = v + a * h[:, None]
    s = np.linalg.norm(vfree, axis=-1)
    ref_v = np.where((s > VMAX)[:, None], vfree * (VMAX / np.maximum(s, 1e-300))[:, None], vfree)
    np.testing.assert_allclose(v1, ref_v, rtol=1e-5, atol=1e-5)
    assert np.linalg.norm(v1, axis=-1).max() <= VMAX * (1 + 1e-6)
    free = s <= VMAX * (1 - 1e-4)
    assert free.sum() > N // 4 and (~free).sum() > N // 10  # both branches are exercised
    closed = r + v * h[:, None] + 0.5 * a * h[:, None] ** 2  # the paper's update where the limit does not bind
    np.testing.assert_allclose(r1[free], closed[free], rtol=1e-6, atol=2e-4)
    np.testing.assert_allclose(r1[~free], (r + 0.5 * h[:, None] * (v + ref_v))[~free], rtol=1e-6, atol=2e-4)
    # a drone at the limit, thrusting forward, covers exactly v_max h per step
    lim = (np.linalg.norm(v, axis=-1) > VMAX) & ~free
    assert lim.sum() > 10
    assert (np.linalg.norm(r1 - r, axis=-1)[lim] <= h[lim] * np.maximum(np.linalg.norm(v, axis=-1)[lim], VMAX) * (1 + 1e-5)).all()
    # the rest of the interface
    np.testing.assert_array_equal(vb, v)  # no impulse: control is held over the step
    np.testing.assert_allclose(rp, r + v * tp[:, None], rtol=1e-6, atol=1e-4)
    np.testing.assert_array_equal(v0, 0.0)
    centre, half = (LO + HI) / 2, (HI - LO) / 2
    np.testing.assert_allclose(off, (r - centre) / half, rtol=1e-6, atol=1e-6)
    ref_viol = np.abs((r - centre) / half).max(-1) > 1.0
    np.testing.assert_array_equal(viol.astype(bool), ref_viol)
    np.testing.assert_array_equal(oob.astype(bool), ref_out_of_box(r))
    assert list(oob[: len(edge)]) == [0, 1, 0, 1, 0, 1, 0, 1, 1, 0]
    assert 0 < ref_viol.sum() < N  # both branches


# ------------------------------------------------------------------ the cone with a moving axis

S45 = math.sin(math.radians(44.0)), math.cos(math.radians(44.0))
S46 = math.sin(math.radians(46.0)), math.cos(math.radians(46.0))
# (pursuer relative to evader [m], evader velocity [m/s], inside?) for L = 5 m, theta = 45 deg, d_safe 2 m,
# axis -v_e/|v_e|, falling back to -x below 0.5 m/s
CONE_TABLE = [
    ((-4, 0, 0), (5, 0, 0), True),  # behind a +x-moving evader
    ((4, 0, 0), (5, 0, 0), False),  # in front of it
    ((-4 * S45[1], 4 * S45[0], 0), (5, 0, 0), True),  # 44 deg off the axis
    ((-4 * S46[1], 4 * S46[0], 0), (5, 0, 0), False),  # 46 deg off the axis
    ((-1.5, 0, 0), (5, 0, 0), False),  # closer than d_safe
    ((-2.5, 0, 0), (5, 0, 0), True),
    ((-4.9, 0, 0), (5, 0, 0), True),
    ((-5.5, 0, 0), (5, 0, 0), False),  # beyond L
    ((0, 4, 0), (0, -3, 0), True),  # evader moving -y: tail is +y
    ((0, -4, 0), (0, -3, 0), False),
    ((-4, 0, 0), (0, -3, 0), False),  # 90 deg
    ((0, 0, -3), (0, 0, 2), True),  # climbing evader: tail below
    ((0, 0, 3), (0, 0, 2), False),
    ((-2.4, -3.2, 0), (3, 4, 0), True),  # oblique velocity
    ((3.2, -2.4, 0), (3, 4, 0), False),  # perpendicular to it
    ((0, -4, 0), (0, 0.5, 0), True),  # exactly at axis_min_speed: the velocity axis (-y)
    ((-4, 0, 0), (0, 0.5, 0), False),
    ((-4, 0, 0), (0, 0.49, 0), True),  # slower: the fixed fallback axis -x
    ((0, -4, 0), (0, 0.49, 0), False),
    ((-4, 0, 0), (0, 0.3, 0.1), True),
    ((-4, 0, 0), (0, 0, 0), True),  # at rest: fallback
    ((4, 0, 0), (0, 0, 0), False),
    ((0, 0, 0), (5, 0, 0), False),  # at the apex (inside d_safe)
]


@pytest.mark.parametrize("device", DEVICES)
def test_cone_moving_axis_table(device):
    r = np.array([c[0] for c in CONE_TABLE], dtype=np.float64)
    ve = np.array([c[1] for c in CONE_TABLE], dtype=np.float64)
    want = np.array([c[2] for c in CONE_TABLE])
    N = len(CONE_TABLE)
    inside = wp.zeros(N, dtype=wp.int32, device=device)
    axis = wp.zeros(N, dtype=wp.vec3, device=device)
    wp.launch(k_cone, N, inputs=[drone_params(), vec3_array(r, device), vec3_array(ve, device), L_F, TH_F, 2.0],
              outputs=[inside, axis], device=device)
    np.testing.assert_array_equal(inside.numpy().astype(bool), want)
    np.testing.assert_allclose(axis.numpy(), ref_axis(ve), atol=1e-6)


@pytest.mark.parametrize("device", DEVICES)
def test_cone_axis_random(device):
    rng = np.random.default_rng(2)
    N = 2048
    ve = rng.normal(size=(N, 3))
    ve = ve / np.linalg.norm(ve, axis=-1, keepdims=True) * rng.uniform(0, 12, (N, 1))  # ~4% below 0.5 m/s
    r = rng.uniform(-7, 7, (N, 3))
    ve, r = ve.astype(np.float32).astype(np.float64), r.astype(np.float32).astype(np.float64)
    inside = wp.zeros(N, dtype=wp.int32, device=device)
    axis = wp.zeros(N, dtype=wp.vec3, device=device)
    wp.launch(k_cone, N, inputs=[drone_params(), vec3_array(r, device), vec3_array(ve, device), L_F, TH_F, 2.0],
              outputs=[inside, axis], device=device)
    u = ref_axis(ve)
    np.testing.assert_allclose(axis.numpy(), u, atol=1e-6)
    d = np.linalg.norm(r, axis=-1)
    ang = ref_angle(r, u)
    want = (d >= 2.0) & (d <= L_F) & (ang <= TH_F)
    clear = (np.abs(d - 2.0) > 1e-4) & (np.abs(d - L_F) > 1e-4) & (np.abs(ang - TH_F) > 1e-4)
    np.testing.assert_array_equal(inside.numpy().astype(bool)[clear], want[clear])
    assert want.sum() > 20 and (np.linalg.norm(ve, axis=-1) < 0.5).sum() > 20


@pytest.mark.parametrize("device", DEVICES)
def test_capture_through_engine(device):
    """The engine's capture uses the axis of the evader's velocity after the step (table above)."""
    cases = [c for c in CONE_TABLE if np.linalg.norm(c[0]) > 2.05]  # leave out the collisions
    G = len(cases)
    g = make_game(G=G, device=device)
    re = np.array([0.0, 0.0, 25.0])
    pos = np.zeros((G, 3, 3))
    vel = np.zeros((G, 3, 3))
    for k, (r, ve, _) in enumerate(cases):
        pos[k] = [re + r, [-60.0, 60.0, 40.0], re]  # pursuer 1 far away, at rest
        vel[k] = [ve, [0, 0, 0], ve]  # pursuer 0 flies with the evader: the relative state is constant
    set_state(g, pos, vel)
    set_actions(g, np.zeros((G, 3, 3)))
    g.step()
    want = np.array([c[2] for c in cases])
    cause = npy(g.t.cause).astype(int)
    np.testing.assert_array_equal(cause, np.where(want, K.CAPTURE, K.NONE))
    # the prediction reward of pursuer 0: r + v t_p with zero relative velocity is r itself
    r_rel = np.array([c[0] for c in cases], dtype=np.float64)
    ax = ref_axis(np.array([c[1] for c in cases], dtype=np.float64))
    np.testing.assert_allclose(npy(g.t.terms)[:, 0, K.R_PRED], ref_shaped(r_rel, ax), rtol=1e-5, atol=1e-6)
    np.testing.assert_allclose(npy(g.t.terms)[want, 0, K.R_TERM], 200.0)  # +phi on capture


@pytest.mark.parametrize("device", DEVICES)
def test_capture_between_decisions(device):
    """The cone is checked after every substep: a pursuer that flies through it within one decision
    is captured there (and its state is the one of that substep), though it is outside at the end."""
    # one decision of 1 s in ten 0.1 s substeps; a still evader (fallback axis -x, its tail)
    g = Game(load_task("drone_2v1", ["game.decision_interval=1.0", "game.substeps=10"] + RAW), 2, device=device)
    g.curriculum.set_final()
    re = np.array([0.0, 0.0, 25.0])
    pos = np.zeros((2, 3, 3))
    vel = np.zeros((2, 3, 3))
    for k, y in enumerate([2.5, 6.0]):  # game 1 passes 6 m to the side: never inside
        pos[k] = [re + [-7.0, y, 0.0], [-60.0, 60.0, 40.0], re]
        vel[k] = [[10.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]]
    set_state(g, pos, vel)
    set_actions(g, np.zeros((2, 3, 3)))
    g.step()
    # NumPy reference: substep by substep, the first substep inside the final cone
    r, first = np.array([-7.0, 2.5, 0.0]), None
    for k in range(10):
        r = r + np.array([10.0, 0.0, 0.0]) * 0.1
        d, ang = np.linalg.norm(r), ref_angle(r[None], FALLBACK[None])[0]
        if first is None and 2.0 <= d <= L_F and ang <= TH_F:
            first = k + 1
    assert first == 3  # at x = -4: 4.7 m, 32 deg; at the decision's end (x = +3) it is 135 deg off the axis
    np.testing.assert_array_equal(npy(g.t.cause).astype(int), [K.CAPTURE, K.NONE])
    final = npy(g.t.final_pos)[0, 0] - npy(g.t.final_pos)[0, 2]
    np.testing.assert_allclose(final, [-7.0 + 10.0 * 0.1 * first, 2.5, 0.0], atol=1e-4)


@pytest.mark.parametrize("device", DEVICES)
def test_prediction_reward_uses_linear_projection(device):
    G = 512
    g = make_game(G=G, device=device)
    rng = np.random.default_rng(3)
    pos = npy(g.t.pos)
    vel = rng.normal(0, 4, (G, 3, 3))
    set_state(g, pos, vel)
    acts = rng.normal(0, 0.7, (G, 3, 3))
    set_actions(g, acts)
    p0, v0 = pos.copy(), npy(g.t.vel)
    g.step()
    a = AMAX * acts / np.maximum(1.0, np.linalg.norm(acts, axis=-1, keepdims=True))
    vmax = np.array([VMAX, VMAX, g.cfg["drone"]["evader_speed_max"]])[None, :, None]  # the evader's own limit
    p1, v1 = ref_substep(p0, v0, a, DT, vmax)
    done = npy(g.t.done).astype(bool)
    assert done.mean() < 0.05
    np.testing.assert_allclose(npy(g.t.pos)[~done], p1[~done], atol=1e-4)  # rewards: every game, before its reset
    ax = ref_axis(v1[:, 2])
    tp = g.cfg["curriculum"]["tp"][1]  # final t_p [s]
    assert tp > 1.0  # the task's 4 s, not a default
    for i in range(2):
        pred = (p1[:, i] - p1[:, 2]) + (v1[:, i] - v1[:, 2]) * tp
        np.testing.assert_allclose(npy(g.t.terms)[:, i, K.R_PRED], ref_shaped(pred, ax), rtol=1e-4, atol=1e-5)
    best = np.maximum(ref_shaped((p1[:, 0] - p1[:, 2]) + (v1[:, 0] - v1[:, 2]) * tp, ax),
                      ref_shaped((p1[:, 1] - p1[:, 2]) + (v1[:, 1] - v1[:, 2]) * tp, ax))
    np.testing.assert_allclose(npy(g.t.terms)[:, 2, K.R_PRED], -best, rtol=1e-4, atol=1e-5)


# ------------------------------------------------------------------ control through the engine


@pytest.mark.parametrize("device", DEVICES)
def test_control_clipping(device):
    G = 384
    g = make_game(G=G, device=device, overrides=["game.evader_u_max=3.0"])
    rng = np.random.default_rng(4)
    d = rng.normal(size=(G, 3, 3))
    d /= np.linalg.norm(d, axis=-1, keepdims=True)
    acts = np.zeros((G, 3, 3))
    acts[0::3] = 10.0 * d[0::3]  # 10x the cap
    acts[1::3] = 0.0  # zero
    acts[2::3] = d[2::3] * rng.uniform(0, 2, (len(acts[2::3]), 3, 1))  # random directions and norms
    acts = acts.astype(np.float32).astype(np.float64)
    set_actions(g, acts)
    p0, v0 = npy(g.t.pos), npy(g.t.vel)
    np.testing.assert_array_equal(v0, 0.0)
    g.step()
    cap = np.array([AMAX, AMAX, 3.0])[None, :, None]
    n = np.linalg.norm(acts, axis=-1, keepdims=True)
    want = cap * acts / np.maximum(1.0, n)
    np.testing.assert_allclose(npy(g.control), want, rtol=1e-5, atol=1e-6)
    np.testing.assert_allclose(np.linalg.norm(npy(g.control), axis=-1)[0::3], np.broadcast_to(cap[0, :, 0], (G // 3, 3)),
                               rtol=1e-6)
    done = npy(g.t.done).astype(bool)
    v1 = np.where(done[:, None, None], npy(g.t.final_vel), npy(g.t.vel))
    p1 = np.where(done[:, None, None], npy(g.t.final_pos), npy(g.t.pos))
    np.testing.assert_allclose(v1, want * DT, rtol=1e-5, atol=1e-6)  # from rest: v = a dt
    np.testing.assert_allclose(p1, p0 + 0.5 * want * DT**2, rtol=1e-6, atol=1e-4)
    eff = -1e-4 * (want**2).sum(-1)  # lambda_eff = mu_eff = 1, beta = 1e-4 per (m/s^2)^2
    np.testing.assert_allclose(npy(g.t.terms)[..., K.R_EFF], eff, rtol=1e-5, atol=1e-9)
    # the effort is the delta-v [m/s] of the decision: |a| T_d (here one decision of DT)
    np.testing.assert_allclose(npy(g.t.effort)[~done], np.linalg.norm(want, axis=-1)[~done] * DT, rtol=1e-5, atol=1e-6)
    assert g.read_stats()["bad_actions"] == 0


@pytest.mark.parametrize("device", DEVICES)
def test_perturbation_is_an_acceleration(device):
    G = 4096
    g = make_game(G=G, device=device, overrides=["game.perturbation=0.05"])
    set_actions(g, np.zeros((G, 3, 3)))
    g.step()
    w = npy(g.perturb)
    assert abs(w.std() / (0.05 * AMAX) - 1.0) < 0.03  # sigma_a = 5% of a_max per axis
    assert abs(w.mean()) < 0.01
    done = npy(g.t.done).astype(bool)
    v1 = np.where(done[:, None, None], npy(g.t.final_vel), npy(g.t.vel))
    np.testing.assert_allclose(v1, w * DT, rtol=1e-5, atol=1e-7)


@pytest.mark.parametrize("device", DEVICES)
def test_huge_finite_actions_clip_to_the_cap(device):
    """Finite actions up to FLT_MAX keep their direction at the cap (no overflow to zero or NaN)."""
    G = 4
    g = make_game(G=G, device=device)
    acts = np.zeros((G, 3, 3))
    for k, m in enumerate((1e20, 1e30, 1e37, 3e38)):
        acts[k, 2] = [m, -0.5 * m, 0.0]
    set_actions(g, acts)
    g.step()
    u = npy(g.control)[:, 2]
    want = AMAX * np.array([1.0, -0.5, 0.0]) / math.sqrt(1.25)
    np.testing.assert_allclose(u, np.broadcast_to(want, u.shape), rtol=1e-5)


# ------------------------------------------------------------------ engine trajectories and game ends


@pytest.mark.parametrize("device", DEVICES)
def test_constant_acceleration_trajectory(device):
    """40 steps of held commands vs the closed form of speed-limited constant acceleration."""
    G = 64
    g = make_game(G=G, device=device, seed=7)
    p0 = npy(g.t.pos)
    dirs = np.array([[0, 0, 1.0], [0, -1.0 / math.sqrt(2), 1.0 / math.sqrt(2)], [1.0, 0, 0]])
    mags = np.array([1.0, 0.6, 1.0])  # a = 5, 3, 5 m/s^2
    set_actions(g, np.broadcast_to(dirs * mags[:, None], (G, 3, 3)))
    a = AMAX * dirs * mags[:, None]
    pr, vr = p0.copy(), np.zeros_like(p0)
    for k in range(1, 41):
        g.step()
        assert npy(g.t.done).sum() == 0
        pr, vr = ref_substep(pr, vr, a[None], DT)
        np.testing.assert_allclose(npy(g.t.vel), vr, atol=2e-5)
        np.testing.assert_allclose(npy(g.t.pos), pr, atol=1e-3)
        t = k * DT
        # closed form for a = 5 m/s^2 from rest: the limit is reached at t = 2 s, on a step boundary
        s = np.where(t <= 2.0, 0.5 * AMAX * t * t, 10.0 + VMAX * (t - 2.0))
        speed = min(AMAX * t, VMAX)
        for i in (0, 2):
            np.testing.assert_allclose(npy(g.t.pos)[:, i], p0[:, i] + s * dirs[i], atol=1e-3)
            np.testing.assert_allclose(np.linalg.norm(npy(g.t.vel)[:, i], axis=-1), speed, atol=2e-5)
        np.testing.assert_allclose(np.linalg.norm(npy(g.t.vel)[:, 1], axis=-1), min(3.0 * t, VMAX), atol=2e-5)


@pytest.mark.parametrize("device", DEVICES)
def test_evader_speed_limit_is_its_own(device):
    """drone.evader_speed_max limits the evader only: full thrust along +x from rest, closed form."""
    G, VE = 32, 6.0
    g = make_game(G=G, device=device, seed=3, overrides=[f"drone.evader_speed_max={VE}"])
    assert g.domain_params.speed_max_e == VE and g.domain_params.speed_max == VMAX
    p0 = npy(g.t.pos)
    set_actions(g, np.broadcast_to(np.array([[1.0, 0, 0]] * 3), (G, 3, 3)))
    for k in range(1, 31):
        g.step()
        t = k * DT
        # the evader (agent 2) reaches its limit at t = 1.2 s, the pursuers theirs at t = 2 s
        for i, vmax in ((0, VMAX), (1, VMAX), (2, VE)):
            t_lim = vmax / AMAX
            s = 0.5 * AMAX * t * t if t <= t_lim + 1e-9 else 0.5 * vmax * t_lim + vmax * (t - t_lim)
            np.testing.assert_allclose(npy(g.t.pos)[:, i, 0], p0[:, i, 0] + s, atol=1e-3)
            np.testing.assert_allclose(np.linalg.norm(npy(g.t.vel)[:, i], axis=-1), min(AMAX * t, vmax), atol=2e-5)


@pytest.mark.parametrize("device", DEVICES)
def test_substeps_repeat_the_decision(device):
    """A decision of k substeps equals k one-substep decisions with the action held (same physics and limits)."""
    G = 64
    fine = make_game(G=G, device=device, seed=5)
    coarse = Game(load_task("drone_2v1", ["game.decision_interval=0.2", "game.substeps=2"] + SAME_LIMIT + RAW), G, device=device,
                  seed=5)
    coarse.curriculum.set_final()
    assert coarse.horizon_steps * 2 == fine.horizon_steps
    rng = np.random.default_rng(4)
    ended = np.zeros(G, dtype=bool)  # games that ended (and restarted) in either are compared no further
    for k in range(25):  # random held commands, strong enough to reach the speed limit
        a = rng.normal(0.0, 0.8, (G, 3, 3))
        set_actions(coarse, a)
        coarse.step()
        ended |= npy(coarse.t.done) != 0
        for _ in range(2):
            set_actions(fine, a)
            fine.step()
            ended |= npy(fine.t.done) != 0
        live = ~ended
        np.testing.assert_allclose(npy(coarse.t.pos)[live], npy(fine.t.pos)[live], atol=1e-3)
        np.testing.assert_allclose(npy(coarse.t.vel)[live], npy(fine.t.vel)[live], atol=1e-4)
    assert live.sum() > G // 2
    assert np.abs(npy(coarse.t.vel)).max() > 5.0


@pytest.mark.parametrize("device", DEVICES)
def test_zero_actions_time_out(device):
    """Nobody moves: every game ends at t_f = 30 s (300 decisions) with the failure branch of R_terminal."""
    G = 96
    g = make_game(G=G, device=device)
    p0 = npy(g.t.pos)
    set_actions(g, np.zeros((G, 3, 3)))
    for k in range(1, 301):
        g.step()
        done = npy(g.t.done)
        if k < 300:
            assert done.sum() == 0
            if k == 120:
                np.testing.assert_allclose(npy(g.t.obs_p)[:, 12 + 6], (300 - 120) / 300, rtol=1e-6)
    assert done.all()
    assert (npy(g.t.cause) == K.TIMEOUT).all()
    np.testing.assert_array_equal(npy(g.t.final_pos), p0)
    err = np.minimum(ref_terminal_error(p0[:, 0] - p0[:, 2], FALLBACK), ref_terminal_error(p0[:, 1] - p0[:, 2], FALLBACK))
    psi = g.cfg["rewards"]["psi"]
    np.testing.assert_allclose(npy(g.t.terms)[:, 0, K.R_TERM], -psi * err, rtol=1e-5)
    np.testing.assert_allclose(npy(g.t.terms)[:, 2, K.R_TERM], psi * err, rtol=1e-5)
    s = g.read_stats()
    assert s["games"] == G and s["rate_timeout"] == 1.0 and s["game_length"] == 300.0
    dist = np.minimum(np.linalg.norm(p0[:, 0] - p0[:, 2], axis=-1), np.linalg.norm(p0[:, 1] - p0[:, 2], axis=-1))
    assert s["final_distance"] == pytest.approx(dist.mean(), rel=1e-5)


# (agent moved, its position, its velocity, expected cause; None: the evader leaves the arena)
BOUNDS_TABLE = [
    (0, (-30, 0, 0.2), (0, 0, -4), K.P_CRASH),  # pursuer into the ground
    (0, (-30, 0, 0.2), (0, 0, 4), K.NONE),
    (1, (-30, 20, 49.8), (0, 0, 4), K.P_CRASH),  # pursuer through the ceiling
    (0, (-199.8, 0, 25), (-4, 0, 0), K.P_CRASH),  # pursuer through a wall
    (1, (-30, 199.8, 25), (0, 4, 0), K.P_CRASH),
    (1, (-30, 199.8, 25), (0, -4, 0), K.NONE),
    (2, (0, 0, 0.2), (0, 0, -4), K.E_CRASH),  # evader into the ground
    (2, (0, 0, 0.2), (0, 0, 4), K.NONE),
    (2, (0, 0, 0.0), (0, 0, 0), K.NONE),  # resting on the ground is allowed
    (2, (0, 0, 49.8), (0, 0, 4), None),  # evader through the ceiling
    (2, (199.8, 0, 25), (4, 0, 0), None),  # evader through a wall
    (2, (0, -199.8, 25), (0, -4, 0), None),
    (2, (0, -199.8, 25), (0, 4, 0), K.NONE),
]


def step_bounds_table(device, net: bool):
    """One game per BOUNDS_TABLE row (its agent at its position and velocity, the others still mid-arena), one
    decision of zero actions, with or without drone.evader_net: (game, positions, velocities, causes)."""
    G = len(BOUNDS_TABLE)
    g = make_game(G=G, device=device, overrides=[f"drone.evader_net={str(net).lower()}"])
    pos = np.tile(np.array([[-30.0, 0, 25], [-30.0, 20, 25], [0.0, 0, 25]]), (G, 1, 1))
    vel = np.zeros((G, 3, 3))
    for k, (a, r, v, _) in enumerate(BOUNDS_TABLE):
        pos[k, a], vel[k, a] = r, v
    set_state(g, pos, vel)
    set_actions(g, np.zeros((G, 3, 3)))
    g.step()
    cause = npy(g.t.cause).astype(int)
    return g, pos, vel, cause


@pytest.mark.parametrize("device", DEVICES)
def test_ground_and_arena(device):
    """The arena's rules without the net (drone.evader_net: false): who is at fault for leaving it, and what each
    side is paid."""
    g, _, _, cause = step_bounds_table(device, net=False)
    rw, gm = g.cfg["rewards"], g.cfg["game"]
    psi, crash, phi, cap = rw["psi"], rw["crash_penalty"], rw["phi"], rw["terminal_error_max"]
    # the fault rule by hand: decisions left (all but this first one, plus one) times the largest loss per decision
    left = round(gm["horizon"] / gm["decision_interval"])
    fault_p = rw["beta"] * gm["pursuer_u_max"] ** 2
    fault_e = rw["wd_pred"] + rw["wa_pred"] + rw["beta"] * gm["evader_u_max"] ** 2
    terms = npy(g.t.terms)
    fp, fv = npy(g.t.final_pos), npy(g.t.final_vel)
    for k, (a, r, v, want) in enumerate(BOUNDS_TABLE):
        ax = ref_axis(fv[k, 2])
        err = min(ref_terminal_error(fp[k, i] - fp[k, 2], ax) for i in range(2))
        if want is None:  # the evader leaves the arena
            assert cause[k] == K.KEEPIN, k
        else:
            assert cause[k] == want, (k, cause[k], want)
        if want in (None, K.E_CRASH):  # the evader's fault: it pays the fault penalty, the pursuers see a time-out
            np.testing.assert_allclose(terms[k, :2, K.R_TERM], -psi * min(err, cap), rtol=1e-5)
            np.testing.assert_allclose(terms[k, 2, K.R_TERM], -(phi + left * fault_e) - rw["evader_fault_penalty"], rtol=1e-5)
        if want == K.P_CRASH:  # the pursuers' fault: the fault penalty and crash_penalty; the evader sees a time-out
            np.testing.assert_allclose(terms[k, :2, K.R_TERM], -(psi * cap + left * fault_p) - crash, rtol=1e-5)
            np.testing.assert_allclose(terms[k, 2, K.R_TERM], psi * min(err, cap), rtol=1e-5)
        if want == K.NONE:
            np.testing.assert_array_equal(terms[k, :, K.R_TERM], 0.0)
    # the evader's keep-in offset observation is its position in the arena, in half extents
    ok = cause == K.NONE
    centre, half = (LO + HI) / 2, (HI - LO) / 2
    np.testing.assert_allclose(npy(g.t.obs_e)[ok, 12:15], (npy(g.t.pos)[ok, 2] - centre) / half, atol=1e-6)
    s = g.read_stats()
    assert s["games"] == (cause != K.NONE).sum()
    assert s["rate_pursuer_crash"] * s["games"] == pytest.approx(sum(1 for c in BOUNDS_TABLE if c[3] == K.P_CRASH))


@pytest.mark.parametrize("device", DEVICES)
def test_ground_crash_step_from_actions(device):
    """Full thrust down: the game ends at the first decision that takes the agent below z = 0."""
    G = 64
    g = make_game(G=G, device=device, seed=11)
    p0 = npy(g.t.pos)
    acts = np.zeros((G, 3, 3))
    acts[0::2, 2] = [0, 0, -1]  # even games: the evader dives
    acts[1::2, :2] = [0, 0, -1]  # odd games: both pursuers dive
    set_actions(g, acts)
    pr, vr = p0.copy(), np.zeros_like(p0)
    want_step = np.full(G, -1)
    for k in range(1, 40):
        pr, vr = ref_substep(pr, vr, AMAX * acts, DT)
        hit = (pr[..., 2] < 0).any(-1) & (want_step < 0)
        assert (np.abs(pr[..., 2][hit]) > 1e-4).all()  # no borderline case
        want_step[hit] = k
    assert (want_step > 0).all()
    got_step = np.full(G, -1)
    got_cause = np.zeros(G, int)
    for k in range(1, 40):
        g.step()
        d = npy(g.t.done).astype(bool) & (got_step < 0)
        got_step[d] = k
        got_cause[d] = npy(g.t.cause)[d]
    np.testing.assert_array_equal(got_step, want_step)
    np.testing.assert_array_equal(got_cause[0::2], K.E_CRASH)
    np.testing.assert_array_equal(got_cause[1::2], K.P_CRASH)


# ------------------------------------------------------------------ obstacles


@pytest.mark.parametrize("device", DEVICES)
def test_nearest_obstacle_vs_numpy(device):
    rng = np.random.default_rng(5)
    N, k = 4096, 6
    ob = np.concatenate([rng.uniform(-50, 50, (N, k, 3)), rng.uniform(1, 10, (N, k, 1))], -1)
    ob[..., 3] *= rng.random((N, k)) > 0.2  # some slots are empty (radius 0)
    ob[:8, :, 3] = 0.0  # no obstacle at all
    r = rng.uniform(-60, 60, (N, 3))
    r[8:200] = ob[8:200, 0, :3] + rng.normal(0, 1, (192, 3))  # near and inside spheres
    r[200:210] = ob[200:210, 1, :3]  # at a centre
    ob[200:210, 1, 3] = 5.0
    ob, r = ob.astype(np.float32).astype(np.float64), r.astype(np.float32).astype(np.float64)
    obw = wp.array(ob.astype(np.float32), dtype=wp.vec4, device=device)
    for k_max in (6, 4):
        vec = wp.zeros(N, dtype=wp.vec3, device=device)
        d = wp.zeros(N, dtype=float, device=device)
        wp.launch(k_nearest, N, inputs=[vec3_array(r, device), obw, k_max], outputs=[vec, d], device=device)
        rv, rd = ref_nearest(r, ob[:, :k_max])
        np.testing.assert_allclose(d.numpy(), rd, rtol=1e-5, atol=2e-5)
        # exactly at a centre the direction is undefined (the kernel keeps an earlier candidate's vector)
        off_centre = np.linalg.norm(ob[np.arange(N), np.argmin(np.where(ob[:, :k_max, 3] > 0, np.linalg.norm(
            ob[:, :k_max, :3] - r[:, None], axis=-1) - ob[:, :k_max, 3], np.inf), 1), :3] - r, axis=-1) > 1e-3
        assert (~off_centre).sum() >= 5
        np.testing.assert_allclose(vec.numpy()[off_centre], rv[off_centre], rtol=1e-4, atol=5e-5)
        assert (rd < 0).sum() > 50  # points inside obstacles
        np.testing.assert_array_equal(d.numpy()[:8], 1.0e3)
    # r + vec (all six spheres) lies on the surface of the nearest sphere
    vec = wp.zeros(N, dtype=wp.vec3, device=device)
    d = wp.zeros(N, dtype=float, device=device)
    wp.launch(k_nearest, N, inputs=[vec3_array(r, device), obw, 6], outputs=[vec, d], device=device)
    s = np.where(ob[..., 3] > 0, np.linalg.norm(ob[..., :3] - r[:, None], axis=-1) - ob[..., 3], np.inf)
    c = ob[np.arange(N), np.argmin(s, 1)]
    m = (np.arange(N) >= 8) & (np.linalg.norm(c[:, :3] - r, axis=-1) > 1e-3)
    surf = np.linalg.norm(r + vec.numpy() - c[:, :3], axis=-1)
    np.testing.assert_allclose(surf[m], c[m, 3], atol=2e-4)


def check_placement(pos, ob, cfg):
    """The task's placement rules for every game: returns the number of spheres placed per game."""
    o = cfg["obstacles"]
    c, rad = ob[..., :3], ob[..., 3]
    placed = rad > 0
    lo, hi = np.array(o["region_lo"]), np.array(o["region_hi"])
    assert ((c >= lo - 1e-4) & (c <= hi + 1e-4)).all(-1)[placed].all()
    assert ((rad >= o["radius"][0] - 1e-5) & (rad <= o["radius"][1] + 1e-5))[placed].all()
    # a gap of at least the clearance to every start position (so no sphere encloses the evader)
    gap = np.linalg.norm(pos[:, :, None] - c[:, None], axis=-1) - rad[:, None]  # [G, agents, k]
    assert (gap[np.broadcast_to(placed[:, None], gap.shape)] >= o["clearance"] - 1e-4).all()
    assert (np.linalg.norm(pos[:, 2, None] - c, axis=-1) > rad)[placed].all()
    # no two spheres overlap
    dc = np.linalg.norm(c[:, :, None] - c[:, None], axis=-1)
    both = placed[:, :, None] & placed[:, None, :] & ~np.eye(ob.shape[1], dtype=bool)[None]
    assert (dc >= rad[:, :, None] + rad[:, None, :] - 1e-4)[both].all()
    return placed.sum(1)


@pytest.mark.parametrize("device", DEVICES)
def test_obstacle_placement(device):
    G = 2048
    full = ["curriculum.obstacle_radius=[1.0, 1.0]"]  # the rules at full size (the fraction: test_obstacle_curriculum)
    g = make_game("drone_2v1_obstacles", G=G, device=device, seed=3, overrides=full)
    cfg = g.cfg
    ob, pos = npy(g.t.obstacles), npy(g.t.pos)
    assert ob.shape == (G, 6, 4)
    count = check_placement(pos, ob, cfg)
    assert (count == 6).mean() > 0.99
    assert len(np.unique(ob.reshape(G, -1), axis=0)) == G  # every game draws its own obstacles
    # deterministic per seed, different for another seed
    g2 = make_game("drone_2v1_obstacles", G=G, device=device, seed=3, overrides=full)
    np.testing.assert_array_equal(npy(g2.t.obstacles), ob)
    np.testing.assert_array_equal(npy(g2.t.pos), pos)
    g3 = make_game("drone_2v1_obstacles", G=G, device=device, seed=4, overrides=full)
    assert not np.isclose(npy(g3.t.obstacles), ob).all(-1).any()
    # the starts are Table 10's
    for i, c in enumerate(([0, 0, 10], [10, 0, 10], [100, 50, 10])):
        assert np.linalg.norm(pos[:, i] - c, axis=-1).max() <= 5.0 + 1e-4
    # in-place resets: a fresh, valid set of obstacles for the new starts (the evader dives to end its game)
    acts = np.zeros((G, 3, 3))
    acts[:, 2] = [0, 0, -1]
    set_actions(g, acts)
    renewed = np.zeros(G, bool)
    for _ in range(40):
        old = npy(g.t.obstacles)
        g.step()
        d = npy(g.t.done).astype(bool)
        if d.any():
            new = npy(g.t.obstacles)
            check_placement(npy(g.t.pos)[d], new[d], cfg)
            assert not np.isclose(new[d], old[d]).all(-1).any()
            renewed |= d
    assert renewed.all()


@pytest.mark.parametrize("device", DEVICES)
def test_obstacle_crash_reward_and_observation(device):
    """An agent 0.3 m from a sphere moving at 4 m/s: into it ends the game, away from it does not."""
    G = 1024
    g = make_game("drone_2v1_obstacles", G=G, device=device, seed=5)
    ob, pos = npy(g.t.obstacles), npy(g.t.pos)
    vel = np.zeros_like(pos)
    c, rad = ob[:, 0, :3], ob[:, 0, 3]
    assert (rad > 0).all()
    group = np.arange(G) % 4  # 0: evader toward, 1: evader away, 2: pursuer 0 toward, 3: pursuer 0 away
    agent = np.where(group < 2, 2, 0)
    other = np.where((group < 2)[:, None], pos[:, 0], pos[:, 2])  # keep the mover on the far side from its opponent
    nh = c - other
    nh[:, 2] = 0.0
    nh /= np.linalg.norm(nh, axis=-1, keepdims=True)
    start = c + (rad + 0.3)[:, None] * nh
    sign = np.where(group % 2 == 0, -1.0, 1.0)
    idx = np.arange(G)
    pos[idx, agent] = start
    vel[idx, agent] = sign[:, None] * 4.0 * nh
    set_state(g, pos, vel)
    set_actions(g, np.zeros((G, 3, 3)))
    _, d_start = ref_nearest(start, ob)
    p1 = pos + vel * DT
    # the start point is free (it could touch a neighbouring sphere), and no capture or collision can
    # interfere: every pursuer more than L + 1 m from the evader, the pursuers more than 2.05 m apart
    pe = np.linalg.norm(p1[:, :2] - p1[:, 2:], axis=-1).min(-1)
    valid = (d_start > 0.05) & (pe > L_F + 1.0) & (np.linalg.norm(p1[:, 0] - p1[:, 1], axis=-1) > 2.05)
    assert valid.mean() > 0.9
    g.step()
    _, d1 = ref_nearest(p1[idx, agent], ob)
    crash = d1 <= 0.0
    assert crash[group % 2 == 0].all()
    cause = npy(g.t.cause).astype(int)
    want = np.where(crash, np.where(agent == 2, K.E_CRASH, K.P_CRASH), K.NONE)
    np.testing.assert_array_equal(cause[valid], want[valid])
    # R_obstacle = -c exp(-d/scale) for every agent of the games that go on, at the state after the step
    go = valid & (cause == K.NONE)
    assert go.sum() > G // 3
    r_now = npy(g.t.pos)
    np.testing.assert_allclose(r_now[go], p1[go], atol=1e-4)
    c_obs, scale = g.cfg["obstacles"]["c"], g.cfg["obstacles"]["scale"]
    for a in range(3):
        vec, d = ref_nearest(r_now[:, a], ob)
        np.testing.assert_allclose(npy(g.t.terms)[go, a, K.R_OBS], -c_obs * np.exp(-np.maximum(d[go], 0.0) / scale),
                                   rtol=1e-4, atol=1e-7)
        rows = npy(g.t.obs_e) if a == 2 else npy(g.t.obs_p)[a::2]
        # the agent's own arena offset (24:27), then the nearest obstacle surface (27:31)
        np.testing.assert_allclose(rows[go, 24:27], (r_now[go, a] - (LO + HI) / 2) / ((HI - LO) / 2), atol=2e-6)
        np.testing.assert_allclose(rows[go, 27:30], vec[go] / 50.0, atol=2e-6)  # pos_scale 50 m
        np.testing.assert_allclose(rows[go, 30], np.minimum(d[go] / 50.0, 10.0), atol=2e-6)


@pytest.mark.parametrize("device", DEVICES)
@pytest.mark.parametrize("n", [2, 3])
def test_separation_term_vs_numpy(device, n):
    """R_separation: each pursuer pays c min(1, (R - d) / (R - d_safe_pp))^2 per teammate at d < R, at the state
    after the step; the evader nothing; the reward is the sum of the terms; the fault rule's per-decision bound
    counts c per teammate."""
    c, R, G = 2.5, 8.0, 256
    extra = [f"rewards.separation_c={c}", f"rewards.separation_range={R}"]
    if n == 3:
        extra += ["game.num_pursuers=3", "init.pursuers=[[0.0, 0.0, 10.0], [10.0, 0.0, 10.0], [0.0, 10.0, 10.0]]"]
    g = make_game(G=G, device=device, overrides=extra)
    rng = np.random.default_rng(4)
    # pursuers around (0, 0, 25) at 2.05-12 m from pursuer 0 (some inside R, some outside), the evader 60 m away
    pos = np.zeros((G, n + 1, 3))
    pos[:, 0] = [0.0, 0.0, 25.0]
    for j in range(1, n):
        u = rng.normal(size=(G, 3))
        u /= np.linalg.norm(u, axis=-1, keepdims=True)
        pos[:, j] = pos[:, 0] + rng.uniform(2.05, 12.0, size=(G, 1)) * u * np.array([1.0, 1.0, 0.5])
    pos[:, n] = [60.0, 0.0, 25.0]
    vel = np.zeros_like(pos)
    set_state(g, pos, vel)
    set_actions(g, np.zeros((G, n + 1, 3)))
    g.step()
    p1 = npy(g.t.pos)
    go = npy(g.t.cause).astype(int) == K.NONE
    assert go.sum() > G // 2  # the games whose pursuers 1 and 2 started inside d_safe_pp stopped
    want = np.zeros((G, n))
    for i in range(n):
        for j in range(n):
            if j != i:
                d = np.linalg.norm(p1[:, i] - p1[:, j], axis=-1)
                want[:, i] -= np.where(d < R, c * np.minimum(1.0, (R - d) / (R - 2.0)) ** 2, 0.0)
    assert (want[go] < 0).any() and (want[go] == 0).any()  # both sides of R are exercised
    terms = npy(g.t.terms)
    np.testing.assert_allclose(terms[go, :n, K.R_SEP], want[go], rtol=1e-4, atol=1e-6)
    assert np.all(terms[:, n, K.R_SEP] == 0.0)
    np.testing.assert_allclose(npy(g.t.rew_p).reshape(G, n)[go], terms[go, :n].sum(-1), rtol=1e-5, atol=1e-5)
    base = GameSpec.from_config(load_task("drone_2v1", TIMING + SAME_LIMIT + extra[2:]))
    spec = GameSpec.from_config(g.cfg)
    assert spec.fault_step_p == pytest.approx(base.fault_step_p + c * (n - 1))
    assert spec.fault_step_e == pytest.approx(base.fault_step_e)


@pytest.mark.parametrize("device", DEVICES)
def test_clearance_term_vs_numpy(device):
    """R_clearance: a pursuer pays c min(1, (R - m) / R)^2 at a margin m < R from the nearest face of the arena
    box (the ground included), at the state after the step; the evader nothing; the fault bound counts c."""
    c, R, G = 1.5, 6.0, 512
    extra = [f"rewards.clearance_c={c}", f"rewards.clearance_range={R}"]
    g = make_game(G=G, device=device, overrides=extra)
    rng = np.random.default_rng(5)
    # each pursuer 0.5-10 m inside a random face (or the ground), moving at up to 3 m/s; the evader in the middle
    pos = np.zeros((G, 3, 3))
    for a in range(2):
        p = rng.uniform(LO + 20.0, HI - np.array([20.0, 20.0, 20.0]) + np.array([0.0, 0.0, 10.0]), size=(G, 3))
        axis, side = rng.integers(0, 3, G), rng.integers(0, 2, G)
        depth = rng.uniform(0.5, 10.0, G)
        p[np.arange(G), axis] = np.where(side == 0, LO[axis] + depth, HI[axis] - depth)
        pos[:, a] = p
    pos[:, 1] += np.array([60.0, 0.0, 0.0]) * (np.abs(pos[:, 1, 0] - pos[:, 0, 0]) < 5.0)[:, None]  # apart
    pos[:, 1, 0] = np.clip(pos[:, 1, 0], LO[0] + 0.5, HI[0] - 0.5)
    pos[:, 2] = [0.0, 0.0, 25.0]
    vel = np.concatenate([rng.uniform(-3.0, 3.0, (G, 2, 3)), np.zeros((G, 1, 3))], axis=1)
    set_state(g, pos, vel)
    set_actions(g, np.zeros((G, 3, 3)))
    g.step()
    p1 = npy(g.t.pos)
    go = npy(g.t.cause).astype(int) == K.NONE
    assert go.sum() > G // 2
    margin = np.minimum((p1[:, :2] - LO).min(-1), (HI - p1[:, :2]).min(-1))
    want = np.where(margin < R, -c * np.minimum(1.0, (R - margin) / R) ** 2, 0.0)
    assert (want[go] < -0.5 * c).any() and (want[go] == 0).any()  # near a face, and beyond R
    terms = npy(g.t.terms)
    np.testing.assert_allclose(terms[go, :2, K.R_CLR], want[go], rtol=1e-4, atol=1e-5)
    assert np.all(terms[:, 2, K.R_CLR] == 0.0)
    np.testing.assert_allclose(npy(g.t.rew_p).reshape(G, 2)[go], terms[go, :2].sum(-1), rtol=1e-5, atol=1e-5)
    base = GameSpec.from_config(load_task("drone_2v1", TIMING + SAME_LIMIT))
    assert GameSpec.from_config(g.cfg).fault_step_p == pytest.approx(base.fault_step_p + c)


def test_separation_range_must_exceed_the_safety_distance():
    with pytest.raises(ConfigError, match="rewards.separation_range"):
        load_task("drone_2v1", ["rewards.separation_c=1.0", "rewards.separation_range=2.0"])
    load_task("drone_2v1", ["rewards.separation_range=2.0"])  # no term: no constraint
    with pytest.raises(ConfigError, match="rewards.clearance_range"):
        load_task("drone_2v1", ["rewards.clearance_c=1.0"])


# ------------------------------------------------------------------ initial states, determinism, stress


@pytest.mark.parametrize("device", DEVICES)
def test_initial_states(device):
    G = 4096
    g = make_game(G=G, device=device, seed=9)
    pos, vel = npy(g.t.pos), npy(g.t.vel)
    np.testing.assert_array_equal(vel, 0.0)
    for i, c in enumerate(([0, 0, 10], [10, 0, 10], [100, 50, 10])):
        u = (np.linalg.norm(pos[:, i] - c, axis=-1) / 5.0) ** 3  # uniform in the 5 m ball: (r/5)^3 ~ U(0, 1)
        assert u.max() <= 1.0 + 1e-4
        assert abs(u.mean() - 0.5) < 0.02 and abs(np.quantile(u, 0.9) - 0.9) < 0.02
        assert np.abs((pos[:, i] - c).mean(0)).max() < 0.15  # centred, no preferred direction
    for t in (g.t.obs_p, g.t.obs_e, g.t.critic_p, g.t.critic_e):
        assert torch.isfinite(t).all()
    assert g.obs_dim == 27 and make_game("drone_2v1_obstacles", G=1, device=device).obs_dim == 31


@pytest.mark.parametrize("device", DEVICES)
def test_determinism(device):
    def run(seed):
        g = make_game("drone_2v1_obstacles", G=256, device=device, seed=seed, final=False,
                      overrides=["game.perturbation=0.05"])
        gen = torch.Generator().manual_seed(0)
        hist = [npy(g.t.pos)]
        for _ in range(150):
            set_actions(g, torch.randn(256, 3, 3, generator=gen).numpy() * 1.5)
            g.step()
            hist += [npy(x) for x in (g.t.pos, g.t.vel, g.t.rew_p, g.t.rew_e, g.t.done, g.t.obs_p, g.t.obstacles)]
        return hist, g.read_stats()

    h1, s1 = run(21)
    h2, s2 = run(21)
    assert s1["games"] > 0  # games ended and were reset in place along the way
    for a, b in zip(h1, h2):
        np.testing.assert_array_equal(a, b)
    assert s1 == pytest.approx(s2, nan_ok=True)
    h3, _ = run(22)
    assert not np.array_equal(h1[0], h3[0])


@pytest.mark.skipif(not wp.is_cuda_available(), reason="needs a CUDA device")
def test_same_games_on_cpu_and_cuda():
    a = make_game("drone_2v1_obstacles", G=512, device="cpu", seed=13)
    b = make_game("drone_2v1_obstacles", G=512, device="cuda:0", seed=13)
    np.testing.assert_allclose(npy(a.t.pos), npy(b.t.pos), atol=1e-4)
    np.testing.assert_allclose(npy(a.t.obstacles), npy(b.t.obstacles), atol=1e-4)


@pytest.mark.parametrize("device", DEVICES)
def test_stress_random_and_bad_actions(device):
    G, steps = 2048, 500
    g = make_game("drone_2v1_obstacles", G=G, device=device, seed=17, final=False, overrides=["game.perturbation=0.05"])
    dev = g.t.actions.device
    gen = torch.Generator(device=dev).manual_seed(1)
    bad = 0
    ended = 0
    for _ in range(steps):
        a = torch.randn(G, 3, 3, generator=gen, device=dev) * 2.0
        k = torch.rand(G, 3, generator=gen, device=dev)
        a[k < 0.05] = a[k < 0.05] * 1e30  # huge, finite
        a[(k >= 0.05) & (k < 0.07), 0] = float("nan")
        a[(k >= 0.07) & (k < 0.08), 1] = float("inf")
        a[(k >= 0.08) & (k < 0.09), 2] = -float("inf")
        m = (k >= 0.09) & (k < 0.1)
        a[m] = a[m] / a[m].abs().amax(-1, keepdim=True) * 3e38  # up to FLT_MAX
        bad += int((~torch.isfinite(a).all(-1)).sum())
        g.t.actions.copy_(a)
        sync()
        g.step()
        sync()
        ended += int(g.t.done.sum())
        for t in (g.t.pos, g.t.rew_p, g.t.rew_e, g.t.obs_p, g.t.obs_e, g.t.critic_p, g.t.critic_e, g.t.terms):
            assert np.isfinite(t.cpu().numpy()).all()  # (numpy: torch.isfinite is slow on a small CPU)
        assert np.linalg.norm(g.t.vel.cpu().numpy(), axis=-1).max() <= VMAX * (1 + 1e-5)  # NaN fails this too
    cause = npy(g.t.cause)
    assert ((cause >= 0) & (cause < len(K.CAUSES))).all()
    raw = npy(g.stats)
    assert raw[K.ST_BAD_ACTIONS] == bad
    assert raw[K.ST_GAMES] == ended == raw[1:len(K.CAUSES)].sum()
    assert ended > G  # every slot ended at least once on average: resets were exercised


@pytest.mark.parametrize("device", DEVICES)
def test_the_net_holds_the_evader_in_the_arena(device):
    """drone.evader_net: the evader rows of BOUNDS_TABLE that left the arena or hit the ground no longer end the game;
    the evader sits on the face it reached with its outward velocity gone (the float64 reference: one substep, then
    the position clamped to the box and the velocity component pointing out of a face it is on zeroed), and the
    pursuers' rows are unchanged. Then a whole game of every evader thrusting at full authority towards a face,
    an edge or a corner ends no game by keep-in or an evader crash, and the evader never leaves the box."""
    g, pos, vel, cause = step_bounds_table(device, net=True)
    G = len(BOUNDS_TABLE)
    r1, v1 = ref_substep(pos[:, 2], vel[:, 2], np.zeros((G, 3)), 0.1)
    want_r, want_v = np.clip(r1, LO, HI), np.where(((r1 <= LO) & (v1 < 0)) | ((r1 >= HI) & (v1 > 0)), 0.0, v1)
    for k, (a, _, _, want) in enumerate(BOUNDS_TABLE):
        assert cause[k] == (K.NONE if a == 2 else want), (k, cause[k])
        if a == 2:
            np.testing.assert_allclose(npy(g.t.pos)[k, 2], want_r[k], atol=1e-4)
            np.testing.assert_allclose(npy(g.t.vel)[k, 2], want_v[k], atol=1e-5)
    # every direction of the 26 faces, edges and corners, at full thrust for a whole game; pursuers still
    dirs = np.array([(x, y, z) for x in (-1, 0, 1) for y in (-1, 0, 1) for z in (-1, 0, 1) if (x, y, z) != (0, 0, 0)],
                    dtype=float)
    G = len(dirs)
    g = make_game(G=G, device=device, overrides=["drone.evader_net=true"])
    g.reset(0)
    acts = np.zeros((G, 3, 3))
    acts[:, 2] = dirs
    inside = True
    for _ in range(g.horizon_steps):
        set_actions(g, acts)
        g.step()
        c = npy(g.t.cause).astype(int)
        assert not np.isin(c, [K.KEEPIN, K.E_CRASH]).any(), c
        e = npy(g.t.pos)[:, 2]
        inside &= bool(((e >= LO - 1e-4) & (e <= HI + 1e-4)).all())
    assert inside
    assert g.read_stats()["games"] > 0  # the games ended, by capture or time-out
