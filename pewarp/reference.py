"""A plain float64 NumPy reference of one step of the orbital game, written for reading, not speed.

It restates DESIGN.md ("Orbital game", "Rewards") and follows the conventions of the Warp kernels
(``pewarp/game/kernels.py``, ``pewarp/dynamics/orbit/funcs.py``) without sharing any code with them (only
the reward-term slot numbers, the observation's column order, the table ``pewarp.game.layout``, and the
config's derived quantities, ``pewarp.game.spec.GameSpec``: decisions per game, control limits in km/s, mean
motion, the fault rule's bounds, are imported), so that the tests can hold the kernels' arithmetic to it. Frame: Hill / QSW of a circular GEO reference
orbit, x radial outward, y along-track, z orbit normal; km, s, km/s; angles in radians.

One step of one game, in the kernels' order:

1. actions: a non-finite action becomes zero (and is counted); dv = clip_norm(a * dv_max, dv_max);
   the impulse is added to the velocity at the start of the decision;
2. truth propagation: ``substeps`` RK4 steps of the nonlinear relative two-body motion (the
   evader's unforced reference trajectory too), the constraints checked after each substep
   (collision: any pursuer-evader distance < d_safe_pe or pursuer-pursuer < d_safe_pp; then the
   evader's keep-in), then the capture cone (any / all pursuers inside it); the first violation
   or capture stops the propagation there (a violation in the same substep takes precedence);
3. the step counter grows by one;
4. t_f, where the game has not ended otherwise;
5. rewards: prediction per pursuer (CW STM over t_p, zero control), the team terminal reward,
   each agent's efficiency; the evader's are the negated best prediction and terminal reward plus
   its own efficiency;
6. the cause of the game end.

Resets are not modelled: compare with a ``Game``'s ``final_pos``/``final_vel`` for games that ended.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from pewarp.game import layout
from pewarp.game.kernels import NUM_TERMS, R_EFF, R_PRED, R_SEP, R_TERM
from pewarp.dynamics import circular_orbit, get_rules
from pewarp.dynamics.orbit import MU_EARTH, R_GEO
from pewarp.game.spec import GameSpec, learner_section

MU, A_GEO = MU_EARTH, R_GEO  # [km^3/s^2], [km] (the orbit domain's constants)

# causes of a game end, as in pewarp.game.kernels (restated, not imported)
NONE, CAPTURE, TIMEOUT, KEEPIN, COLLISION = 0, 1, 2, 3, 4
# the reward term slots (R_PRED, R_TERM, R_EFF, R_OBS, R_SEP, R_CLR, NUM_TERMS) are the kernels' (pewarp.game.kernels);
# R_OBS and R_CLR stay zero here (no obstacles or walls in orbit)


def mean_motion(mu: float = MU, a: float = A_GEO) -> float:
    """n = sqrt(mu / a^3) [rad/s]."""
    return math.sqrt(mu / a**3)


# ----------------------------------------------------------------------------- CW model


def cw_matrix(n: float) -> np.ndarray:
    """The 6x6 system matrix A of the CW equations, state (x, y, z, x', y', z')."""
    A = np.zeros((6, 6))
    A[0:3, 3:6] = np.eye(3)
    A[3, 0] = 3.0 * n * n  # x'' = 3n^2 x + 2n y'
    A[3, 4] = 2.0 * n
    A[4, 3] = -2.0 * n  # y'' = -2n x'
    A[5, 2] = -n * n  # z'' = -n^2 z
    return A


def cw_stm(t: float, n: float) -> np.ndarray:
    """The CW state transition matrix Phi(t) in closed form (DESIGN.md), a 6x6 float64 array."""
    nt = n * t
    c, s = math.cos(nt), math.sin(nt)
    Phi_rr = np.array([[4 - 3 * c, 0, 0], [6 * (s - nt), 1, 0], [0, 0, c]])
    Phi_rv = np.array([[s / n, 2 * (1 - c) / n, 0], [2 * (c - 1) / n, (4 * s - 3 * nt) / n, 0], [0, 0, s / n]])
    Phi_vr = np.array([[3 * n * s, 0, 0], [6 * n * (c - 1), 0, 0], [0, 0, -n * s]])
    Phi_vv = np.array([[c, 2 * s, 0], [-2 * s, 4 * c - 3, 0], [0, 0, c]])
    return np.block([[Phi_rr, Phi_rv], [Phi_vr, Phi_vv]])


def cw_propagate(r, v, t: float, n: float):
    """(r(t), v(t)) of the CW model with zero control, via the STM."""
    x = cw_stm(t, n) @ np.concatenate([np.asarray(r, float), np.asarray(v, float)])
    return x[:3], x[3:]


def cw_accel(r, v, n: float) -> np.ndarray:
    """Acceleration of the CW model: (3n^2 x + 2n y', -2n x', -n^2 z)."""
    return np.array([3 * n * n * r[0] + 2 * n * v[1], -2 * n * v[0], -n * n * r[2]])


# ----------------------------------------------------------------------------- truth model


def battin_f(q: float) -> float:
    """f(q) = q (3 + 3q + q^2) / (1 + (1+q)^1.5), equal to (1+q)^1.5 - 1 without cancellation."""
    return q * (3 + 3 * q + q * q) / (1 + (1 + q) ** 1.5)


def nonlinear_accel(r, v, n: float, mu: float = MU, a: float = A_GEO) -> np.ndarray:
    """Relative two-body acceleration in the rotating frame of a circular chief of radius a.

    x'' = 2n y' + n^2 x + dg_x, y'' = -2n x' + n^2 y + dg_y, z'' = dg_z, with
    dg = -mu / r_d^3 (rho - f(q) r_c), r_c = (a, 0, 0), r_d = |r_c + rho|, q = rho.(2 r_c + rho) / a^2.
    """
    rho = np.asarray(r, float)
    r_c = np.array([a, 0.0, 0.0])
    r_d = np.linalg.norm(r_c + rho)
    q = rho @ (2 * r_c + rho) / a**2
    dg = -mu / r_d**3 * (rho - battin_f(q) * r_c)
    return np.array([2 * n * v[1] + n * n * rho[0] + dg[0], -2 * n * v[0] + n * n * rho[1] + dg[1], dg[2]])


def nonlinear_rhs(t, y, n: float, mu: float = MU, a: float = A_GEO) -> np.ndarray:
    """d/dt (r, v) of the truth model, for ``scipy.integrate.solve_ivp``."""
    return np.concatenate([y[3:], nonlinear_accel(y[:3], y[3:], n, mu, a)])


def rk4_step(r, v, w, h: float, n: float, mu: float = MU, a: float = A_GEO):
    """One classical RK4 step of the truth model with a constant extra acceleration w."""
    r, v, w = (np.asarray(x, float) for x in (r, v, w))

    def f(rr, vv):
        return vv, nonlinear_accel(rr, vv, n, mu, a) + w

    k1r, k1v = f(r, v)
    k2r, k2v = f(r + 0.5 * h * k1r, v + 0.5 * h * k1v)
    k3r, k3v = f(r + 0.5 * h * k2r, v + 0.5 * h * k2v)
    k4r, k4v = f(r + h * k3r, v + h * k3v)
    return r + h / 6 * (k1r + 2 * k2r + 2 * k3r + k4r), v + h / 6 * (k1v + 2 * k2v + 2 * k3v + k4v)


# ----------------------------------------------------------------------------- game geometry


def clip_norm(u, u_max: float) -> np.ndarray:
    """u scaled down to norm u_max if longer, the direction kept."""
    u = np.asarray(u, float)
    m = np.linalg.norm(u)
    return u * (u_max / m) if m > u_max else u


def angle_between(r, u) -> float:
    """Angle between r and the unit vector u, in [0, pi]; 0 for r = 0."""
    return math.atan2(np.linalg.norm(np.cross(r, u)), float(np.dot(r, u)))


def in_cone(r, u, L: float, theta: float, d_min: float) -> bool:
    """d_min <= |r| <= L and angle(r, u) <= theta (r: pursuer relative to the evader)."""
    d = float(np.linalg.norm(r))
    return d_min <= d <= L and angle_between(r, u) <= theta


def shaped_reward(r, u, L: float, theta: float, rw: dict) -> float:
    """w_d exp(-k_L max(0,|r|-L)^2/L^2) + w_a exp(-k_theta max(0,angle-theta)^2/theta^2)."""
    ed = max(0.0, np.linalg.norm(r) - L) / L
    ea = max(0.0, angle_between(r, u) - theta) / theta
    return rw["wd_pred"] * math.exp(-rw["k_L"] * ed**2) + rw["wa_pred"] * math.exp(-rw["k_theta"] * ea**2)


def separation(pos, i: int, n: int, rw: dict, d_safe_pp: float) -> float:
    """Pursuer i's R_separation: -c min(1, (R - d) / (R - d_safe_pp))^2 over the teammates at d < R."""
    c, rng = rw["separation_c"], rw["separation_range"]
    if c <= 0.0:
        return 0.0
    total = 0.0
    for j in range(n):
        d = float(np.linalg.norm(pos[i] - pos[j]))
        if j != i and d < rng:
            total -= c * min(1.0, (rng - d) / (rng - d_safe_pp)) ** 2
    return total


def terminal_error(r, u, L: float, theta: float, rw: dict) -> float:
    """w_d max(0,|r|-L)/L + w_a max(0,angle-theta)/theta: the failure branch of R_terminal."""
    e_dist = max(0.0, np.linalg.norm(r) - L) / L
    e_angle = max(0.0, angle_between(r, u) - theta) / theta
    return rw["wd_term"] * e_dist + rw["wa_term"] * e_angle


# ----------------------------------------------------------------------------- one game step


@dataclass
class RefParams:
    """The orbital game's settings in kernel units (km, s, km/s, rad), read from a task config."""

    n_p: int
    dt: float  # decision interval [s]
    substeps: int
    horizon_steps: int
    dv_max_p: float  # [km/s]
    dv_max_e: float
    u_to_si: float  # km/s of delta-v -> m/s
    n: float  # mean motion [rad/s]
    mu: float
    a: float
    axis: np.ndarray
    capture_all: bool
    d_safe_pp: float
    d_safe_pe: float
    keepin: float
    rw: dict
    fault_step_p: float  # largest per-decision loss of a pursuer / the evader (pewarp.game.spec.fault_step_losses)
    fault_step_e: float
    gamma: float  # the pursuers' learner's discount, the compounding of rewards.failure_charge

    @classmethod
    def from_config(cls, cfg: dict) -> "RefParams":
        g, o = cfg["game"], cfg[cfg["domain"]]
        if not circular_orbit(get_rules(cfg["domain"])):
            raise ValueError(f"the reference models orbital relative motion only, not the {cfg['domain']} domain")
        axis = np.asarray(g["cone_axis"], float)
        spec = GameSpec.from_config(cfg)
        return cls(
            n_p=g["num_pursuers"], dt=g["decision_interval"], substeps=g["substeps"],
            horizon_steps=spec.horizon_steps, dv_max_p=spec.u_max_p, dv_max_e=spec.u_max_e, u_to_si=spec.u_to_si,
            n=mean_motion(o["mu"], o["a_ref"]), mu=o["mu"], a=o["a_ref"], axis=axis / np.linalg.norm(axis),
            capture_all=g["capture_rule"] == "all", d_safe_pp=g["d_safe_pp"], d_safe_pe=g["d_safe_pe"],
            keepin=o["keepin_radius"], rw=dict(cfg["rewards"]), fault_step_p=spec.fault_step_p,
            fault_step_e=spec.fault_step_e, gamma=cfg[learner_section(cfg)]["gamma"],
        )


def state_from_game(game) -> dict:
    """Float64 NumPy copies of a ``pewarp.engine.Game``'s state (host reads)."""
    return {
        "pos": game.pos.numpy().astype(np.float64),
        "vel": game.vel.numpy().astype(np.float64),
        "ref_pos": game.ref_pos.numpy().astype(np.float64),
        "ref_vel": game.ref_vel.numpy().astype(np.float64),
        "step_count": game.step_count.numpy().astype(np.int64),
        "forgone": game.forgone.numpy().astype(np.float64),
        "credit": game.credit.numpy().astype(np.float64),
        "effort": game.effort.numpy().astype(np.float64),
    }


def curriculum_from_game(game) -> tuple[float, float, float]:
    """(L [km], theta [rad], t_p [s]) as last used by the game's step."""
    L, th, tp = game.curriculum.values.numpy()[:3].astype(np.float64)
    return float(L), float(th), float(tp)


def sanitize_actions(actions) -> tuple[np.ndarray, int]:
    """Non-finite actions (any component NaN or inf) become zero; returns (actions, how many)."""
    a = np.array(actions, dtype=np.float64)
    bad = ~np.all(np.isfinite(a), axis=-1)
    a[bad] = 0.0
    return a, int(bad.sum())


def _constraint_cause(pos: np.ndarray, ref_pos: np.ndarray, P: RefParams) -> int:
    """The constraint violated by one game's positions (pursuers first, evader last), or NONE."""
    n = P.n_p
    re = pos[n]
    for i in range(n):
        if np.linalg.norm(pos[i] - re) < P.d_safe_pe:
            return COLLISION
        for j in range(i + 1, n):
            if np.linalg.norm(pos[i] - pos[j]) < P.d_safe_pp:
                return COLLISION
    if np.linalg.norm(re - ref_pos) > P.keepin:
        return KEEPIN
    return NONE


def reference_step(state: dict, actions, cfg: dict, curriculum: tuple[float, float, float],
                   perturb=None) -> dict:
    """One decision of every game in float64.

    state: ``pos``, ``vel`` (G, A, 3), ``ref_pos``, ``ref_vel`` (G, 3), ``step_count`` (G,), optional ``forgone``
    (G, A: rewards.failure_charge's forgone cost), ``credit`` (G, A: rewards.fuel_match's unmatched evader burn
    [m/s]) and ``effort`` (G, A: each agent's delta-v in the game so far [m/s], rewards.fuel_cap's), zero if
    absent; agents ordered pursuers then evader; actions: normalized (G, A, 3); curriculum: (L, theta, t_p);
    perturb: optional constant extra acceleration per agent (G, A, 3) [km/s^2].

    Returns the state after the step (before any reset) and ``control`` (the applied delta-v,
    km/s), ``rew_p`` (G*n,), ``rew_e`` (G,), ``terms`` (G, A, NUM_TERMS), ``cause`` (G,), ``end_substep`` (G,: the
    substeps integrated, fewer than ``substeps`` where a constraint stopped the game) and ``bad_actions``.
    """
    P = RefParams.from_config(cfg)
    L, theta, tp = curriculum[:3]  # (the obstacles' radius fraction, if given, is not used here)
    rw = P.rw
    n, A = P.n_p, P.n_p + 1
    pos = np.array(state["pos"], dtype=np.float64)
    vel = np.array(state["vel"], dtype=np.float64)
    ref_pos = np.array(state["ref_pos"], dtype=np.float64)
    ref_vel = np.array(state["ref_vel"], dtype=np.float64)
    steps = np.array(state["step_count"], dtype=np.int64)
    G = pos.shape[0]
    forgone = np.array(state.get("forgone", np.zeros((G, A))), dtype=np.float64)
    credit = np.array(state.get("credit", np.zeros((G, A))), dtype=np.float64)
    effort = np.array(state.get("effort", np.zeros((G, A))), dtype=np.float64)
    act, bad = sanitize_actions(actions)
    w_all = np.zeros((G, A, 3)) if perturb is None else np.asarray(perturb, float)

    control = np.zeros((G, A, 3))
    terms = np.zeros((G, A, NUM_TERMS))
    rew_p = np.zeros(G * n)
    rew_e = np.zeros(G)
    cause = np.zeros(G, dtype=np.int64)
    end_substep = np.full(G, P.substeps, dtype=np.int64)
    h = P.dt / P.substeps
    for g in range(G):
        # 1. impulses
        for a in range(A):
            dv_max = P.dv_max_e if a == n else P.dv_max_p
            control[g, a] = clip_norm(act[g, a] * dv_max, dv_max)
            vel[g, a] = vel[g, a] + control[g, a]
        # 2. truth propagation, constraints after every substep
        c = NONE
        for k in range(P.substeps):
            for a in range(A):
                pos[g, a], vel[g, a] = rk4_step(pos[g, a], vel[g, a], w_all[g, a], h, P.n, P.mu, P.a)
            ref_pos[g], ref_vel[g] = rk4_step(ref_pos[g], ref_vel[g], np.zeros(3), h, P.n, P.mu, P.a)
            c = _constraint_cause(pos[g], ref_pos[g], P)
            if c == NONE:  # then the capture cone, after every substep as well
                inside = [in_cone(pos[g, i] - pos[g, n], P.axis, L, theta, P.d_safe_pe) for i in range(n)]
                if all(inside) if P.capture_all else any(inside):
                    c = CAPTURE
            if c != NONE:
                end_substep[g] = k + 1
                break
        # 3. step counter
        steps[g] += 1
        # 4. the horizon
        re, ve = pos[g, n], vel[g, n]
        if c == NONE and steps[g] >= P.horizon_steps:
            c = TIMEOUT
        cause[g] = c
        # 5. rewards
        preds, errs = [], []
        for i in range(n):
            r_tp, v_tp = pos[g, i] - re, vel[g, i] - ve
            r_pred, _ = cw_propagate(r_tp, v_tp, tp, P.n)
            preds.append(shaped_reward(r_pred, P.axis, L, theta, rw))
            errs.append(terminal_error(r_tp, P.axis, L, theta, rw))
        # a pursuer-evader safety violation: its own penalty for the pursuers, a loss for the evader too
        pe_hit = c == COLLISION and any(np.linalg.norm(pos[g, i] - re) < P.d_safe_pe for i in range(n))
        # the fault rule: a capture pays the pursuers phi, a time-out -psi min(err, err_max) (zero-sum);
        # the side at fault pays more than continuing could cost it, the other side sees a time-out
        left = P.horizon_steps - steps[g] + 1  # decisions the game still had, and one more
        if c == CAPTURE:
            r_term = rw["phi"]
        elif c != NONE:
            r_term = -rw["psi"] * min(min(errs), rw["terminal_error_max"])
        else:
            r_term = 0.0
        term_p, term_e = rw["lambda_term"] * r_term, -rw["mu_term"] * r_term
        if c == CAPTURE and rw["capture_charge"]:  # a later capture never costs the evader more
            term_e -= (left - 1) * P.fault_step_e
        if c == COLLISION:
            term_p = -(rw["lambda_term"] * rw["psi"] * rw["terminal_error_max"] + left * P.fault_step_p) \
                - (rw["pe_collision_penalty"] if pe_hit else rw["crash_penalty"])
        if pe_hit or c == KEEPIN:
            term_e = -(rw["mu_term"] * rw["phi"] + left * P.fault_step_e) - rw["evader_fault_penalty"]
        for a in range(A):
            dv_ms = P.u_to_si * np.linalg.norm(control[g, a])  # [m/s]
            fuel = rw["beta_fuel"] if a < n else 0.0  # the pursuers' fuel price only
            effort[g, a] += dv_ms
            if rw["fuel_cap"] > 0.0 and dv_ms > 0.0:  # only the burn's share below the cap of the game's delta-v
                fuel *= min(max((rw["fuel_cap"] - (effort[g, a] - dv_ms)) / dv_ms, 0.0), 1.0)
            free = P.u_to_si * np.linalg.norm(control[g, n]) if rw["fuel_beyond_evader"] else 0.0
            if a < n and rw["fuel_beyond_evader"] and rw["fuel_match"] == "game":  # and what it has not matched
                free += credit[g, a]
                credit[g, a] = max(free - dv_ms, 0.0)
            r_eff = -(rw["beta"] * dv_ms * dv_ms + fuel * max(dv_ms - free, 0.0))
            if a < n:
                terms[g, a, R_PRED] = rw["lambda_pred"] * preds[a]
                terms[g, a, R_TERM] = term_p
                terms[g, a, R_EFF] = rw["lambda_eff"] * r_eff
                if rw["failure_charge"]:  # the efficiency cost forgone, compounded, charged at every end but a capture
                    u_max = cfg["game"]["pursuer_u_max"]
                    forgone[g, a] = forgone[g, a] / P.gamma + rw["lambda_eff"] * (
                        (rw["beta"] * u_max + rw["beta_fuel"]) * u_max + r_eff)
                    if c not in (NONE, CAPTURE):
                        terms[g, a, R_EFF] -= forgone[g, a]
                terms[g, a, R_SEP] = separation(pos[g], a, n, rw, P.d_safe_pp)
                rew_p[g * n + a] = terms[g, a].sum()
            else:
                terms[g, a, R_PRED] = -rw["mu_pred"] * max(preds)
                terms[g, a, R_TERM] = term_e
                terms[g, a, R_EFF] = rw["mu_eff"] * r_eff
                rew_e[g] = terms[g, a].sum()
    return {"pos": pos, "vel": vel, "ref_pos": ref_pos, "ref_vel": ref_vel, "step_count": steps, "forgone": forgone, "credit": credit, "effort": effort,
            "control": control, "rew_p": rew_p, "rew_e": rew_e, "terms": terms, "cause": cause,
            "end_substep": end_substep, "bad_actions": bad}


# ----------------------------------------------------------------------------- observations


def reference_observations(state: dict, cfg: dict, curriculum: tuple[float, float, float]) -> dict:
    """The observations of both sides for a state (orbital game without obstacles).

    Evader row g: every pursuer's (r_p - r_e, v_p - v_e) scaled, in index order. Pursuer row g*n+i:
    its own relative state first, then the other pursuers in cyclic order (i+1, i+2, ...). Then, on
    every row: the evader's keep-in offset / l, v_e / vel_scale, the time left as a fraction of t_f,
    L / pos_scale, theta, the cone axis. The critic rows append r_e / pos_scale and t_p / (10 T_d).

    The values are computed here, in float64; only the order of the blocks and of the pursuer slots is the
    layout table's (``pewarp.game.layout``), which holds a block this does not compute (a ``KeyError``).
    """
    P = RefParams.from_config(cfg)
    g_cfg = cfg["game"]
    ps, vs = 1.0 / g_cfg["pos_scale"], 1.0 / g_cfg["vel_scale"]
    L, theta, tp = curriculum[:3]  # (the obstacles' radius fraction, if given, is not used here)
    pos, vel = np.asarray(state["pos"], float), np.asarray(state["vel"], float)
    G, n = pos.shape[0], P.n_p
    lay = layout.for_sizes(n)  # the orbital game: no obstacles, no arena
    rows = {side: lay.slot_agents(side) for side in ("pursuer", "evader")}
    obs_p, obs_e, crit_p, crit_e = [], [], [], []
    for g in range(G):
        re, ve = pos[g, n], vel[g, n]
        # pursuer j's blocks, then the game's
        agent = [{"rel_pos": (pos[g, j] - re) * ps, "rel_vel": (vel[g, j] - ve) * vs} for j in range(n)]
        tleft = (P.horizon_steps - state["step_count"][g]) / P.horizon_steps
        blocks = {"keepin_offset": (re - state["ref_pos"][g]) / P.keepin, "evader_vel": ve * vs, "time_left": [tleft],
                  "cone_L": [L * ps], "cone_theta": [theta], "cone_axis": P.axis,
                  "evader_pos": re * ps, "prediction_horizon": [tp / (10.0 * P.dt)]}
        tail = np.concatenate([blocks[b.key] for b in lay.shared])
        extra = np.concatenate([blocks[b.key] for b in lay.critic_blocks])
        for side, obs, crit in (("evader", obs_e, crit_e), ("pursuer", obs_p, crit_p)):
            for slots in rows[side]:
                row = np.concatenate([agent[j][b.key] for j in slots for b in lay.per_pursuer] + [tail])
                obs.append(row)
                crit.append(np.concatenate([row, extra]))
    return {"obs_p": np.array(obs_p), "obs_e": np.array(obs_e), "critic_p": np.array(crit_p),
            "critic_e": np.array(crit_e)}
