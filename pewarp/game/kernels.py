"""Generic game kernels, built once per domain from its dynamics module.

The step kernel runs one thread per game through named stages (``build``): ``apply_actions``
(sanitize, scale, norm-clip, apply), ``propagate_to_first_end`` (the truth in substeps, the constraints
and the capture cone checked after every substep), ``game_end`` (the decision counted, the time-out),
``closest_approach``, ``terminal_terms`` (the fault rule) and ``reward_terms`` (every agent's terms and
reward), ``finish_game`` (the statistics, the final state and the in-place reset of finished games).
The observation kernel then writes the observations of both sides with one thread per (game, agent,
column), so that the stores of neighbouring threads coalesce. See ``pewarp/engine.py`` for the buffers.

Agent index convention: pursuers 0..n-1, evader n.

The codes the kernels write are ``pewarp.game.codes``; the functions no domain changes (cone, rewards, obstacles, the
decision count, closest approach, the fault rule) are ``pewarp.game.terms``. What stays here are the stages that call
the domain's functions: closures over its module in ``build``, one step's body, kept together (about 500 lines).
"""

import functools
from typing import Any

import warp as wp

from pewarp.game.codes import (  # noqa: F401  (the codes, read as pewarp.game.kernels.NAME too)
    CAPTURE, CAUSES, COLLISION, E_CRASH, KEEPIN, NONE, NUM_STATS, NUM_TERMS, P_CRASH, R_CLR, R_EFF, R_OBS, R_PRED,
    R_SEP, R_TERM, ST_BAD_ACTIONS, ST_CAPTURE_TIME, ST_DV_E, ST_DV_P, ST_DV_P_CAPTURED, ST_FINAL_DIST, ST_GAMES,
    ST_STEPS, TERMS, TIMEOUT)
from pewarp.game import layout as L
from pewarp.game.params import GameParams
from pewarp.game.terms import (  # noqa: F401  (the game's own functions, read as pewarp.game.kernels.NAME too)
    angle_between, clip_norm, closest_approach, cone_captured, efficiency, failure_charge, fuel_credit, fuel_share, game_end, in_cone, limit_closing, nearest_obstacle,
    obstacle_term, separation_term, clearance_term, shaped_reward, shell_sample, terminal_error, terminal_terms)


DIST_CLIP = wp.constant(L.OBSTACLE_DIST_CLIP)  # the layout's scale and clip, as kernel constants
TP_DECISIONS = wp.constant(L.TP_SCALE_DECISIONS)

OBS_ORDER = ("rel_pos", "rel_vel", "keepin_offset", "evader_vel", "time_left", "cone_L", "cone_theta", "cone_axis",
             "own_offset", "obstacle_vec", "obstacle_dist", "evader_pos", "prediction_horizon")
"""The order in which ``obs_value`` writes the layout's blocks; their widths and offsets are the layout's own."""
if tuple(b.key for b in L.TABLE) != OBS_ORDER:
    raise ImportError("pewarp.game.layout.TABLE and obs_value's block order (kernels.OBS_ORDER) disagree")
SLOT = wp.constant(L.for_sizes(1).slot_width)  # obs_value's column offsets, from the layout table
SLOT_VEL = wp.constant(L.slot_offset("rel_vel"))
AT_KEEPIN = wp.constant(L.shared_offset("keepin_offset"))
AT_EVADER_VEL = wp.constant(L.shared_offset("evader_vel"))
AT_TIME_LEFT = wp.constant(L.shared_offset("time_left"))
AT_CONE_L = wp.constant(L.shared_offset("cone_L"))
AT_CONE_THETA = wp.constant(L.shared_offset("cone_theta"))
AT_CONE_AXIS = wp.constant(L.shared_offset("cone_axis"))
AT_SHARED_END = wp.constant(L.shared_offset("end"))


@wp.kernel(enable_backward=False)
def curriculum_kernel(sched: wp.array(dtype=float), episodes: wp.array(dtype=wp.int64), cur: wp.array(dtype=float)):
    """Linear curriculum over games ended across the batch: sched = [on, N, L0, L1, th0, th1, tp0, tp1, f0, f1]
    (f: the obstacles' radius fraction)."""
    if sched[0] > 0.5:
        prog = wp.min(1.0, float(episodes[0]) / sched[1])
        cur[0] = sched[2] + (sched[3] - sched[2]) * prog
        cur[1] = sched[4] + (sched[5] - sched[4]) * prog
        cur[2] = sched[6] + (sched[7] - sched[6]) * prog
        cur[3] = sched[8] + (sched[9] - sched[8]) * prog


