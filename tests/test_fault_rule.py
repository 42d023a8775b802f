"""The fault rule: a side that ends the game by its own fault ends worse off than by any play that continues.

Each test builds games on the edge of an own-fault end (the evader about to leave its keep-in zone, two
pursuers about to collide), plays the fault in one copy of every game and, in another copy, a
continuation chosen to be as bad as the test can make it for that side (the evader hovered around
until it is captured at the end; the pursuers flying away at full thrust until the time-out), and
compares the two returns of the side at fault, undiscounted and discounted. The fault's step is also
checked against the float64 reference. Under the former rule (the evader paid -phi for leaving, the
pursuers -psi err - crash_penalty with err unbounded) both comparisons fail.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch
import warp as wp

from pewarp import reference as R
from pewarp.config import load_task
from pewarp.engine import Game
from pewarp.game import kernels as K
from pewarp.opponents import cw_guidance_pursuer
from pewarp.rl.vecenv import observation_view

GAMMAS = (1.0, 0.99)
N_MOTION = math.sqrt(398600.4418 / 42164.17**3)
E0 = np.array([80.0, 70.0, 150.0])


def closed_vel(pos: np.ndarray) -> np.ndarray:
    """Velocities of closed CW relative orbits through pos."""
    v = np.zeros_like(pos, dtype=np.float64)
    v[..., 1] = -2.0 * N_MOTION * pos[..., 0]
    return v


def load(pos, ref_pos, steps, cfg, device):
    game = Game(cfg, pos.shape[0], device=device, seed=5)
    game.curriculum.set_final()
    wp.synchronize_device(game.device)
    game.pos.assign(pos.astype(np.float32))
    game.vel.assign(closed_vel(pos).astype(np.float32))
    game.ref_pos.assign(ref_pos.astype(np.float32))
    game.ref_vel.assign(closed_vel(ref_pos).astype(np.float32))
    game.step_count.assign(steps.astype(np.int32))
    game.refresh_observations()
    wp.synchronize_device(game.device)
    return game


def play(game: Game, act, side: str, max_steps: int) -> tuple[dict, np.ndarray]:
    """Play every game to its first end with ``act(k, game) -> actions [G, A, 3]``; the side's return per gamma."""
    G, n = game.num_games, game.num_pursuers
    ended = np.zeros(G, bool)
    cause = np.zeros(G, int)
    ret = {gm: np.zeros(G) for gm in GAMMAS}
    for k in range(max_steps):
        game.actions.assign(np.asarray(act(k, game), np.float32))
        game.step()
        wp.synchronize_device(game.device)
        r = game.rew_e.numpy() if side == "evader" else game.rew_p.numpy().reshape(G, n).mean(1)
        live = ~ended
        for gm in GAMMAS:
            ret[gm] += np.where(live, gm**k * r, 0.0)
        done = game.done.numpy().astype(bool)
        cause = np.where(live & done, game.cause.numpy(), cause)
        ended |= done
        if ended.all():
            break
    assert ended.all()
    return ret, cause


def one_decision_against_reference(game: Game, actions: np.ndarray, cfg: dict, side: str, cause: int) -> dict:
    """Play one decision of ``actions`` in every game, check that each ended by ``cause`` and that the kernel's reward
    terms equal the float64 reference's at the final cone; the side's return per gamma."""
    state = R.state_from_game(game)
    ret, got = play(game, lambda k, g: actions, side, 1)
    assert np.all(got == cause), np.bincount(got)
    cur = (cfg["curriculum"]["L"][1], math.radians(cfg["curriculum"]["theta"][1]), cfg["curriculum"]["tp"][1])
    np.testing.assert_allclose(game.terms.numpy(), R.reference_step(state, actions, cfg, cur)["terms"], rtol=1e-4,
                               atol=1e-5)
    return ret


def guided_pursuers(cfg: dict, G: int, n: int):
    """``act`` for ``play``: CW guidance flies the pursuers, the evader holds still."""
    guide = cw_guidance_pursuer(cfg)

    def act(k, game):
        a = np.zeros((G, n + 1, 3))
        with torch.inference_mode():
            a[:, :n] = guide(observation_view(game, "pursuer")).numpy().reshape(G, n, 3)
        return a

    return act


@pytest.fixture
def cfg():
    return load_task("orbit_2v1", ["curriculum.enabled=false"])


@pytest.mark.parametrize("rules", [(), ("rewards.capture_charge=true",),
                                   ("rewards.capture_charge=true", "rewards.evader_fault_penalty=150")])
