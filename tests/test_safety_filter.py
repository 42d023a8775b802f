"""The pursuers' safety filter (game.safety_filter, ``kernels.safety_filter``): the applied control against a float64
NumPy statement of the rule, and what the rule promises: a pursuer flying straight at the ground, a wall or its
teammate from rest never reaches it, where without the filter it crashes. Parametrized over the Warp devices present.
"""

from __future__ import annotations

import numpy as np
import pytest
import warp as wp
from _helpers import assign, host

from pewarp.config import ConfigError, load_task
from pewarp.engine import Game
from pewarp.game import codes as K

wp.init()
DEVICES = ["cpu"] + (["cuda:0"] if wp.is_cuda_available() else [])
ON = ["game.safety_filter=true"]


def clip(u: np.ndarray, u_max: float) -> np.ndarray:
    m = np.linalg.norm(u)
    return u * (u_max / m) if m > u_max else u


def ref_filter(cfg: dict, pos, vel, act, obstacles) -> np.ndarray:
    """The applied control of every agent [G, A, 3] (m/s^2): the pursuers' commands limited surface by surface (the
    evader's sphere, then each teammate's, each obstacle, the faces x-, x+, y-, y+, the ceiling, the ground last),
    each limit keeping the closing speed after one decision at most sqrt(2 a_b (gap - margin)); the evader's as given."""
    g, d = cfg["game"], cfg["drone"]
    n, tau = g["num_pursuers"], g["decision_interval"]
    a_b, m = g["safety_brake_frac"] * g["pursuer_u_max"], g["safety_margin"]
    lo, hi = np.asarray(d["arena_lo"], float), np.asarray(d["arena_hi"], float)
    out = np.zeros_like(act)
    for k in range(act.shape[0]):
        for a in range(n + 1):
            u_max = g["pursuer_u_max"] if a < n else g["evader_u_max"]
            u = clip(act[k, a] * u_max, u_max)
            if a < n:
                r, v = pos[k, a], vel[k, a]
                surfaces = []  # (unit vector towards the surface, gap, velocity relative to it)
                for j in [n] + list(range(n)):  # the evader's sphere first
                    if j != a:
                        dr = pos[k, j] - r
                        dist = np.linalg.norm(dr)
                        e, vj = dr / dist, vel[k, j]
                        if j == n and g["safety_evader_motion"] == "receding":  # its approach is not credited
                            vj = e * max(np.dot(vj, e), 0.0)
                        surfaces.append((e, dist - (g["d_safe_pe"] if j == n else g["d_safe_pp"]), v - vj))
                for ob in obstacles[k]:
                    if ob[3] > 0:
                        dc = ob[:3] - r
                        surfaces.append((dc / np.linalg.norm(dc), np.linalg.norm(dc) - ob[3], v))
                for axis, sign in ((0, -1), (0, 1), (1, -1), (1, 1), (2, 1), (2, -1)):
                    e = np.zeros(3)
                    e[axis] = sign
                    surfaces.append((e, r[axis] - lo[axis] if sign < 0 else hi[axis] - r[axis], v))
                for e, gap, v_rel in surfaces:
                    excess = np.dot(v_rel + u * tau, e) - np.sqrt(2.0 * a_b * max(gap - m, 0.0))
                    if excess > 0:
                        u = u - e * excess / tau
                u = clip(u, u_max)
            out[k, a] = u
    return out


