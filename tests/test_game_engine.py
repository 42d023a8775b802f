"""The batched orbital game (``pewarp.engine.Game``) against the float64 reference (``pewarp.reference``).

States are written into a Game's buffers, one step is taken, and the result is compared with the
reference step of the same (float32-rounded) state: impulses and their clipping, the reward terms,
the causes of game ends, the in-place resets, the observations and determinism.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch
import warp as wp
from scipy import stats as sps
from scipy.integrate import solve_ivp

from pewarp import reference as R
from pewarp.config import load_task
from pewarp.engine import Game
from pewarp.game import kernels as K

N_MOTION = R.mean_motion()
E0 = np.array([80.0, 70.0, 150.0])  # [km] the evader's start (Table 2)


# ----------------------------------------------------------------------------- helpers


def closed_vel(pos: np.ndarray) -> np.ndarray:
    """Velocities of closed CW relative orbits through pos: y' = -2n x, x' = z' = 0."""
    v = np.zeros_like(pos, dtype=np.float64)
    v[..., 1] = -2.0 * N_MOTION * pos[..., 0]
    return v


def new_game(cfg: dict, G: int, device: str, seed: int) -> Game:
    """A Game whose reset has finished (on CUDA it runs on the game's own stream)."""
    game = Game(cfg, G, device=device, seed=seed)
    wp.synchronize_device(game.device)
    return game


def set_state(game: Game, pos, vel, ref_pos, ref_vel, step_count, credit=None, effort=None) -> dict:
    """Write a state into the game's buffers; returns it as the game holds it (float32-rounded)."""
    if credit is not None:
        game.credit.assign(np.asarray(credit, np.float32))
    if effort is not None:
        game.effort.assign(np.asarray(effort, np.float32))
    game.pos.assign(np.asarray(pos, np.float32))
    game.vel.assign(np.asarray(vel, np.float32))
    game.ref_pos.assign(np.asarray(ref_pos, np.float32))
    game.ref_vel.assign(np.asarray(ref_vel, np.float32))
    game.step_count.assign(np.asarray(step_count, np.int32))
    wp.synchronize_device(game.device)
    return R.state_from_game(game)


def take_step(game: Game, actions) -> None:
    game.actions.assign(np.asarray(actions, np.float32))
    wp.synchronize_device(game.device)
    game.step()
    wp.synchronize_device(game.device)


def ended_state(game: Game) -> tuple[np.ndarray, np.ndarray]:
    """Positions and velocities after the last step, before any reset (final_* where a game ended)."""
    done = game.done.numpy().astype(bool)
    pos = np.where(done[:, None, None], game.final_pos.numpy(), game.pos.numpy()).astype(np.float64)
    vel = np.where(done[:, None, None], game.final_vel.numpy(), game.vel.numpy()).astype(np.float64)
    return pos, vel


def quiet_state(G: int, n: int, rng: np.random.Generator) -> dict:
    """States where no game ends in one step: pursuers 80 km behind/beside/below the evader, far from the cone."""
    offsets = np.array([[-80.0, 0.0, 0.0], [0.0, 80.0, 0.0], [0.0, 0.0, -80.0], [-60.0, -50.0, 0.0]])[:n]
    e = E0 + rng.uniform(-5.0, 5.0, (G, 3))
    pos = np.concatenate([e[:, None, :] + offsets[None] + rng.uniform(-3, 3, (G, n, 3)), e[:, None, :]], axis=1)
    return {"pos": pos, "vel": closed_vel(pos), "ref_pos": e.copy(), "ref_vel": closed_vel(e),
            "step_count": rng.integers(0, 50, G)}


def assert_spec_initial(pos: np.ndarray, vel: np.ndarray, ref_pos, ref_vel, cfg: dict) -> None:
    """Initial states of the orbital game (DESIGN.md, Table 2): one row per game."""
    n = cfg["game"]["num_pursuers"]
    e = pos[:, n]
    np.testing.assert_allclose(e, np.broadcast_to(E0, e.shape), atol=1e-4)
    d = np.linalg.norm(pos[:, :n] - e[:, None], axis=-1)
    assert np.all((d >= 80.0 - 1e-3) & (d <= 120.0 + 1e-3)), d
    np.testing.assert_allclose(vel, closed_vel(pos), rtol=1e-6, atol=1e-9)  # closed relative orbits
    np.testing.assert_allclose(ref_pos, e, atol=1e-6)  # keep-in reference starts at the evader
    np.testing.assert_allclose(ref_vel, vel[:, n], atol=1e-9)


