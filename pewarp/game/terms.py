"""The game's Warp functions that no domain changes: the capture cone, the reward terms, the obstacles, the uniform
shell of the starts, and the step's stages that never call the domain (the decision count and time-out, the closest
approach, the fault rule's terminal terms). ``pewarp.game.kernels.build`` composes them with a domain's functions."""

import warp as wp

from pewarp.game.codes import CAPTURE, COLLISION, E_CRASH, KEEPIN, NONE, P_CRASH, TIMEOUT
from pewarp.game.params import GameParams



@wp.func
def angle_between(r: wp.vec3, u: wp.vec3):
    """Angle between r and the unit vector u in [0, pi], finite for r = 0 (atan2 form)."""
    return wp.atan2(wp.length(wp.cross(r, u)), wp.dot(r, u))


@wp.func
def in_cone(r: wp.vec3, u: wp.vec3, L: float, theta: float, d_min: float):
    """A pursuer at r relative to the evader is inside the capture cone."""
    d = wp.length(r)
    return d >= d_min and d <= L and angle_between(r, u) <= theta


@wp.func
def cone_captured(pos: wp.array2d(dtype=wp.vec3), g: int, n: int, L: float, theta: float, p: GameParams, axis: wp.vec3):
    """Game g's pursuers meet the capture rule: any (or, with capture_all, every) pursuer inside the cone."""
    re = pos[g, n]
    n_in = int(0)
    for i in range(n):
        if in_cone(pos[g, i] - re, axis, L, theta, p.d_safe_pe):
            n_in = n_in + 1
    if p.capture_all != 0:
        return n_in == n
    return n_in > 0


@wp.func
def shaped_reward(r: wp.vec3, u: wp.vec3, L: float, theta: float, p: GameParams):
    """w_d exp(-k_L max(0,|r|-L)^2/L^2) + w_a exp(-k_theta max(0,angle-theta)^2/theta^2)."""
    ed = wp.max(0.0, wp.length(r) - L) / L
    ea = wp.max(0.0, angle_between(r, u) - theta) / theta
    return p.wd_pred * wp.exp(-p.k_L * ed * ed) + p.wa_pred * wp.exp(-p.k_theta * ea * ea)


@wp.func
def terminal_error(r: wp.vec3, u: wp.vec3, L: float, theta: float, p: GameParams):
    """w_d max(0,|r|-L)/L + w_a max(0,angle-theta)/theta, the failure branch of R_terminal."""
    return p.wd_term * wp.max(0.0, wp.length(r) - L) / L + p.wa_term * wp.max(0.0, angle_between(r, u) - theta) / theta


@wp.func
def efficiency(u: wp.vec3, fuel: float, free: float, p: GameParams):
    """R_efficiency of an applied control u before its weight: -(beta |u|^2 + fuel max(0, |u| - free)) in SI units;
    fuel is beta_fuel for a pursuer and 0 for the evader (the pursuers' fuel price, DESIGN.md "Rewards"), free the
    part of |u| the price spares (rewards.fuel_beyond_evader: the evader's |u| of the decision, or ``fuel_credit``;
    else 0)."""
    m = wp.length(u) * p.u_to_si
    if free > 0.0:
        return -(p.beta * m * m + fuel * wp.max(m - free, 0.0))
    return -(p.beta * m + fuel) * m


@wp.func
def fuel_credit(credit: wp.array2d(dtype=float), g: int, i: int, m_e: float, m: float):
    """What of pursuer i's |u| = m the price spares with rewards.fuel_match: game: the evader's |u| = m_e of this
    decision and what of its earlier ones the pursuer has not yet matched (credit[g, i], SI units, left for later).
    Over a game the pursuer then pays for at least its delta-v beyond the evader's, a correction that answers an
    evader's earlier burn being free."""
    c = credit[g, i] + m_e
    credit[g, i] = wp.max(c - m, 0.0)
    return c


@wp.func
def fuel_share(spent: float, m: float, cap: float):
    """The share of a pursuer's burn of m [m/s of delta-v] that rewards.fuel_cap prices: the part that falls below
    the cap of its delta-v in the game, spent [m/s] counting this burn. Beyond the cap fuel is free, so that no
    chase can cost a pursuer more than beta_fuel times the cap."""
    if m <= 0.0:
        return 1.0
    return wp.clamp((cap - (spent - m)) / m, 0.0, 1.0)