@pytest.mark.parametrize("motion", ["full", "receding"])
@pytest.mark.parametrize("device", DEVICES)
def test_applied_control_matches_the_rule(device, motion):
    """Random states crowded against every kind of surface, random commands (some beyond the authority)."""
    G = 192
    cfg = load_task("drone_2v1_obstacles", ON + [f"game.safety_evader_motion={motion}"])
    game = Game(cfg, G, device=device, seed=3)
    rng = np.random.default_rng(8)
    obstacles = host(game.t.obstacles)
    pos = host(game.t.pos)
    n = cfg["game"]["num_pursuers"]
    kind = np.arange(G) % 4
    for k in range(G):
        p = pos[k, 0]
        if kind[k] == 0:  # near the ground or a wall
            p = np.array([rng.choice([-196.0, 0.0, 196.0]), rng.uniform(-150, 150), rng.uniform(0.5, 6.0)])
        elif kind[k] == 1:  # near an obstacle
            ob = obstacles[k, rng.integers(len(obstacles[k]))]
            w = rng.normal(size=3)
            p = ob[:3] + w / np.linalg.norm(w) * (ob[3] + rng.uniform(0.5, 6.0))
        elif kind[k] == 2:  # near the evader
            w = rng.normal(size=3)
            p = pos[k, n] + w / np.linalg.norm(w) * rng.uniform(2.5, 8.0)
        pos[k, 0] = p
        w = rng.normal(size=3)
        pos[k, 1] = p + w / np.linalg.norm(w) * rng.uniform(2.5, 8.0) if kind[k] == 3 else pos[k, 1]
    pos[..., 2] = np.maximum(pos[..., 2], 0.3)
    vel = rng.normal(0.0, 4.0, pos.shape)
    act = rng.normal(0.0, 0.8, pos.shape)
    pos, vel, act = (x.astype(np.float32).astype(np.float64) for x in (pos, vel, act))
    assign(game.t.pos, pos)
    assign(game.t.vel, vel)
    assign(game.t.actions, act)
    game.refresh_observations()
    game.step()
    want = ref_filter(cfg, pos, vel, act, obstacles)
    got = host(game.t.control)
    np.testing.assert_allclose(got, want, rtol=2e-4, atol=2e-4)
    changed = np.linalg.norm(want[:, :n] - np.array([[clip(a * 5.0, 5.0) for a in row] for row in act[:, :n]]), axis=-1)
    assert (changed > 0.1).sum() > G // 4  # the states do put the rule to work


@pytest.mark.parametrize("device", DEVICES)
def test_free_flight_is_untouched(device):
    """Far from every surface and flying slowly, the command is applied exactly as without the filter."""
    G = 32
    games = [Game(load_task("drone_2v1", s), G, device=device, seed=5) for s in (ON, ["game.safety_filter=false"])]
    rng = np.random.default_rng(2)
    pos = np.stack([np.array([-60.0, 0.0, 25.0]), np.array([-30.0, 40.0, 25.0]), np.array([60.0, 0.0, 25.0])])
    pos = np.broadcast_to(pos, (G, 3, 3)) + rng.uniform(-5, 5, (G, 3, 3))
    vel = rng.normal(0.0, 1.0, (G, 3, 3))
    act = rng.normal(0.0, 0.8, (G, 3, 3))
    for game in games:
        assign(game.t.pos, pos)
        assign(game.t.vel, vel)
        assign(game.t.actions, act)
        game.refresh_observations()
        game.step()
    np.testing.assert_array_equal(host(games[0].t.control), host(games[1].t.control))


def dive(device, filt: bool, target: str, decisions: int = 110) -> np.ndarray:
    """Every game: the pursuers start at rest and are commanded at full authority towards ``target`` (the ground, the
    x-high wall, or each other) for ``decisions`` decisions, the evader idle far away; the first end cause per game."""
    G = 32
    game = Game(load_task("drone_2v1", [f"game.safety_filter={str(filt).lower()}", "game.horizon=20.0"]), G,
                device=device, seed=7)
    rng = np.random.default_rng(4)
    pos = np.zeros((G, 3, 3))
    pos[:, 2] = [-150.0, -150.0, 40.0]  # the evader, out of reach
    pos[:, 0] = np.stack([rng.uniform(100, 170, G), rng.uniform(-100, 100, G), rng.uniform(10, 45, G)], -1)
    pos[:, 1] = pos[:, 0] + np.array([0.0, 30.0, 0.0])
    act = np.zeros((G, 3, 3))
    if target == "ground":
        act[:, :2] = [0.0, 0.0, -1.0]
    elif target == "wall":
        act[:, :2] = [1.0, 0.0, 0.0]
    else:
        act[:, 0], act[:, 1] = [0.0, 1.0, 0.0], [0.0, -1.0, 0.0]
    assign(game.t.pos, pos)
    assign(game.t.vel, np.zeros_like(pos))
    game.refresh_observations()
    cause = np.zeros(G, int)
    for _ in range(decisions):
        assign(game.t.actions, act)
        game.step()
        done = host(game.t.done).astype(bool) & (cause == 0)
        cause[done] = host(game.t.cause)[done]
    return cause


@pytest.mark.parametrize("device", DEVICES)
@pytest.mark.parametrize("target", ["ground", "wall", "mate"])
def test_the_filter_keeps_pursuers_off_what_they_fly_at(device, target):
    crash = K.COLLISION if target == "mate" else K.P_CRASH
    assert (dive(device, False, target) == crash).all()  # without the filter, every game ends by the pursuers' fault
    cause = dive(device, True, target)
    assert not np.isin(cause, (K.COLLISION, K.P_CRASH)).any(), np.bincount(cause)
    assert (cause == K.TIMEOUT).all()  # they hold off until the horizon