def test_fault_step_bound_includes_the_fuel_price():
    """The fault rule's per-decision bound is the largest efficiency loss at full authority (2 m/s): both prices for a
    pursuer, the quadratic one alone for the evader, whose fuel is not priced."""
    from pewarp.game.spec import fault_step_losses

    for fuel in (0.0, 0.05):
        p, e = fault_step_losses(load_task("orbit_2v1", overrides=[f"rewards.beta_fuel={fuel}"]))
        assert p == pytest.approx(0.01 * 2.0**2 + fuel * 2.0)  # beta 0.01 per (m/s)^2, lambda_eff 1
        assert e == pytest.approx(0.5 + 0.5 + 0.01 * 2.0**2)  # and the whole prediction term


# ----------------------------------------------------------------------------- impulses


@pytest.mark.parametrize("beta_fuel,beyond,match", [(0.0, False, "decision"), (0.05, False, "decision"),
                                                     (3.0, True, "decision"), (3.0, True, "game")])
def test_impulse_clipping_and_free_drift(device, rng, beta_fuel, beyond, match):
    cfg = load_task("orbit_3v1", overrides=["curriculum.enabled=false", "game.evader_u_max=1.0",
                                            f"rewards.beta_fuel={beta_fuel}", f"rewards.fuel_beyond_evader={beyond}",
                                            f"rewards.fuel_match={match}"])
    G, A = 6, 4
    game = new_game(cfg, G, device, 1)
    credit = np.zeros((G, A))
    if match == "game":  # the evader's earlier burns each pursuer has not matched yet [m/s]
        credit[:, :3] = rng.uniform(0.0, 1.5, (G, 3))
    state = set_state(game, **quiet_state(G, 3, rng), credit=credit)

    def unit(k):
        u = rng.normal(size=(k, 3))
        return u / np.linalg.norm(u, axis=1, keepdims=True)

    cases = np.concatenate([
        10.0 * unit(6),  # 10x the cap, random directions
        np.array([[1e25, -2e25, 0.0], [3e38, 3e38, -3e38]]),  # huge but finite: |a|^2 overflows float32
        np.zeros((4, 3)),  # free drift
        unit(4) * rng.uniform(0.05, 0.95, (4, 1)),  # below the cap: unchanged
        np.array([[-10.0, 0.0, 0.0], [0.0, 0.0, 7.0], [1e3, -1e3, 5e2], [0.0, 1.0, 0.0]]),
        unit(4),  # exactly at the cap
    ])
    actions = cases[rng.permutation(len(cases))].reshape(G, A, 3).astype(np.float32).astype(np.float64)
    take_step(game, actions)
    assert not game.done.numpy().any()

    caps = np.array([2.0, 2.0, 2.0, 1.0]) / 1000.0  # [km/s] pursuers 2 m/s, evader 1 m/s
    norm_a = np.linalg.norm(actions, axis=-1)
    expected_norm = np.minimum(norm_a, 1.0) * caps[None, :]
    control = game.control.numpy().astype(np.float64)
    np.testing.assert_allclose(np.linalg.norm(control, axis=-1), expected_norm, rtol=1e-6, atol=1e-12)
    nz = norm_a > 0
    cosine = np.sum(control * actions, axis=-1)[nz] / (np.linalg.norm(control, axis=-1)[nz] * norm_a[nz])
    assert np.all(cosine > 1.0 - 1e-6)  # the direction is kept
    assert np.all(control[~nz] == 0.0)
    # the control effort [m/s] and the efficiency term -(beta |dv|^2 + beta_fuel |dv|) follow the applied impulse;
    # the linear fuel price is the pursuers' alone (the evader is agent 3); with fuel_beyond_evader it charges only
    # the |dv| beyond the evader's own in the same decision (and, fuel_match game, beyond its unmatched credit,
    # which keeps what this burn left unmatched)
    dv = 1000.0 * expected_norm  # [m/s]
    np.testing.assert_allclose(game.effort.numpy(), dv, rtol=1e-5, atol=1e-9)
    beta = cfg["rewards"]["beta"]
    fuel = np.array([beta_fuel, beta_fuel, beta_fuel, 0.0])
    free = dv[:, 3:] + credit if beyond else np.zeros_like(dv)
    priced = np.maximum(dv - free, 0.0)
    np.testing.assert_allclose(game.terms.numpy()[..., K.R_EFF], -beta * dv**2 - fuel * priced, rtol=1e-5, atol=1e-6)
    if beyond:  # the case splits both ways in this batch: pursuers below what is spared and above it
        assert (dv[:, :3] < free[:, :3]).any() and (dv[:, :3] > free[:, :3] + 0.1).any()
    left = np.maximum(free - dv, 0.0) if match == "game" else np.zeros_like(dv)
    left[:, 3] = 0.0
    np.testing.assert_allclose(game.credit.numpy(), left, rtol=1e-5, atol=1e-6)

    # the state after the step: the reference with the same impulses ...
    ref = R.reference_step(state, actions, cfg, R.curriculum_from_game(game))
    np.testing.assert_allclose(ref["control"], control, rtol=1e-6, atol=1e-12)
    pos, vel = ended_state(game)
    np.testing.assert_allclose(pos, ref["pos"], atol=1e-3)  # [km]
    np.testing.assert_allclose(vel, ref["vel"], atol=1e-8)  # [km/s]
    # ... and where the action is zero, free drift of the truth model (solve_ivp, no impulse)
    dt = cfg["game"]["decision_interval"]
    for g, a in zip(*np.nonzero(~nz)):
        y0 = np.concatenate([state["pos"][g, a], state["vel"][g, a]])
        sol = solve_ivp(R.nonlinear_rhs, (0.0, dt), y0, method="DOP853", rtol=1e-12, atol=1e-14, args=(N_MOTION,))
        np.testing.assert_allclose(pos[g, a], sol.y[:3, -1], atol=1e-3)
        np.testing.assert_allclose(vel[g, a], sol.y[3:, -1], atol=1e-8)
    # a clipped impulse moved the agent: the drift differs from the free drift by about |dv| T_d
    g, a = np.argwhere(norm_a > 5.0)[0]
    free = R.reference_step(state, np.zeros_like(actions), cfg, R.curriculum_from_game(game))
    moved = np.linalg.norm(pos[g, a] - free["pos"][g, a])
    assert 0.5 * caps[a] * dt < moved < 2.0 * caps[a] * dt