@wp.func
def failure_charge(forgone: wp.array2d(dtype=float), g: int, i: int, eff: float, cause: int, p: GameParams):
    """Pursuer i's charge for a game that ends without a capture (rewards.failure_charge, DESIGN.md "Rewards").

    forgone[g, i] carries the efficiency cost the pursuer did not incur (its largest, p.eff_max_p, less this
    decision's, -eff), compounded at 1 / gamma per decision; every end but a capture charges it whole. In discounted
    value a game lost then cost the pursuer its full authority at every decision it played, whatever it burned, so
    no chase's fuel can make giving up pay. Returns the charge of this decision (0 while the game goes on)."""
    f = forgone[g, i] * p.failure_interest + (p.eff_max_p + eff)
    forgone[g, i] = f
    if cause != NONE and cause != CAPTURE:
        return f
    return 0.0


@wp.func
def clip_norm(u: wp.vec3, u_max: float):
    """Scale u down to norm u_max if it is longer (the direction is kept), for any finite u.

    The norm is taken of u over its largest component, so that it cannot overflow to inf (which
    would make a huge finite u a zero one).
    """
    m = wp.length(u)
    if m > u_max:
        s = wp.max(wp.abs(u[0]), wp.max(wp.abs(u[1]), wp.abs(u[2])))
        w = u / s
        return w * (u_max / wp.length(w))
    return u


@wp.func
def shell_sample(u3: wp.vec3, r_min: float, r_max: float):
    """Map three uniforms in [0, 1) to a point uniform in the volume of the shell r_min <= |x| <= r_max."""
    cz = 2.0 * u3[0] - 1.0
    ph = 6.283185307179586 * u3[1]
    u = u3[2]
    r3 = r_min * r_min * r_min + u * (r_max * r_max * r_max - r_min * r_min * r_min)
    rad = wp.pow(r3, 1.0 / 3.0)
    sz = wp.sqrt(wp.max(0.0, 1.0 - cz * cz))
    return wp.vec3(rad * sz * wp.cos(ph), rad * sz * wp.sin(ph), rad * cz)


@wp.func
def nearest_obstacle(r: wp.vec3, obstacles: wp.array2d(dtype=wp.vec4), g: int, k_max: int):
    """Vector from r to the nearest obstacle surface point and the signed surface distance."""
    best = float(1.0e30)
    vec = wp.vec3(0.0)
    for k in range(k_max):
        ob = obstacles[g, k]
        c = wp.vec3(ob[0], ob[1], ob[2])
        dc = c - r
        dist = wp.length(dc)
        s = dist - ob[3]
        if ob[3] > 0.0 and s < best:
            best = s
            vec = wp.vec3(0.0)
            if dist > 0.0:
                vec = dc * (s / dist)
    if best > 1.0e29:
        best = 1.0e3
    return vec, best


@wp.func
def obstacle_term(r: wp.vec3, obstacles: wp.array2d(dtype=wp.vec4), g: int, p: GameParams):
    """The obstacle term of an agent at r: -c exp(-max(d, 0)/scale), d the nearest surface distance; 0 without
    obstacles."""
    r_obs = float(0.0)
    if p.num_obstacles > 0:
        vec, d = nearest_obstacle(r, obstacles, g, p.num_obstacles)
        r_obs = -p.obstacle_c * wp.exp(-wp.max(d, 0.0) / p.obstacle_scale)
    return r_obs


@wp.func
def separation_term(pos: wp.array2d(dtype=wp.vec3), g: int, i: int, p: GameParams):
    """Pursuer i's separation term: -c min(1, (R - d) / (R - d_safe_pp))^2 summed over the teammates at d < R
    (c = 0: none). It reaches -c at the safety distance, where the collision ends the game, and stays there (the
    fault rule's per-decision bound counts c per teammate)."""
    r_sep = float(0.0)
    if p.sep_c > 0.0:
        for j in range(p.num_pursuers):
            if j != i:
                d = wp.length(pos[g, i] - pos[g, j])
                if d < p.sep_range:
                    x = wp.min((p.sep_range - d) / (p.sep_range - p.d_safe_pp), 1.0)
                    r_sep = r_sep - p.sep_c * x * x
    return r_sep