def test_the_filter_needs_an_acceleration_control():
    with pytest.raises(ConfigError, match="game.safety_filter"):
        load_task("orbit_2v1", ON)


@pytest.mark.parametrize("device", DEVICES)
def test_receding_credit_ignores_an_evader_flying_at_a_pursuer(device):
    """An evader 3.1 m off flying at a hovering pursuer at 6 m/s: with full credit the pursuer is made to back away at
    the authority (closing 6 m/s > sqrt(2 * 2.5 * (3.1 - 2 - 1)) = 0.707 m/s); with receding credit it may hover (its
    command, zero, passes) but its own thrust at the evader is still limited to 0.707 / 0.2 m/s^2; an evader flying
    away is credited in full either way."""
    G = 4
    pos = np.broadcast_to(np.array([[0.0, 0.0, 25.0], [0.0, 30.0, 25.0], [3.1, 0.0, 25.0]]), (G, 3, 3)).copy()
    vel = np.zeros((G, 3, 3))
    vel[:2, 2] = [-6.0, 0.0, 0.0]  # games 0-1 fly at pursuer 0, games 2-3 away from it
    vel[2:, 2] = [6.0, 0.0, 0.0]
    act = np.zeros((G, 3, 3))
    act[1::2, 0] = [1.0, 0.0, 0.0]  # games 1 and 3: pursuer 0 at full thrust towards the evader
    got = {}
    for motion in ("full", "receding"):
        game = Game(load_task("drone_2v1", ON + [f"game.safety_evader_motion={motion}"]), G, device=device, seed=1)
        assign(game.t.pos, pos)
        assign(game.t.vel, vel)
        assign(game.t.actions, act)
        game.refresh_observations()
        game.step()
        got[motion] = host(game.t.control)[:, 0]
    np.testing.assert_allclose(got["full"][0], [-5.0, 0.0, 0.0], atol=1e-5)  # pushed back at the authority
    np.testing.assert_allclose(got["receding"][0], [0.0, 0.0, 0.0], atol=1e-6)  # hovers
    np.testing.assert_allclose(got["receding"][1], [np.sqrt(0.5) / 0.2, 0.0, 0.0], atol=2e-3)
    np.testing.assert_allclose(got["receding"][2:], got["full"][2:], atol=1e-6)  # a receding evader: the same


@pytest.mark.parametrize("device", DEVICES)
def test_evader_cannot_push_a_pursuer_into_its_mate(device):
    """The evader flies at full thrust at pursuer 0, whose mate hovers 2.5-4 m behind it on the same line; both
    pursuers command nothing. The filter backs pursuer 0 away from the evader only as far as its mate allows (the
    teammate's sphere comes after the evader's), so no game ends by a fault of the pursuers alone: at most the evader
    rams (a fault of both sides)."""
    G = 16
    game = Game(load_task("drone_2v1", ON + ["game.horizon=20.0"]), G, device=device, seed=9)
    rng = np.random.default_rng(6)
    pos = np.zeros((G, 3, 3))
    pos[:, 0] = np.stack([rng.uniform(-50, 50, G), rng.uniform(-50, 50, G), rng.uniform(20, 30, G)], -1)
    pos[:, 1] = pos[:, 0] - np.stack([rng.uniform(2.5, 4.0, G), rng.uniform(-0.3, 0.3, G), np.zeros(G)], -1)
    pos[:, 2] = pos[:, 0] + np.stack([rng.uniform(8.0, 15.0, G), rng.uniform(-0.5, 0.5, G), np.zeros(G)], -1)
    act = np.zeros((G, 3, 3))
    act[:, 2] = [-1.0, 0.0, 0.0]
    assign(game.t.pos, pos)
    assign(game.t.vel, np.zeros_like(pos))
    game.refresh_observations()
    cause, hit = np.zeros(G, int), np.zeros(G, int)
    for _ in range(40):
        assign(game.t.actions, act)
        game.step()
        done = host(game.t.done).astype(bool) & (cause == 0)
        cause[done], hit[done] = host(game.t.cause)[done], host(game.t.hit)[done]
    assert (cause != 0).all()  # every evader reached its pursuer within 8 s
    pursuers_alone = ((cause == K.COLLISION) & (hit == 0)) | (cause == K.P_CRASH)
    assert not pursuers_alone.any(), (cause, hit)