# burns [m/s] per decision of pursuer 0, pursuer 1 and the evader, and the |dv| the price charges each pursuer
FUEL_GAME = np.array([[2.0, 0.0, 0.0], [0.0, 1.0, 2.0], [2.0, 1.0, 0.0], [1.0, 2.0, 1.0]])
FUEL_CHARGED = {  # worked by hand
    "full": [[2, 0], [0, 1], [2, 1], [1, 2]],  # every |dv|
    "decision": [[2, 0], [0, 0], [2, 1], [0, 1]],  # beyond the evader's |dv| of the same decision
    # beyond the evader's |dv| so far that the pursuer has not matched: pursuer 0 matches the evader's 2 m/s of
    # decision 2 at decision 3, pursuer 1 half of it at decision 2 and the rest at decision 3
    "game": [[2, 0], [0, 0], [0, 0], [0, 1]],
    # the first 3 m/s of each pursuer's game (rewards.fuel_cap): pursuer 0 has 1 m/s of its third burn charged, 1
    # half of its third and none of its fourth
    "cap": [[2, 0], [0, 1], [1, 1], [0, 1]],
}


@pytest.mark.parametrize("rule", list(FUEL_CHARGED))
def test_fuel_price_over_a_game(device, rng, rule):
    """The fuel price over four decisions of scripted burns against the hand-worked table; with fuel_match game a
    pursuer pays over the game exactly its delta-v beyond the evader's once it has matched every evader burn; with
    fuel_cap for its first fuel_cap m/s of delta-v."""
    beyond = rule in ("decision", "game")
    cfg = load_task("orbit_2v1", overrides=["curriculum.enabled=false", "rewards.beta_fuel=3.0",
                                            f"rewards.fuel_beyond_evader={beyond}",
                                            f"rewards.fuel_match={'game' if rule == 'game' else 'decision'}",
                                            f"rewards.fuel_cap={3.0 if rule == 'cap' else 0.0}"])
    G = 3
    game = new_game(cfg, G, device, 1)
    state = quiet_state(G, 2, rng)
    state["step_count"][:] = 0
    set_state(game, **state)
    beta = cfg["rewards"]["beta"]
    for k, burns in enumerate(FUEL_GAME):
        d = rng.normal(size=(G, 3, 3))
        actions = d / np.linalg.norm(d, axis=-1, keepdims=True) * (burns / 2.0)[None, :, None]  # 2 m/s authority
        take_step(game, actions)
        assert not game.done.numpy().any()
        charged = np.array(FUEL_CHARGED[rule][k], float)
        eff = game.terms.numpy()[:, :2, K.R_EFF]
        np.testing.assert_allclose(eff, np.broadcast_to(-beta * burns[:2] ** 2 - 3.0 * charged, (G, 2)), atol=2e-5)
    if rule == "game":
        np.testing.assert_allclose(game.credit.numpy(), 0.0, atol=1e-5)  # every evader burn matched
        total = np.sum(FUEL_CHARGED[rule], axis=0)
        np.testing.assert_allclose(total, FUEL_GAME[:, :2].sum(0) - FUEL_GAME[:, 2].sum())
    if rule == "cap":
        np.testing.assert_allclose(np.sum(FUEL_CHARGED[rule], axis=0), np.minimum(FUEL_GAME[:, :2].sum(0), 3.0))


