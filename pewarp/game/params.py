"""The game's parameters of one batched game, as a Warp struct shared by every domain; a domain's own
parameters (its physics, its arena or orbit) are its dynamics module's ``Params``, filled by its ``make_params``.

Distances and times are in the domain's kernel units (orbit: km, s; drone: m, s); angles in
radians. Values that change during training (the curriculum's L, theta, t_p) are not here: they
live in a device array read by the step, so that they change without recompiling or recapturing.
"""

from __future__ import annotations


import warp as wp

from pewarp.game.spec import GameSpec, fuel_spared

MAX_AGENTS = 8
"""Upper bound on pursuers + evader per game (the kernels keep one thread per game over its agents)."""


@wp.struct
class GameParams:
    num_pursuers: wp.int32
    horizon_steps: wp.int32
    substeps: wp.int32
    decision_dt: float  # decision interval T_d [s]
    u_max_p: float  # pursuers' control limit (orbit: delta-v [km/s]; drone: acceleration [m/s^2])
    u_max_e: float  # evader's control limit
    u_to_si: float  # factor from kernel control units to m/s (orbit) or m/s^2 (drone), for R_eff
    u_to_dv_mps: float  # delta-v [m/s] of one decision per kernel control unit (``delta_v_mps_per_control``)
    sigma_a: float  # std of the Gaussian perturbation acceleration per axis [kernel units / s^2]
    # game rules
    capture_all: wp.int32  # 0: any pursuer inside captures; 1: all pursuers must be inside
    d_safe_pp: float
    d_safe_pe: float
    safety_on: wp.int32  # 1: the pursuers' commands pass the safety filter (game.safety_filter)
    safety_brake_frac: float
    safety_margin: float  # [kernel distance units]
    safety_receding: wp.int32  # 1: the filter credits only the evader's motion away from the pursuer
    # rewards (Table 3)
    lam_pred: float
    lam_term: float
    lam_eff: float
    mu_pred: float
    mu_term: float
    mu_eff: float
    wd_pred: float
    wa_pred: float
    k_L: float
    k_theta: float
    wd_term: float
    wa_term: float
    phi: float
    psi: float
    beta: float
    beta_fuel: float  # the pursuers' linear fuel price in R_efficiency (terms.efficiency)
    fuel_beyond_e: wp.int32  # what the price spares of a pursuer's |u| (spec.fuel_spared): 0 nothing, 1 the evader's
                             # |u| of the decision, 2 that and the evader's earlier burns not yet matched
    fuel_cap: float  # [m/s of delta-v] the price charges a pursuer's first fuel_cap of a game (terms.fuel_share); 0: all
    crash_penalty: float  # extra terminal penalty for the pursuers when they collide with each other or crash
    pe_collision_penalty: float  # the same when a pursuer violates d_safe_pe
    err_max: float  # the failure branch's error is clipped here: -psi min(err, err_max)
    fault_step_p: float  # largest loss one decision can cost a pursuer (fault_step_losses)
    fault_step_e: float  # largest loss one decision can cost the evader
    capture_charge_e: float  # what a captured evader pays per decision left (fault_step_e, or 0 when off)
    eff_max_p: float  # a pursuer's largest weighted efficiency loss per decision (at full authority)
    failure_interest: float  # 1 / gamma: the compounding of terms.failure_charge's forgone cost (0: the rule is off)
    evader_fault_penalty: float  # extra terminal penalty of an evader at fault
    obstacle_c: float  # R_obstacle = -c exp(-d_obs / obstacle_scale)
    obstacle_scale: float
    sep_c: float  # R_separation's weight and range (terms.separation_term)
    sep_range: float
    clr_c: float  # R_clearance's weight and range (terms.clearance_term)
    clr_range: float
    own_offset: wp.int32  # 1: every observation row carries its agent's own keep-in offset (dyn.BOUNDED)
    # observation scales
    pos_scale: float
    vel_scale: float
    # obstacles
    num_obstacles: wp.int32
    obstacle_r_min: float
    obstacle_r_max: float
    obstacle_lo: wp.vec3  # obstacle centres are drawn uniformly in this box
    obstacle_hi: wp.vec3
    obstacle_clearance: float  # minimum gap between an obstacle surface and any start position
    # initial states
    init_shell_min_p: float
    init_shell_max_p: float
    init_shell_min_e: float
    init_shell_max_e: float
    init_relative_p: wp.int32  # 1: pursuers' nominal positions are offsets from the evader's start