@wp.func
def limit_closing(u: wp.vec3, v_rel: wp.vec3, toward: wp.vec3, gap: float, tau: float, a_brake: float, margin: float):
    """The safety filter's rule for one surface: the command u less what would leave the closing speed towards the
    surface (unit ``toward``, at ``gap``, approached at velocity ``v_rel``) above sqrt(2 a_brake (gap - margin)) after
    ``tau`` of u, the speed from which a_brake still stops ``margin`` short of it. Unchanged where that holds."""
    allowed = wp.sqrt(2.0 * a_brake * wp.max(gap - margin, 0.0))
    excess = wp.dot(v_rel + u * tau, toward) - allowed
    if excess > 0.0:
        return u - toward * (excess / tau)
    return u


@wp.func
def clearance_term(margin: float, p: GameParams):
    """A pursuer's clearance term at ``margin`` (``dyn.bounds_margin``) from the arena's faces: -c min(1, (R - m)
    / R)^2 for m < R, 0 beyond (c = 0: none); -c at the face, where leaving ends the game."""
    r_clr = float(0.0)
    if p.clr_c > 0.0 and margin < p.clr_range:
        x = wp.min((p.clr_range - margin) / p.clr_range, 1.0)
        r_clr = -p.clr_c * x * x
    return r_clr


@wp.func
def game_end(g: int, p: GameParams, cause: int, step_count: wp.array(dtype=wp.int32)):
    """3. Game end: the decision is counted (step_count[g] + 1); a game still running at the horizon
    t_f ends by TIMEOUT. Returns (cause, steps)."""
    steps = step_count[g] + 1
    step_count[g] = steps
    if cause == NONE and steps >= p.horizon_steps:
        return int(TIMEOUT), steps
    return cause, steps


@wp.func
def closest_approach(g: int, p: GameParams, L: float, th: float, axis: wp.vec3, pos: wp.array2d(dtype=wp.vec3)):
    """4a. The team's best terminal error (``terminal_error``, the failure branch of R_terminal, with the cone
    (L, th) about ``axis``) and the best pursuer's distance to the evader, from pos[g]: (best_err, best_dist)."""
    n = p.num_pursuers
    re = pos[g, n]
    best_err = float(1.0e30)
    best_dist = float(1.0e30)
    for i in range(n):
        r_tp = pos[g, i] - re
        best_err = wp.min(best_err, terminal_error(r_tp, axis, L, th, p))
        best_dist = wp.min(best_dist, wp.length(r_tp))
    return best_err, best_dist


@wp.func
def terminal_terms(p: GameParams, cause: int, pe_hit: int, best_err: float, steps: int):
    """4b. The weighted terminal terms (term_p, term_e) of the pursuers (each) and the evader; zero while the
    game goes on.

    The fault rule (docs/DESIGN.md): a capture pays the pursuers phi; a time-out the failure branch
    -psi min(err, err_max) (zero-sum for the evader). A side that ends the game by its own fault pays
    more than the worst that continuing could have cost it: the worst terminal value plus its largest
    per-decision loss for every decision left and one more; for the other side such an end is a
    time-out at this moment (no prize for the fault). Pursuers' faults: a collision (the extra
    pe_collision_penalty where a pursuer came within d_safe_pe of the evader, else crash_penalty) and
    a pursuer crash; the evader's: ramming (pe_hit, a fault of both sides), leaving the keep-in zone
    and an evader crash. With the capture charge a captured evader also pays that per-decision loss for
    every decision left (one fewer than a fault's), so being caught later never costs it more than
    being caught now; the evader's fault then costs only one decision's loss more than a capture, and
    evader_fault_penalty widens that margin, as crash_penalty does for the pursuers.
    """
    r_term = float(0.0)
    if cause == CAPTURE:
        r_term = p.phi
    elif cause != NONE:
        r_term = -p.psi * wp.min(best_err, p.err_max)
    left = float(p.horizon_steps - steps + 1)
    term_p = p.lam_term * r_term
    term_e = -p.mu_term * r_term
    if cause == CAPTURE:
        term_e = term_e - (left - 1.0) * p.capture_charge_e
    if cause == COLLISION or cause == P_CRASH:
        extra = p.crash_penalty
        if pe_hit != 0:  # a pursuer came within d_safe_pe of the evader
            extra = p.pe_collision_penalty
        term_p = -(p.lam_term * p.psi * p.err_max + left * p.fault_step_p) - extra
    if pe_hit != 0 or cause == KEEPIN or cause == E_CRASH:  # the evader's fault (ramming is both's)
        term_e = -(p.mu_term * p.phi + left * p.fault_step_e) - p.evader_fault_penalty
    return term_p, term_e