def test_perturbation_is_a_constant_gaussian_acceleration(device, rng):
    """Table 8: N(0, sigma_a^2) per axis, sigma_a = 5% of dv_max / T_d, held over the decision interval."""
    cfg = load_task("orbit_3v1", overrides=["curriculum.enabled=false", "game.perturbation=0.05"])
    G, n = 256, 3
    game = new_game(cfg, G, device, 2)
    state = set_state(game, **quiet_state(G, n, rng))
    actions = rng.normal(0.0, 0.5, (G, n + 1, 3)).astype(np.float32).astype(np.float64)
    take_step(game, actions)
    w = game.perturb.numpy().astype(np.float64)
    sigma = 0.05 * (2.0 / 1000.0) / cfg["game"]["decision_interval"]  # [km/s^2]
    assert abs(w.std() / sigma - 1.0) < 0.05 and abs(w.mean()) < 0.1 * sigma
    cur = R.curriculum_from_game(game)
    ref = R.reference_step(state, actions, cfg, cur, perturb=w)
    pos, vel = ended_state(game)
    np.testing.assert_allclose(pos, ref["pos"], atol=1e-3)
    np.testing.assert_allclose(vel, ref["vel"], atol=1e-8)
    unperturbed = R.reference_step(state, actions, cfg, cur)
    assert np.median(np.linalg.norm(pos - unperturbed["pos"], axis=-1)) > 5e-3  # ~0.5 sigma T_d^2: tens of metres


# ----------------------------------------------------------------------------- rewards vs the reference

REWARD_CONFIGS = {
    "3v1_curriculum_start": ("orbit_3v1", []),
    "2v1_all_reweighted": ("orbit_2v1", [
        "curriculum.enabled=false", "game.capture_rule=all", "game.evader_u_max=1.0",
        "rewards.lambda_pred=0.7", "rewards.lambda_term=0.9", "rewards.lambda_eff=1.3", "rewards.mu_pred=0.6",
        "rewards.mu_term=0.8", "rewards.mu_eff=1.1", "rewards.beta=0.02", "rewards.k_L=3.0", "rewards.k_theta=7.0",
        "rewards.wd_pred=0.3", "rewards.wa_pred=0.7", "rewards.wd_term=0.4", "rewards.wa_term=0.6",
        "rewards.phi=150.0", "rewards.psi=80.0", "rewards.crash_penalty=50.0"]),
    # a low cap on the failure branch's error (the fault rule's bound), reached by most time-outs
    "3v1_error_cap": ("orbit_3v1", ["rewards.terminal_error_max=0.3"]),
    # the separation term: many random pursuer pairs lie within 60 km of each other
    "3v1_separation": ("orbit_3v1", ["rewards.separation_c=0.8", "rewards.separation_range=60.0"]),
    # the linear fuel price beside the quadratic one, charged in full or beyond the evader's burn
    "2v1_fuel": ("orbit_2v1", ["rewards.beta_fuel=0.05", "rewards.fuel_beyond_evader=false"]),
    "2v1_fuel_beyond_evader": ("orbit_2v1", ["rewards.beta_fuel=3.0", "rewards.fuel_beyond_evader=true"]),
    "2v1_fuel_credit": ("orbit_2v1", ["rewards.beta_fuel=3.0", "rewards.fuel_beyond_evader=true",
                                      "rewards.fuel_match=game"]),
    # the price of the first 3 m/s of each pursuer's game: random delta-v so far puts burns below, across and beyond
    "2v1_fuel_cap": ("orbit_2v1", ["rewards.beta_fuel=3.0", "rewards.fuel_cap=3.0"]),
    # the failure charge: every end but a capture adds the forgone cost (one decision's, from a fresh state)
    "3v1_failure_charge": ("orbit_3v1", ["rewards.failure_charge=true"]),
}