def params_from_config(cfg: dict, dyn) -> GameParams:
    """Fill a GameParams from a validated task config: the derived quantities from its ``GameSpec`` (kernel units),
    the rest as configured. ``dyn``: the domain's Warp-function module (its ``BOUNDED``)."""
    g, r, ob, init = (cfg[k] for k in ("game", "rewards", "obstacles", "init"))
    spec = GameSpec.from_config(cfg)
    p = GameParams()
    p.num_pursuers = spec.num_pursuers
    p.decision_dt = spec.decision_dt
    p.horizon_steps = spec.horizon_steps
    p.substeps = spec.substeps
    p.u_max_p = spec.u_max_p
    p.u_max_e = spec.u_max_e
    p.u_to_si = spec.u_to_si
    p.u_to_dv_mps = spec.u_to_dv_mps
    authority = p.u_max_p / p.decision_dt if spec.impulsive else p.u_max_p  # (the struct's float32 values)
    p.sigma_a = g["perturbation"] * authority
    p.capture_all = 1 if g["capture_rule"] == "all" else 0
    p.d_safe_pp = g["d_safe_pp"]
    p.d_safe_pe = g["d_safe_pe"]
    p.safety_on = 1 if g["safety_filter"] else 0
    p.safety_brake_frac, p.safety_margin = g["safety_brake_frac"], g["safety_margin"]
    p.safety_receding = 1 if g["safety_evader_motion"] == "receding" else 0
    p.lam_pred, p.lam_term, p.lam_eff = r["lambda_pred"], r["lambda_term"], r["lambda_eff"]
    p.mu_pred, p.mu_term, p.mu_eff = r["mu_pred"], r["mu_term"], r["mu_eff"]
    p.wd_pred, p.wa_pred, p.k_L, p.k_theta = r["wd_pred"], r["wa_pred"], r["k_L"], r["k_theta"]
    p.wd_term, p.wa_term, p.phi, p.psi = r["wd_term"], r["wa_term"], r["phi"], r["psi"]
    p.beta, p.crash_penalty, p.pe_collision_penalty = r["beta"], r["crash_penalty"], r["pe_collision_penalty"]
    p.beta_fuel = r["beta_fuel"]
    p.fuel_beyond_e = fuel_spared(cfg)
    p.fuel_cap = r["fuel_cap"]
    p.err_max = r["terminal_error_max"]
    p.fault_step_p, p.fault_step_e = spec.fault_step_p, spec.fault_step_e
    p.capture_charge_e = spec.capture_charge_e
    p.eff_max_p, p.failure_interest = spec.eff_max_p, spec.failure_interest
    p.evader_fault_penalty = r["evader_fault_penalty"]
    p.obstacle_c, p.obstacle_scale = ob["c"], ob["scale"]
    p.sep_c, p.sep_range = r["separation_c"], r["separation_range"]
    p.clr_c, p.clr_range = r["clearance_c"], r["clearance_range"]
    p.pos_scale, p.vel_scale = g["pos_scale"], g["vel_scale"]
    p.own_offset = 1 if dyn.BOUNDED else 0
    p.num_obstacles = ob["count"]
    p.obstacle_r_min, p.obstacle_r_max = ob["radius"]
    p.obstacle_lo = wp.vec3(*ob["region_lo"])
    p.obstacle_hi = wp.vec3(*ob["region_hi"])
    p.obstacle_clearance = ob["clearance"]
    p.init_shell_min_p, p.init_shell_max_p = init["pursuer_shell"]
    p.init_shell_min_e, p.init_shell_max_e = init["evader_jitter"]
    p.init_relative_p = 1 if init["pursuers_relative_to_evader"] else 0
    return p