def test_evader_leaving_is_worse_than_being_captured_late(device, rules):
    """Also under the capture charge, where a capture costs nearly what a fault does, and with the extra penalty
    that widens that margin (by exactly the penalty)."""
    cfg = load_task("orbit_2v1", ["curriculum.enabled=false", *rules])
    n, H = 2, 100
    steps = np.array([0, 20, 50, 80, 95, 98] * 4)
    G = len(steps)
    e = E0 + np.random.default_rng(0).uniform(-3, 3, (G, 3))
    pos = np.zeros((G, n + 1, 3))
    pos[:, n] = e
    pos[:, 0] = e + [0.0, -70.0, 10.0]  # along-track from the evader: it stays there unforced
    pos[:, 1] = e + [0.0, 90.0, 0.0]
    ref_pos = e - [0.0, 99.6, 0.0]  # the evader 99.6 km along-track from the centre of its 100 km zone
    out = np.zeros((G, n + 1, 3))
    out[:, n] = [0.0, 1.0, 0.0]  # 2 m/s outward: 1.2 km in one decision

    fault = load(pos, ref_pos, steps, cfg, device)
    ret_fault = one_decision_against_reference(fault, out, cfg, "evader", K.KEEPIN)
    # what the former rule paid for leaving: -phi plus this step's prediction and efficiency terms
    former = -cfg["rewards"]["phi"] + fault.terms.numpy()[:, n, [K.R_PRED, K.R_EFF]].sum(1)

    # continuing: the evader stays still inside its zone, paying its prediction term every decision, while
    # CW guidance brings the pursuers into the cone
    go = load(pos, ref_pos, steps, cfg, device)
    ret_go, cause_go = play(go, guided_pursuers(cfg, G, n), "evader", H)
    early = steps <= 50
    assert np.all(cause_go[early] == K.CAPTURE), np.bincount(cause_go)
    for gm in GAMMAS:
        assert np.all(ret_fault[gm] < ret_go[gm]), (gm, ret_fault[gm] - ret_go[gm])
    # the former rule broke the invariant here: being captured cost more than leaving
    if not rules:
        assert np.all(ret_go[1.0][early] < former[early])
    penalty = cfg["rewards"]["evader_fault_penalty"]
    F_e = R.RefParams.from_config(cfg).fault_step_e
    np.testing.assert_allclose(fault.terms.numpy()[:, n, K.R_TERM],
                               -(cfg["rewards"]["phi"] + (H - steps) * F_e) - penalty, rtol=1e-5)


def test_pursuers_colliding_is_worse_than_flying_away(device, cfg):
    n, H = 2, 100
    steps = np.array([0, 10, 40, 70, 90, 98] * 4)
    G = len(steps)
    e = E0 + np.random.default_rng(1).uniform(-3, 3, (G, 3))
    pos = np.zeros((G, n + 1, 3))
    pos[:, n] = e
    pos[:, 0] = e + [-70.0, 0.0, 0.0]
    pos[:, 1] = pos[:, 0] + [0.0, 0.0, 1.6]
    ref_pos = e.copy()
    crash = np.zeros((G, n + 1, 3))
    crash[:, 0], crash[:, 1] = [0.0, 0.0, 1.0], [0.0, 0.0, -1.0]  # towards each other, d_safe_pp = 1 km

    fault = load(pos, ref_pos, steps, cfg, device)
    ret_fault = one_decision_against_reference(fault, crash, cfg, "pursuer", K.COLLISION)

    # continuing: both pursuers thrust away from the evader (and apart) at full authority until t_f
    away = np.zeros((G, n + 1, 3))
    away[:, 0], away[:, 1] = [-0.8, 0.0, -0.6], [-0.8, 0.0, 0.6]
    go = load(pos, ref_pos, steps, cfg, device)
    ret_go, cause_go = play(go, lambda k, g: away, "pursuer", H)
    assert np.all(cause_go == K.TIMEOUT), np.bincount(cause_go)
    # the time-out's error passes the cap in the long games: the uncapped failure branch was unbounded
    far = steps <= 40
    assert np.all(ret_go[1.0][far] < -cfg["rewards"]["psi"] * 2.5)
    for gm in GAMMAS:
        assert np.all(ret_fault[gm] < ret_go[gm]), (gm, ret_fault[gm] - ret_go[gm])