def random_states(G: int, n: int, L: float, theta: float, rng: np.random.Generator) -> dict:
    """Random game states: some pursuers inside the cone, some keep-in and horizon ends."""
    e = E0 + rng.normal(0.0, 30.0, (G, 3))
    pos = np.zeros((G, n + 1, 3))
    pos[:, n] = e
    for g in range(G):
        for i in range(n):
            kind = rng.choice(["cone", "near", "far"], p=[0.45, 0.3, 0.25])
            if kind == "cone":  # inside the cone (axis +x)
                ang, d = rng.uniform(0.0, 0.8 * theta), rng.uniform(5.0, 0.9 * L)
            elif kind == "near":
                ang, d = rng.uniform(0.0, math.pi), rng.uniform(0.9 * L, 1.5 * L)
            else:
                ang, d = rng.uniform(0.0, math.pi), rng.uniform(60.0, 150.0)
            ph = rng.uniform(0.0, 2 * math.pi)
            pos[g, i] = e[g] + d * np.array([math.cos(ang), math.sin(ang) * math.cos(ph), math.sin(ang) * math.sin(ph)])
    vel = closed_vel(pos) + rng.normal(0.0, 1e-3, pos.shape)  # [km/s] ~1 m/s off the closed orbits
    off = rng.normal(size=(G, 3))
    off /= np.linalg.norm(off, axis=1, keepdims=True)
    far = rng.random(G) < 0.15  # outside the keep-in sphere already
    ref_pos = e - off * np.where(far, rng.uniform(101.0, 110.0, G), rng.uniform(0.0, 60.0, G))[:, None]
    steps = np.where(rng.random(G) < 0.2, 99, rng.integers(0, 99, G))
    credit = np.zeros((G, n + 1))
    credit[:, :n] = np.where(rng.random((G, n)) < 0.5, rng.uniform(0.0, 2.0, (G, n)), 0.0)  # [m/s], fuel_match game
    effort = rng.uniform(0.0, 5.0, (G, n + 1))  # [m/s] the delta-v of the game so far (rewards.fuel_cap)
    return {"pos": pos, "vel": vel, "ref_pos": ref_pos, "ref_vel": closed_vel(ref_pos), "step_count": steps,
            "credit": credit, "effort": effort}


@pytest.mark.parametrize("name", list(REWARD_CONFIGS))
def test_rewards_match_reference(device, rng, name):
    task, overrides = REWARD_CONFIGS[name]
    cfg = load_task(task, overrides=overrides)
    n = cfg["game"]["num_pursuers"]
    G = 64
    game = new_game(cfg, G, device, 3)
    L, theta, _ = R.curriculum_from_game(game)
    state = set_state(game, **random_states(G, n, L, theta, rng))
    actions = (rng.normal(0.0, 0.7, (G, n + 1, 3))).astype(np.float32).astype(np.float64)
    take_step(game, actions)
    cur = R.curriculum_from_game(game)
    ref = R.reference_step(state, actions, cfg, cur)

    cause = game.cause.numpy()
    np.testing.assert_array_equal(cause, ref["cause"])
    np.testing.assert_array_equal(game.done.numpy(), (ref["cause"] != R.NONE).astype(np.int32))
    # the test covers every branch of the terminal reward that random states reach
    assert {R.NONE, R.CAPTURE, R.TIMEOUT, R.KEEPIN} <= set(cause.tolist()), np.bincount(cause)
    np.testing.assert_allclose(game.terms.numpy(), ref["terms"], rtol=1e-4, atol=1e-6)
    np.testing.assert_allclose(game.rew_p.numpy(), ref["rew_p"], rtol=1e-4, atol=1e-6)
    np.testing.assert_allclose(game.rew_e.numpy(), ref["rew_e"], rtol=1e-4, atol=1e-6)
    assert np.all(game.terms.numpy()[..., K.R_OBS] == 0.0)  # no obstacles in orbit
    sep = ref["terms"][:, :n, K.R_SEP]
    assert (sep < -0.01).any() if cfg["rewards"]["separation_c"] > 0 else np.all(sep == 0.0)
    # the prediction term is not a constant: it spreads over the batch
    assert np.ptp(ref["terms"][:, :n, K.R_PRED]) > 0.1
    pos, vel = ended_state(game)
    np.testing.assert_allclose(pos, ref["pos"], atol=1e-3)
    np.testing.assert_allclose(vel, ref["vel"], atol=1e-8)
    live = cause == R.NONE
    np.testing.assert_array_equal(game.step_count.numpy()[live], ref["step_count"][live])
    np.testing.assert_allclose(game.ref_pos.numpy()[live], ref["ref_pos"][live], atol=1e-3)
    np.testing.assert_allclose(game.credit.numpy()[live], ref["credit"][live], atol=1e-5)
    np.testing.assert_allclose(game.effort.numpy()[live], ref["effort"][live], rtol=1e-5, atol=1e-5)
    if name == "2v1_fuel_cap":  # burns priced in full, in part and not at all (orbit_2v1's own cap, 30, is never reached here)
        share = (cfg["rewards"]["fuel_cap"] - state["effort"][:, :n]) / (ref["effort"] - state["effort"])[:, :n]
        assert (share >= 1).any() and ((share > 0.05) & (share < 0.95)).any() and (share <= 0).any()