def obs_dims(num_pursuers: int, num_obstacles: int, bounded: bool = False) -> tuple[int, int, int]:
    """(policy, critic extra, total critic) observation sizes, the same for both sides: the widths of the table
    ``pewarp.game.layout`` (whose columns ``obs_value`` writes). ``bounded``: the domain's ``BOUNDED`` (every
    agent is confined to the arena, so each row also observes its own offset in it)."""
    return L.for_sizes(num_pursuers, num_obstacles, bounded).dims


def obs_dims_of(cfg: dict) -> tuple[int, int, int]:
    """``obs_dims`` of a task config."""
    return L.for_config(cfg).dims


@wp.func
def no_face(r: wp.vec3, k: int, p: Any):
    """A domain without an arena has no faces (its NUM_FACES is 0, so this is never reached)."""
    return wp.vec3(0.0), float(1.0e30)


@functools.cache
def build(dyn):
    """Build the reset and step kernels of a domain from its dynamics module ``dyn``."""
    module = wp.get_module(f"pewarp_game_{dyn.NAME}")
    DomainParams = dyn.Params  # the domain's own parameters, beside the game's
    NUM_FACES = wp.constant(getattr(dyn, "NUM_FACES", 0))  # the arena's faces (dyn.face), for the safety filter
    face = getattr(dyn, "face", no_face)

    @wp.func
    def init_game(
        g: int,
        p: GameParams,
        dom: DomainParams,
        rng: wp.array(dtype=wp.uint32),
        init_center: wp.array(dtype=wp.vec3),
        pos: wp.array2d(dtype=wp.vec3),
        vel: wp.array2d(dtype=wp.vec3),
        ref_pos: wp.array(dtype=wp.vec3),
        ref_vel: wp.array(dtype=wp.vec3),
        obstacles: wp.array2d(dtype=wp.vec4),
        step_count: wp.array(dtype=wp.int32),
        effort: wp.array2d(dtype=float),
        forgone: wp.array2d(dtype=float),
        credit: wp.array2d(dtype=float),
        cur: wp.array(dtype=float),
    ):
        state = rng[g]
        n = p.num_pursuers
        re = init_center[n] + shell_sample(wp.vec3(wp.randf(state), wp.randf(state), wp.randf(state)), p.init_shell_min_e, p.init_shell_max_e)
        pos[g, n] = re
        vel[g, n] = dyn.initial_velocity(re, dom)
        ref_pos[g] = re
        ref_vel[g] = vel[g, n]
        effort[g, n] = 0.0
        forgone[g, n] = 0.0
        credit[g, n] = 0.0
        for i in range(n):
            c = init_center[i]
            if p.init_relative_p != 0:
                c = c + re
            # redraw (a bounded number of times) a start that would violate a safety distance at once
            ri = c
            for attempt in range(16):
                ri = c + shell_sample(wp.vec3(wp.randf(state), wp.randf(state), wp.randf(state)), p.init_shell_min_p, p.init_shell_max_p)
                clear = wp.length(ri - re) >= p.d_safe_pe
                for j in range(i):
                    if wp.length(ri - pos[g, j]) < p.d_safe_pp:
                        clear = False
                if clear:
                    break
            pos[g, i] = ri
            vel[g, i] = dyn.initial_velocity(ri, dom)
            effort[g, i] = 0.0
            forgone[g, i] = 0.0
            credit[g, i] = 0.0
        for k in range(p.num_obstacles):
            placed = int(0)
            for attempt in range(64):
                if placed == 0:
                    lo = p.obstacle_lo
                    hi = p.obstacle_hi
                    c = wp.vec3(
                        lo[0] + (hi[0] - lo[0]) * wp.randf(state),
                        lo[1] + (hi[1] - lo[1]) * wp.randf(state),
                        lo[2] + (hi[2] - lo[2]) * wp.randf(state),
                    )
                    rad = (p.obstacle_r_min + (p.obstacle_r_max - p.obstacle_r_min) * wp.randf(state)) * cur[3]
                    ok = int(1)
                    for a in range(n + 1):
                        if wp.length(pos[g, a] - c) < rad + p.obstacle_clearance:
                            ok = 0
                    for j in range(k):
                        oj = obstacles[g, j]
                        if wp.length(wp.vec3(oj[0], oj[1], oj[2]) - c) < rad + oj[3]:
                            ok = 0
                    if ok == 1:
                        obstacles[g, k] = wp.vec4(c[0], c[1], c[2], rad)
                        placed = 1
            if placed == 0:
                obstacles[g, k] = wp.vec4(0.0, 0.0, 0.0, 0.0)  # radius 0: no obstacle
        step_count[g] = 0
        rng[g] = state

    @wp.func
    def obs_value(
        g: int,
        r: int,
        c: int,
        p: GameParams,
        dom: DomainParams,
        cur: wp.array(dtype=float),
        pos: wp.array2d(dtype=wp.vec3),
        vel: wp.array2d(dtype=wp.vec3),
        ref_pos: wp.array(dtype=wp.vec3),
        obstacles: wp.array2d(dtype=wp.vec4),
        step_count: wp.array(dtype=wp.int32),
        dp: int,
    ):
        """Column c of the critic row of agent r of game g (the policy row is its first dp columns), in the order and
        scales of ``pewarp.game.layout.TABLE`` (its names, units and meanings there). A pursuer row sees its own slot
        first and its mates in cyclic order, the evader row the pursuers in index order; a bounded domain's rows
        (``p.own_offset``) carry the agent's own arena offset, a task with obstacles the nearest surface."""
        n = p.num_pursuers
        base = SLOT * n
        re = pos[g, n]
        ve = vel[g, n]
        if c < base:
            k = c // SLOT
            q = c - SLOT * k
            j = k
            if r < n:
                j = (r + k) % n
            if q < SLOT_VEL:
                return (pos[g, j][q] - re[q]) / p.pos_scale
            return (vel[g, j][q - SLOT_VEL] - ve[q - SLOT_VEL]) / p.vel_scale
        t = c - base
        if t < AT_EVADER_VEL:
            return dyn.keepin_offset(re, ref_pos[g], dom)[t - AT_KEEPIN]
        if t < AT_TIME_LEFT:
            return ve[t - AT_EVADER_VEL] / p.vel_scale
        if t < AT_CONE_L:
            return float(p.horizon_steps - step_count[g]) / float(p.horizon_steps)
        if t < AT_CONE_THETA:
            return cur[0] / p.pos_scale
        if t < AT_CONE_AXIS:
            return cur[1]
        if t < AT_SHARED_END:
            return dyn.cone_axis(ve, dom)[t - AT_CONE_AXIS]
        t = t - AT_SHARED_END
        if p.own_offset != 0 and c < dp:
            if t < 3:
                return dyn.keepin_offset(pos[g, r], ref_pos[g], dom)[t]
            t = t - 3
        if c < dp:  # obstacle columns
            vec, d = nearest_obstacle(pos[g, r], obstacles, g, p.num_obstacles)
            if t < 3:
                return vec[t] / p.pos_scale
            return wp.min(d / p.pos_scale, DIST_CLIP)
        e = c - dp
        if e < 3:
            return re[e] / p.pos_scale
        return cur[2] / (TP_DECISIONS * p.decision_dt)

    @wp.kernel(enable_backward=False, module=module)
    def reset_kernel(
        p: GameParams,
        dom: DomainParams,
        seed: int,
        init_center: wp.array(dtype=wp.vec3),
        rng: wp.array(dtype=wp.uint32),
        pos: wp.array2d(dtype=wp.vec3),
        vel: wp.array2d(dtype=wp.vec3),
        ref_pos: wp.array(dtype=wp.vec3),
        ref_vel: wp.array(dtype=wp.vec3),
        obstacles: wp.array2d(dtype=wp.vec4),
        step_count: wp.array(dtype=wp.int32),
        effort: wp.array2d(dtype=float),
        forgone: wp.array2d(dtype=float),
        credit: wp.array2d(dtype=float),
        cur: wp.array(dtype=float),
    ):
        g = wp.tid()
        rng[g] = wp.rand_init(seed, g)
        init_game(g, p, dom, rng, init_center, pos, vel, ref_pos, ref_vel, obstacles, step_count, effort, forgone, credit, cur)

    @wp.kernel(enable_backward=False, module=module)
    def observe_kernel(
        p: GameParams,
        dom: DomainParams,
        cur: wp.array(dtype=float),
        pos: wp.array2d(dtype=wp.vec3),
        vel: wp.array2d(dtype=wp.vec3),
        ref_pos: wp.array(dtype=wp.vec3),
        obstacles: wp.array2d(dtype=wp.vec4),
        step_count: wp.array(dtype=wp.int32),
        obs_p: wp.array2d(dtype=float),
        obs_e: wp.array2d(dtype=float),
        critic_p: wp.array2d(dtype=float),
        critic_e: wp.array2d(dtype=float),
    ):
        """One thread per (game, agent, critic column): neighbouring threads write neighbouring columns."""
        g, r, c = wp.tid()
        n = p.num_pursuers
        dp = obs_p.shape[1]
        v = obs_value(g, r, c, p, dom, cur, pos, vel, ref_pos, obstacles, step_count, dp)
        if r < n:
            critic_p[g * n + r, c] = v
            if c < dp:
                obs_p[g * n + r, c] = v
        else:
            critic_e[g, c] = v
            if c < dp:
                obs_e[g, c] = v

    # ------------------------------------------------------------------ the step's stages
    # One thread per game runs them in this order (step_kernel): apply_actions, propagate_to_first_end,
    # game_end, closest_approach, terminal_terms, reward_terms, finish_game. The observations of the
    # current game (the first of the new game where one just ended) are then written by observe_kernel,
    # launched right after the step kernel. Every stage reads and writes only game g's rows, apart from the
    # batch's counters stats and episodes (atomic adds).

    @wp.func
    def safety_filter(
        g: int,
        a: int,
        u: wp.vec3,
        p: GameParams,
        dom: DomainParams,
        pos: wp.array2d(dtype=wp.vec3),
        vel: wp.array2d(dtype=wp.vec3),
        obstacles: wp.array2d(dtype=wp.vec4),
    ):
        """1a. Pursuer a's command u [control units] made safe (game.safety_filter): ``limit_closing`` against the
        evader's, then every teammate's safety sphere (their velocity held over the decision; of the evader's only its
        motion away where ``safety_evader_motion`` is receding), every obstacle, then the
        arena's faces (``dyn.face``, the ground last, so that it has the last word), braking at
        ``safety_brake_frac`` of the authority to stop ``safety_margin`` short; a changed command norm-clipped again."""
        n = p.num_pursuers
        u0 = u
        r = pos[g, a]
        v = vel[g, a]
        tau = p.decision_dt
        a_brake = p.safety_brake_frac * p.u_max_p
        m = p.safety_margin
        for jj in range(n + 1):
            j = (jj + n) % (n + 1)  # the evader's sphere first: a later surface (a teammate, an obstacle, a face) has
            if j != a:  # the last word, for touching the evader is both sides' fault, the others the pursuers' alone
                d_safe = p.d_safe_pp
                if j == n:
                    d_safe = p.d_safe_pe
                dr = pos[g, j] - r
                dist = wp.length(dr)
                if dist > 0.0:
                    toward = dr / dist
                    vj = vel[g, j]
                    if j == n and p.safety_receding != 0:  # only the evader's motion away is credited
                        vj = toward * wp.max(wp.dot(vj, toward), 0.0)
                    u = limit_closing(u, v - vj, toward, dist - d_safe, tau, a_brake, m)
        for k in range(p.num_obstacles):
            ob = obstacles[g, k]
            dc = wp.vec3(ob[0], ob[1], ob[2]) - r
            dist = wp.length(dc)
            if ob[3] > 0.0 and dist > 0.0:
                u = limit_closing(u, v, dc / dist, dist - ob[3], tau, a_brake, m)
        for k in range(NUM_FACES):
            toward, gap = face(r, k, dom)
            u = limit_closing(u, v, toward, gap, tau, a_brake, m)
        if u[0] == u0[0] and u[1] == u0[1] and u[2] == u0[2]:
            return u  # untouched (a command at the authority is not rescaled by rounding)
        return clip_norm(u, p.u_max_p)

    @wp.func
    def apply_actions(
        g: int,
        p: GameParams,
        dom: DomainParams,
        actions: wp.array2d(dtype=wp.vec3),
        rng: wp.array(dtype=wp.uint32),
        pos: wp.array2d(dtype=wp.vec3),
        vel: wp.array2d(dtype=wp.vec3),
        obstacles: wp.array2d(dtype=wp.vec4),
        effort: wp.array2d(dtype=float),
        control: wp.array2d(dtype=wp.vec3),
        perturb: wp.array2d(dtype=wp.vec3),
        stats: wp.array(dtype=wp.float64),
    ):
        """1. Actions: sanitize, scale, clip the norm, the pursuers' safety filter where it is on (``safety_filter``),
        apply (impulse) or hold (acceleration).

        Reads actions[g] (and pos[g], vel[g], obstacles[g] for the filter). Writes control[g] (the applied control, read again by the propagation and the
        efficiency term), vel[g] (``dyn.begin_decision``), effort[g] (plus this decision's delta-v [m/s]),
        perturb[g] (the disturbance of this decision: sigma_a N(0, 1) per axis, zero without one) and
        rng[g]; counts the non-finite actions (applied as zero) in stats[ST_BAD_ACTIONS].
        """
        n = p.num_pursuers
        state = rng[g]
        for a in range(n + 1):
            u = actions[g, a]
            if not (wp.isfinite(u[0]) and wp.isfinite(u[1]) and wp.isfinite(u[2])):
                u = wp.vec3(0.0)
                wp.atomic_add(stats, ST_BAD_ACTIONS, wp.float64(1.0))
            u_max = p.u_max_p
            if a == n:
                u_max = p.u_max_e
            u = clip_norm(u, 1.0) * u_max  # = clip_norm(u * u_max, u_max), without overflow
            if a < n and p.safety_on != 0:
                u = safety_filter(g, a, u, p, dom, pos, vel, obstacles)
            control[g, a] = u
            vel[g, a] = dyn.begin_decision(vel[g, a], u, dom)
            effort[g, a] = effort[g, a] + wp.length(u) * p.u_to_dv_mps  # delta-v [m/s] of this decision
            w = wp.vec3(0.0)
            if p.sigma_a > 0.0:
                w = p.sigma_a * wp.vec3(wp.randn(state), wp.randn(state), wp.randn(state))
            perturb[g, a] = w
        rng[g] = state

    @wp.func
    def constraint_violation(
        g: int,
        p: GameParams,
        dom: DomainParams,
        pos: wp.array2d(dtype=wp.vec3),
        ref_pos: wp.array(dtype=wp.vec3),
        obstacles: wp.array2d(dtype=wp.vec4),
    ):
        """The constraint that game g's state breaks, if any: (cause, pe_hit), cause NONE for none.

        Reads pos[g], ref_pos[g], obstacles[g]. Per pursuer in index order: a safety distance to the evader
        (pe_hit = 1: a loss for both sides) or to a later pursuer gives COLLISION, which also replaces a
        P_CRASH of an earlier pursuer; else leaving the arena or touching an obstacle gives P_CRASH. Then,
        where nothing was found: the evader touching the ground (E_CRASH), an obstacle (E_CRASH), leaving
        its keep-in zone (KEEPIN).
        """
        n = p.num_pursuers
        cause = int(NONE)
        pe_hit = int(0)
        re = pos[g, n]
        for i in range(n):
            ri = pos[g, i]
            if wp.length(ri - re) < p.d_safe_pe:
                cause = COLLISION
                pe_hit = 1
            for j in range(i + 1, n):
                if wp.length(ri - pos[g, j]) < p.d_safe_pp:
                    cause = COLLISION
            if cause == NONE and dyn.out_of_bounds(ri, dom):
                cause = P_CRASH
            if cause == NONE and p.num_obstacles > 0:
                vec, d = nearest_obstacle(ri, obstacles, g, p.num_obstacles)
                if d <= 0.0:
                    cause = P_CRASH
        if cause == NONE and dyn.hits_ground(re, dom):
            cause = E_CRASH
        if cause == NONE and p.num_obstacles > 0:
            vec, d = nearest_obstacle(re, obstacles, g, p.num_obstacles)
            if d <= 0.0:
                cause = E_CRASH
        if cause == NONE and dyn.keepin_violated(dyn.keepin_offset(re, ref_pos[g], dom)):
            cause = KEEPIN
        return cause, pe_hit

    @wp.func
    def propagate_to_first_end(
        g: int,
        p: GameParams,
        dom: DomainParams,
        L: float,
        th: float,
        pos: wp.array2d(dtype=wp.vec3),
        vel: wp.array2d(dtype=wp.vec3),
        ref_pos: wp.array(dtype=wp.vec3),
        ref_vel: wp.array(dtype=wp.vec3),
        control: wp.array2d(dtype=wp.vec3),
        perturb: wp.array2d(dtype=wp.vec3),
        obstacles: wp.array2d(dtype=wp.vec4),
    ):
        """2. Truth propagation in p.substeps substeps, up to the first that ends the game.

        Reads control[g], perturb[g], obstacles[g]; advances pos[g], vel[g] and the evader's unforced
        reference ref_pos[g], ref_vel[g] (``dyn.substep``). After every substep the constraints
        (``constraint_violation``), then the capture cone (L, th as ``dyn.cone_half_angle`` widens it): a fast
        pursuer may cross the cone's shell between two decisions, and a violation in the same substep takes
        precedence. Returns
        (cause, pe_hit): NONE if the game goes on.
        """
        n = p.num_pursuers
        h = p.decision_dt / float(p.substeps)
        zero = wp.vec3(0.0)
        for s in range(p.substeps):
            for a in range(n + 1):
                r1, v1 = dyn.substep(pos[g, a], vel[g, a], control[g, a], perturb[g, a], h, int(a == n), dom)
                pos[g, a] = r1
                vel[g, a] = v1
            r1, v1 = dyn.substep(ref_pos[g], ref_vel[g], zero, zero, h, 1, dom)
            ref_pos[g] = r1
            ref_vel[g] = v1
            cause, pe_hit = constraint_violation(g, p, dom, pos, ref_pos, obstacles)
            ve = vel[g, n]
            if cause == NONE and cone_captured(pos, g, n, L, dyn.cone_half_angle(ve, th, dom), p, dyn.cone_axis(ve, dom)):
                cause = CAPTURE
            if cause != NONE:
                return cause, pe_hit
        return int(NONE), int(0)

    @wp.func
    def reward_terms(
        g: int,
        p: GameParams,
        dom: DomainParams,
        L: float,
        th: float,
        tp: float,
        axis: wp.vec3,
        cause: int,
        term_p: float,
        term_e: float,
        pos: wp.array2d(dtype=wp.vec3),
        vel: wp.array2d(dtype=wp.vec3),
        control: wp.array2d(dtype=wp.vec3),
        obstacles: wp.array2d(dtype=wp.vec4),
        effort: wp.array2d(dtype=float),
        forgone: wp.array2d(dtype=float),
        credit: wp.array2d(dtype=float),
        terms: wp.array3d(dtype=float),
        rew_p: wp.array(dtype=float),
        rew_e: wp.array(dtype=float),
    ):
        """4c. Every agent's weighted reward terms and their sum, its reward.

        Reads pos[g], vel[g], control[g] (this decision's applied control), obstacles[g], effort[g] (``fuel_share``); updates forgone[g]
        (``failure_charge``: a game that ends without a capture charges it to each pursuer's R_EFF) and credit[g]
        (``fuel_credit``). Writes terms[g]
        (R_PRED, R_TERM, R_EFF, R_OBS, R_SEP, R_CLR), rew_p[g*n .. g*n+n-1] and rew_e[g]. Prediction: each pursuer's
        shaped reward of its relative position predicted over t_p (``dyn.predict``) against the cone
        (L, th) about ``axis``; the evader pays the best of them. Terminal: term_p for every pursuer, term_e
        for the evader. Efficiency and obstacle: each agent's own; separation and clearance: each pursuer's,
        from its teammates and from the arena's faces.
        """
        n = p.num_pursuers
        re = pos[g, n]
        ve = vel[g, n]
        best_pred = float(0.0)
        free_e = float(0.0)  # what of a pursuer's |u| the fuel price spares (rewards.fuel_beyond_evader)
        if p.fuel_beyond_e != 0:
            free_e = wp.length(control[g, n]) * p.u_to_si
        for i in range(n):
            rp = shaped_reward(dyn.predict(pos[g, i] - re, vel[g, i] - ve, tp, dom), axis, L, th, p)
            best_pred = wp.max(best_pred, rp)
            pred = p.lam_pred * rp
            u_norm = wp.length(control[g, i])
            free = free_e
            if p.fuel_beyond_e == 2:
                free = fuel_credit(credit, g, i, free_e, u_norm * p.u_to_si)
            fuel = p.beta_fuel
            if p.fuel_cap > 0.0:
                fuel = fuel * fuel_share(effort[g, i], u_norm * p.u_to_dv_mps, p.fuel_cap)
            eff = p.lam_eff * efficiency(control[g, i], fuel, free, p)
            if p.failure_interest > 0.0:
                eff = eff - failure_charge(forgone, g, i, eff, cause, p)
            r_obs = obstacle_term(pos[g, i], obstacles, g, p)
            r_sep = separation_term(pos, g, i, p)
            r_clr = clearance_term(dyn.bounds_margin(pos[g, i], dom), p)
            terms[g, i, R_PRED] = pred
            terms[g, i, R_TERM] = term_p
            terms[g, i, R_EFF] = eff
            terms[g, i, R_OBS] = r_obs
            terms[g, i, R_SEP] = r_sep
            terms[g, i, R_CLR] = r_clr
            rew_p[g * n + i] = pred + term_p + eff + r_obs + r_sep + r_clr
        pred = -p.mu_pred * best_pred
        eff = p.mu_eff * efficiency(control[g, n], 0.0, 0.0, p)
        r_obs = obstacle_term(re, obstacles, g, p)
        terms[g, n, R_PRED] = pred
        terms[g, n, R_TERM] = term_e
        terms[g, n, R_EFF] = eff
        terms[g, n, R_OBS] = r_obs
        terms[g, n, R_SEP] = 0.0
        terms[g, n, R_CLR] = 0.0
        rew_e[g] = pred + term_e + eff + r_obs

    @wp.func
    def finish_game(
        g: int,
        p: GameParams,
        dom: DomainParams,
        cause: int,
        pe_hit: int,
        steps: int,
        best_dist: float,
        init_center: wp.array(dtype=wp.vec3),
        cur: wp.array(dtype=float),
        rng: wp.array(dtype=wp.uint32),
        pos: wp.array2d(dtype=wp.vec3),
        vel: wp.array2d(dtype=wp.vec3),
        ref_pos: wp.array(dtype=wp.vec3),
        ref_vel: wp.array(dtype=wp.vec3),
        obstacles: wp.array2d(dtype=wp.vec4),
        step_count: wp.array(dtype=wp.int32),
        effort: wp.array2d(dtype=float),
        forgone: wp.array2d(dtype=float),
        credit: wp.array2d(dtype=float),
        done: wp.array(dtype=wp.int32),
        cause_out: wp.array(dtype=wp.int32),
        hit_out: wp.array(dtype=wp.int32),
        final_pos: wp.array2d(dtype=wp.vec3),
        final_vel: wp.array2d(dtype=wp.vec3),
        final_ref: wp.array(dtype=wp.vec3),
        stats: wp.array(dtype=wp.float64),
        episodes: wp.array(dtype=wp.int64),
    ):
        """5. Writes cause_out[g], hit_out[g] (1: a pursuer came within d_safe_pe of the evader, both at fault) and
        done[g]. Where the game ended: its last state to final_pos[g], final_vel[g], final_ref[g] (the evader's
        unforced reference point then);
        the statistics (stats: games, the cause's counter, delta-v from effort[g], length, the best final
        distance, capture time) and episodes[0] (the games ended, read by the curriculum); then the in-place
        reset with a fresh initial state (``init_game``: rng, pos, vel, ref_pos, ref_vel, obstacles,
        step_count, effort, forgone, credit)."""
        n = p.num_pursuers
        cause_out[g] = cause
        hit_out[g] = pe_hit
        if cause == NONE:
            done[g] = 0
            return
        done[g] = 1
        dv_p = float(0.0)
        for a in range(n + 1):
            final_pos[g, a] = pos[g, a]
            final_vel[g, a] = vel[g, a]
            if a < n:
                dv_p = dv_p + effort[g, a]
        final_ref[g] = ref_pos[g]
        wp.atomic_add(stats, ST_GAMES, wp.float64(1.0))
        wp.atomic_add(stats, cause, wp.float64(1.0))
        wp.atomic_add(stats, ST_DV_P, wp.float64(dv_p))
        wp.atomic_add(stats, ST_DV_E, wp.float64(effort[g, n]))
        wp.atomic_add(stats, ST_STEPS, wp.float64(float(steps)))
        wp.atomic_add(stats, ST_FINAL_DIST, wp.float64(best_dist))
        if cause == CAPTURE:
            wp.atomic_add(stats, ST_CAPTURE_TIME, wp.float64(float(steps) * p.decision_dt))
            wp.atomic_add(stats, ST_DV_P_CAPTURED, wp.float64(dv_p))
        wp.atomic_add(episodes, 0, wp.int64(1))
        init_game(g, p, dom, rng, init_center, pos, vel, ref_pos, ref_vel, obstacles, step_count, effort, forgone, credit, cur)

    @wp.kernel(enable_backward=False, module=module)
    def step_kernel(
        p: GameParams,
        dom: DomainParams,
        init_center: wp.array(dtype=wp.vec3),
        cur: wp.array(dtype=float),
        actions: wp.array2d(dtype=wp.vec3),
        rng: wp.array(dtype=wp.uint32),
        pos: wp.array2d(dtype=wp.vec3),
        vel: wp.array2d(dtype=wp.vec3),
        ref_pos: wp.array(dtype=wp.vec3),
        ref_vel: wp.array(dtype=wp.vec3),
        obstacles: wp.array2d(dtype=wp.vec4),
        step_count: wp.array(dtype=wp.int32),
        effort: wp.array2d(dtype=float),
        forgone: wp.array2d(dtype=float),
        credit: wp.array2d(dtype=float),
        control: wp.array2d(dtype=wp.vec3),
        perturb: wp.array2d(dtype=wp.vec3),
        # outputs
        rew_p: wp.array(dtype=float),
        rew_e: wp.array(dtype=float),
        terms: wp.array3d(dtype=float),
        done: wp.array(dtype=wp.int32),
        cause_out: wp.array(dtype=wp.int32),
        hit_out: wp.array(dtype=wp.int32),
        final_pos: wp.array2d(dtype=wp.vec3),
        final_vel: wp.array2d(dtype=wp.vec3),
        final_ref: wp.array(dtype=wp.vec3),
        stats: wp.array(dtype=wp.float64),
        episodes: wp.array(dtype=wp.int64),
    ):
        """One decision of game g: the stages above in order (cur = the curriculum's L, theta, t_p)."""
        g = wp.tid()
        L = cur[0]
        th = cur[1]
        tp = cur[2]
        apply_actions(g, p, dom, actions, rng, pos, vel, obstacles, effort, control, perturb, stats)
        cause, pe_hit = propagate_to_first_end(g, p, dom, L, th, pos, vel, ref_pos, ref_vel, control, perturb, obstacles)
        cause, steps = game_end(g, p, cause, step_count)
        ve = vel[g, p.num_pursuers]  # the cone of the evader's velocity at the end of the decision
        axis = dyn.cone_axis(ve, dom)
        th_e = dyn.cone_half_angle(ve, th, dom)
        best_err, best_dist = closest_approach(g, p, L, th_e, axis, pos)
        term_p, term_e = terminal_terms(p, cause, pe_hit, best_err, steps)
        reward_terms(g, p, dom, L, th_e, tp, axis, cause, term_p, term_e, pos, vel, control, obstacles, effort, forgone,
                     credit, terms, rew_p, rew_e)
        finish_game(g, p, dom, cause, pe_hit, steps, best_dist, init_center, cur, rng, pos, vel, ref_pos, ref_vel, obstacles,
                    step_count, effort, forgone, credit, done, cause_out, hit_out, final_pos, final_vel, final_ref, stats, episodes)

    class Kernels:
        reset = reset_kernel
        step = step_kernel
        observe = observe_kernel

    return Kernels