@pytest.mark.parametrize("charge", [True, False])
def test_capture_charge_makes_a_later_capture_no_worse_for_the_evader(device, charge):
    """A still evader captured at once vs the same evader captured later by CW guidance from further out.

    With ``rewards.capture_charge`` the earlier capture is the worse one for the evader (it pays its largest
    per-decision loss for every decision left); without it, undiscounted, the earlier capture is the better
    one, which is what a learned evader that surrenders (caught as soon as a still one) was paid for."""
    cfg = load_task("orbit_2v1", ["curriculum.enabled=false", f"rewards.capture_charge={str(charge).lower()}"])
    n, H = 2, 100
    steps = np.array([0, 10, 25, 40, 50] * 4)
    G = len(steps)
    e = E0 + np.random.default_rng(2).uniform(-3, 3, (G, 3))
    ref_pos = e.copy()
    now = np.zeros((G, n + 1, 3))
    now[:, n] = e
    now[:, 0] = e + [20.0, 0.0, 0.0]  # on the cone's axis (+x), 20 km out: inside the final cone (L = 50 km)
    now[:, 1] = e + [0.0, 90.0, 0.0]
    late = now.copy()
    late[:, 0] = e + [0.0, -70.0, 10.0]  # outside the cone: guidance needs some decisions to bring it in
    still = np.zeros((G, n + 1, 3))

    game = load(now, ref_pos, steps, cfg, device)
    ret_now = one_decision_against_reference(game, still, cfg, "evader", K.CAPTURE)
    fault_e = R.RefParams.from_config(cfg).fault_step_e
    charged = (H - steps - 1) * fault_e if charge else 0.0  # decisions left after the capturing one
    np.testing.assert_allclose(game.terms.numpy()[:, n, K.R_TERM], -cfg["rewards"]["phi"] - charged, rtol=1e-5)

    go = load(late, ref_pos, steps, cfg, device)
    ret_late, cause_late = play(go, guided_pursuers(cfg, G, n), "evader", H)
    assert np.all(cause_late == K.CAPTURE), np.bincount(cause_late)
    if charge:
        for gm in GAMMAS:
            assert np.all(ret_now[gm] < ret_late[gm]), (gm, ret_late[gm] - ret_now[gm])
    else:  # the former rule, undiscounted: each decision before the capture only cost the evader its prediction
        # term (discounting shrinks the later -phi, which is all that favours delay there)
        assert np.all(ret_late[1.0] < ret_now[1.0]), ret_now[1.0] - ret_late[1.0]


@pytest.mark.parametrize("charge", [True, False])
def test_failure_charge_makes_every_lost_game_cost_full_authority(device, charge):
    """``rewards.failure_charge``: in a game that ends without a capture, each pursuer's discounted sum of R_EFF
    equals what burning its full authority at every decision would have cost, -e_max (1 - gamma^k) / (1 - gamma)
    over the k decisions played, whatever it burned (closed form); so no chase's fuel can make giving up pay. The
    cone is made too small to capture in; random burns of random size end the games by time-outs and keep-in exits
    (the evader's fault, a time-out for the pursuers). Without the charge the sum depends on the burns."""
    cfg = load_task("orbit_2v1", ["curriculum.enabled=false", "curriculum.L=[0.001, 0.001]",
                                  "curriculum.theta=[0.001, 0.001]", f"rewards.failure_charge={str(charge).lower()}"])
    G, n = 24, 2
    gamma = cfg["ppo"]["gamma"]
    rw, u_max = cfg["rewards"], cfg["game"]["pursuer_u_max"]
    e_max = rw["lambda_eff"] * (rw["beta"] * u_max + rw["beta_fuel"]) * u_max  # [reward per decision]
    game = Game(cfg, G, device=device, seed=3)
    rng = np.random.default_rng(4)
    disc = np.zeros((G, n))
    played = np.zeros(G, int)
    cause = np.zeros(G, int)
    ended = np.zeros(G, bool)
    for k in range(100):
        a = rng.uniform(-1.0, 1.0, (G, n + 1, 3)) * rng.uniform(0.0, 1.0, (G, n + 1, 1))
        a[::2, n] = 0.0  # half the evaders hold still (time-outs), the others random-walk out of their zones
        game.actions.assign(a.astype(np.float32))
        game.step()
        wp.synchronize_device(game.device)
        live = ~ended
        disc[live] += gamma**k * game.terms.numpy()[live, :n, K.R_EFF]
        done = game.done.numpy().astype(bool)
        cause = np.where(live & done, game.cause.numpy(), cause)
        played = np.where(live & done, k + 1, played)
        ended |= done
    assert ended.all() and not np.any(cause == K.CAPTURE), np.bincount(cause)
    assert {K.TIMEOUT, K.KEEPIN} <= set(cause.tolist()), np.bincount(cause)
    full = -e_max * (1.0 - gamma**played) / (1.0 - gamma)
    if charge:
        np.testing.assert_allclose(disc, np.repeat(full[:, None], n, 1), rtol=2e-5)
    else:  # the burns were below full authority on average: the pursuers paid less than that
        assert np.all(disc > full[:, None] * 0.9), (disc, full)