# ----------------------------------------------------------------------------- game ends and resets


def test_each_cause_and_reset(device, rng):
    # final cone: 50 km, 30 deg; a pursuer-evader violation costs less than the pursuers colliding
    cfg = load_task("orbit_3v1", overrides=["curriculum.enabled=false", "rewards.pe_collision_penalty=120.0"])
    G, n = 8, 3
    horizon = int(round(cfg["game"]["horizon"] / cfg["game"]["decision_interval"]))
    game = new_game(cfg, G, device, 11)
    first = R.state_from_game(game)  # the first episode of every game
    s = quiet_state(G, n, rng)
    e = s["pos"][:, n]
    actions = np.zeros((G, n + 1, 3))
    # game 0: capture (pursuer 0 30 km above the evader, on the cone's axis)
    s["pos"][0, 0] = e[0] + [30.0, 0.0, 0.0]
    # game 1: the horizon t_f ends it
    s["step_count"][1] = horizon - 1
    # game 2: the evader leaves its keep-in sphere during the step (99.7 km out, pushed outward)
    s["ref_pos"][2] = e[2] - [99.7, 0.0, 0.0]
    actions[2, n] = [1.0, 0.0, 0.0]
    # game 3: pursuers 0 and 1 come closer than d_safe_pp = 1 km
    s["pos"][3, 1] = s["pos"][3, 0] + [0.0, 0.0, 1.8]
    actions[3, 0], actions[3, 1] = [0.0, 0.0, 1.0], [0.0, 0.0, -1.0]
    # game 4: pursuer 2 comes closer than d_safe_pe = 1 km to the evader (beside it, outside the cone)
    s["pos"][4, 2] = e[4] + [0.0, 0.0, -1.8]
    actions[4, 2] = [0.0, 0.0, 1.0]
    s["vel"] = closed_vel(s["pos"])
    s["ref_vel"] = closed_vel(s["ref_pos"])
    actions[5:] = rng.normal(0.0, 0.5, (G - 5, n + 1, 3))  # games 5-7 go on
    state = set_state(game, **s)
    effort_before = game.effort.numpy().copy()
    take_step(game, actions)
    cur = R.curriculum_from_game(game)
    ref = R.reference_step(state, actions, cfg, cur)

    expected = [K.CAPTURE, K.TIMEOUT, K.KEEPIN, K.COLLISION, K.COLLISION, K.NONE, K.NONE, K.NONE]
    np.testing.assert_array_equal(ref["cause"], expected)  # the scenario is what it says
    np.testing.assert_array_equal(game.cause.numpy(), expected)
    np.testing.assert_array_equal(game.done.numpy(), [1, 1, 1, 1, 1, 0, 0, 0])
    # the kernel's hit flag tells the collision with the evader (game 4, both at fault) from the pursuers' own (3)
    np.testing.assert_array_equal(game.hit.numpy(), [0, 0, 0, 0, 1, 0, 0, 0])
    # the keep-in and collision ends happen inside the interval: the propagation stops at that substep
    assert np.all(ref["end_substep"][2:5] < cfg["game"]["substeps"]), ref["end_substep"]
    assert np.all(ref["end_substep"][2:5] > 1)
    assert ref["end_substep"][0] == 1  # the cone is checked after every substep: inside from the start
    # the final state of an ended game is the old game's, where the reference stopped
    np.testing.assert_allclose(game.final_pos.numpy()[:5], ref["pos"][:5], atol=1e-3)
    np.testing.assert_allclose(game.final_vel.numpy()[:5], ref["vel"][:5], atol=1e-8)
    np.testing.assert_allclose(game.final_ref_pos.numpy()[:5], ref["ref_pos"][:5], atol=1e-3)
    np.testing.assert_allclose(game.terms.numpy(), ref["terms"], rtol=1e-4, atol=1e-6)
    # the fault rule, by hand: the side at fault pays the worst terminal value plus its largest loss per
    # decision for every decision left and one more; the other side sees a time-out at that moment
    rw = cfg["rewards"]
    phi, psi, crash, cap = rw["phi"], rw["psi"], rw["crash_penalty"], rw["terminal_error_max"]
    left = horizon - (state["step_count"] + 1) + 1
    u_p = cfg["game"]["pursuer_u_max"]  # efficiency at full authority: beta (2 m/s)^2 + the fuel price beta_fuel 2 m/s
    fault_p = rw["beta"] * u_p ** 2 + rw["beta_fuel"] * u_p
    fault_e = (rw["wd_pred"] + rw["wa_pred"]) + rw["beta"] * cfg["game"]["evader_u_max"] ** 2
    term = game.terms.numpy()[:, 0, K.R_TERM]
    term_e = game.terms.numpy()[:, n, K.R_TERM]
    assert term[0] == pytest.approx(phi) and term_e[0] == pytest.approx(-phi)  # capture
    assert term[1] < 0.0 and term_e[1] == pytest.approx(-term[1])  # time-out: the failure branch, zero-sum
    # the evader leaves (its fault): the pursuers get a time-out's value, not a prize
    assert -psi * cap <= term[2] < 0.0 and term_e[2] == pytest.approx(-(phi + left[2] * fault_e), rel=1e-5)
    # the pursuers collide (their fault): the evader gets a time-out's value, not the pursuers' penalty
    assert term[3] == pytest.approx(-(psi * cap + left[3] * fault_p) - crash, rel=1e-5)
    assert 0.0 < term_e[3] <= psi * cap
    # too close to the evader: both at fault, the pursuers pay pe_collision_penalty instead of crash_penalty
    assert term[4] == pytest.approx(-(psi * cap + left[4] * fault_p) - 120.0, rel=1e-5)
    assert term_e[4] == pytest.approx(-(phi + left[4] * fault_e), rel=1e-5)
    assert np.all(term[5:] == 0.0) and np.all(term_e[5:] == 0.0)

    # games that go on: untouched by the resets, equal to the reference
    live = slice(5, G)
    np.testing.assert_allclose(game.pos.numpy()[live], ref["pos"][live], atol=1e-3)
    np.testing.assert_allclose(game.vel.numpy()[live], ref["vel"][live], atol=1e-8)
    np.testing.assert_allclose(game.ref_pos.numpy()[live], ref["ref_pos"][live], atol=1e-3)
    np.testing.assert_array_equal(game.step_count.numpy()[live], ref["step_count"][live])
    assert np.all(game.effort.numpy()[live] > effort_before[live])

    # ended games: a fresh initial state that meets the spec, not the first episode replayed
    new = R.state_from_game(game)
    ended = slice(0, 5)
    assert_spec_initial(new["pos"][ended], new["vel"][ended], new["ref_pos"][ended], new["ref_vel"][ended], cfg)
    assert np.all(new["step_count"][ended] == 0)
    assert np.all(game.effort.numpy()[ended] == 0.0)
    assert np.all(np.abs(new["pos"][ended, :n] - first["pos"][ended, :n]).max(axis=(1, 2)) > 1.0)
    assert np.all(np.abs(new["pos"][ended, :n] - ref["pos"][ended, :n]).max(axis=(1, 2)) > 1.0)

    # observations: every game's are those of its current state, the first of the new game where one ended
    obs = R.reference_observations(new, cfg, cur)
    for key in ("obs_p", "obs_e", "critic_p", "critic_e"):
        np.testing.assert_allclose(getattr(game, key).numpy(), obs[key], rtol=1e-5, atol=1e-5, err_msg=key)
    tleft = game.obs_e.numpy()[:, 6 * n + 6]
    assert np.all(tleft[ended] == 1.0) and np.all(tleft[live] < 1.0)
    stale = R.reference_observations({**new, "pos": ref["pos"], "vel": ref["vel"]}, cfg, cur)
    assert np.all(np.abs(game.obs_e.numpy()[ended] - stale["obs_e"][ended]).max(axis=1) > 0.01)
    # the statistics count each cause once
    st = game.stats.numpy()
    assert st[K.ST_GAMES] == 5 and st[K.CAPTURE] == 1 and st[K.TIMEOUT] == 1
    assert st[K.KEEPIN] == 1 and st[K.COLLISION] == 2


def test_resets_draw_fresh_states_that_meet_the_spec(device):
    cfg = load_task("orbit_3v1")  # the curriculum's first, large cone: many games end early
    G, n = 256, 3
    game = new_game(cfg, G, device, 5)
    s = R.state_from_game(game)
    assert_spec_initial(s["pos"], s["vel"], s["ref_pos"], s["ref_vel"], cfg)
    starts = [s["pos"]]
    gen = torch.Generator().manual_seed(0)
    for _ in range(30):
        take_step(game, 3.0 * torch.randn(G, n + 1, 3, generator=gen).numpy())
        done = game.done.numpy().astype(bool)
        if done.any():
            s = R.state_from_game(game)
            assert_spec_initial(s["pos"][done], s["vel"][done], s["ref_pos"][done], s["ref_vel"][done], cfg)
            assert np.all(s["step_count"][done] == 0)
            starts.append(s["pos"][done])
    starts = np.concatenate(starts)
    assert len(starts) > 2 * G  # many resets happened
    rel = (starts[:, :n] - starts[:, n:]).reshape(-1, 3)
    # no draw repeats: every reset is a fresh one
    assert len(np.unique(np.round(rel, 4), axis=0)) == len(rel)
    # uniform in the shell's volume: r^3 uniform on [80^3, 120^3]; directions uniform on the sphere
    r = np.linalg.norm(rel, axis=1)
    assert sps.kstest((r**3 - 80.0**3) / (120.0**3 - 80.0**3), "uniform").pvalue > 1e-3
    assert sps.kstest(rel[:, 2] / r, "uniform", args=(-1.0, 2.0)).pvalue > 1e-3
    assert sps.kstest(np.arctan2(rel[:, 1], rel[:, 0]), "uniform", args=(-math.pi, 2 * math.pi)).pvalue > 1e-3


# ----------------------------------------------------------------------------- determinism


def _run(cfg, G, seed, device, steps, action_seed=0):
    game = new_game(cfg, G, device, seed)
    gen = torch.Generator().manual_seed(action_seed)
    n = cfg["game"]["num_pursuers"]
    for _ in range(steps):
        take_step(game, 1.5 * torch.randn(G, n + 1, 3, generator=gen).numpy())
    names = ("pos", "vel", "ref_pos", "ref_vel", "step_count", "effort", "obs_p", "obs_e", "critic_p", "critic_e",
             "rew_p", "rew_e", "terms", "cause", "stats", "rng")
    return {k: getattr(game, k).numpy().copy() for k in names}


def test_same_seed_same_games(device):
    cfg = load_task("orbit_3v1", overrides=["game.perturbation=0.05"])  # the step draws random numbers too
    a = _run(cfg, 64, 7, device, 200)
    b = _run(cfg, 64, 7, device, 200)
    for k in a:
        if k == "stats":  # float64 sums by atomic adds: their order may vary on a GPU, counts may not
            np.testing.assert_allclose(a[k], b[k], rtol=1e-12, err_msg=k)
        else:
            np.testing.assert_array_equal(a[k], b[k], err_msg=k)
    assert a["stats"][K.ST_GAMES] > 64  # resets happened along the way
    c = _run(cfg, 64, 8, device, 200)
    assert not np.array_equal(a["pos"], c["pos"])
    assert not np.array_equal(a["obs_p"], c["obs_p"])
    # game g's first episode depends only on (seed, g): a smaller batch starts with the same games
    small, big = new_game(cfg, 16, device, 7), new_game(cfg, 64, device, 7)
    np.testing.assert_array_equal(small.pos.numpy(), big.pos.numpy()[:16])
    big.reset(9)
    wp.synchronize_device(big.device)
    assert not np.array_equal(small.pos.numpy(), big.pos.numpy()[:16])
    big.reset(7)
    wp.synchronize_device(big.device)
    np.testing.assert_array_equal(small.pos.numpy(), big.pos.numpy()[:16])
    # games are independent across seeds and indices: no start of seed 8 repeats one of seed 7
    other = new_game(cfg, 64, device, 8)
    p7, p8 = big.pos.numpy().reshape(64, 1, -1), other.pos.numpy().reshape(1, 64, -1)
    assert np.abs(p7 - p8).max(axis=-1).min() > 1e-3


def test_refresh_observations_matches_the_reference_layout(device):
    """Observations rewritten from an assigned state equal the float64 reference layout."""
    import numpy as np

    from pewarp.config import load_task
    from pewarp.engine import Game
    from pewarp.reference import reference_observations

    cfg = load_task("orbit_3v1")
    game = Game(cfg, 8, device)
    rng = np.random.default_rng(3)
    pos = game.pos.numpy() + rng.normal(0, 20.0, size=(8, 4, 3)).astype(np.float32)
    game.pos.assign(pos)
    game.refresh_observations()
    st = {"pos": game.pos.numpy(), "vel": game.vel.numpy(), "ref_pos": game.ref_pos.numpy(),
          "step_count": game.step_count.numpy()}
    ref = reference_observations(st, cfg, tuple(game.curriculum.values.numpy()))
    np.testing.assert_allclose(game.obs_p.numpy(), ref["obs_p"], rtol=1e-5, atol=1e-6)
    np.testing.assert_allclose(game.obs_e.numpy(), ref["obs_e"], rtol=1e-5, atol=1e-6)
