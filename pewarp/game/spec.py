"""The host-side description of one game, derived once from a validated task config.

Every derived fact that more than one layer needs (decisions per game, the control limits in kernel units, the
orbit's mean motion, the fault rule's per-decision bounds, the nominal starts) is computed here and nowhere else:
``pewarp.game.params.params_from_config`` fills the Warp parameters from it, and the float64 reference, the torch
twin, the scripted opponents and the exporter read it. Plain Python (no Warp, no torch); the domain's own facts
(units, control kind) come from its rules (``pewarp.dynamics.get_rules``).
"""

from __future__ import annotations

from dataclasses import dataclass

from pewarp.dynamics import get_rules


def efficiency_max_p(cfg: dict) -> float:
    """A pursuer's largest weighted efficiency loss of one decision, at full authority: lambda_eff (beta u_max +
    beta_fuel) u_max, with u_max in m/s (orbit) or m/s^2 (drone)."""
    g, r = cfg["game"], cfg["rewards"]
    return r["lambda_eff"] * (r["beta"] * g["pursuer_u_max"] + r["beta_fuel"]) * g["pursuer_u_max"]


def fuel_spared(cfg: dict) -> int:
    """What the pursuers' fuel price spares (rewards.fuel_beyond_evader, fuel_match): 0 nothing, 1 the evader's |u|
    of the same decision, 2 that and the evader's earlier burns the pursuer has not yet matched (terms.fuel_credit)."""
    r = cfg["rewards"]
    if not r["fuel_beyond_evader"]:
        return 0
    return 2 if r["fuel_match"] == "game" else 1


def learner_section(cfg: dict) -> str:
    """The config section of the run's learner (train.algo), whose gamma is the discount the rewards are judged by."""
    return "sac" if cfg["train"]["algo"] == "sac" else "ppo"


def failure_interest(cfg: dict) -> float:
    """1 / gamma of the pursuers' learner with rewards.failure_charge, else 0: the compounding per decision of the
    efficiency cost a pursuer forgoes, charged when its game ends without a capture (terms.failure_charge)."""
    if not cfg["rewards"]["failure_charge"]:
        return 0.0
    return 1.0 / cfg[learner_section(cfg)]["gamma"]


def fault_step_losses(cfg: dict) -> tuple[float, float]:
    """The largest loss one decision can cost a pursuer and the evader, in reward units.

    The fault rule (docs/DESIGN.md, "Terminal terms and the fault rule"): a side that ends the game by its own fault is
    paid less than the worst any continuing play could pay it, i.e. the worst terminal value plus
    this per-decision bound times the decisions left (plus one). Per decision a pursuer can lose at
    most its efficiency penalty at full authority, the obstacle penalty, the separation penalty of every teammate
    and the clearance penalty (its prediction term is never negative); the evader also loses its whole prediction
    term (w_d + w_a).
    """
    g, r, ob = cfg["game"], cfg["rewards"], cfg["obstacles"]
    obstacle = ob["c"] if ob["count"] > 0 else 0.0
    eff_p = efficiency_max_p(cfg)  # beta |u|^2 (+ beta_fuel |u|, the pursuers' alone)
    eff_e = r["mu_eff"] * r["beta"] * g["evader_u_max"] * g["evader_u_max"]
    pred_e = r["mu_pred"] * (r["wd_pred"] + r["wa_pred"])
    separation = r["separation_c"] * (g["num_pursuers"] - 1)
    return eff_p + obstacle + separation + r["clearance_c"], pred_e + eff_e + obstacle


def delta_v_mps_per_control(dyn, decision_dt: float) -> float:
    """The one definition of control effort: the delta-v in m/s that one decision of control ``u`` (kernel units)
    gives, per unit of |u|. Impulsive domains (orbit): |dv| = |u| CONTROL_TO_SI; acceleration domains (drone):
    |a| T_d, the acceleration held over the decision interval. The kernel's ``effort`` (and so the logged
    ``Game/dv_*`` statistics) and the evaluation's delta-v both use it. ``dyn``: the domain's rules or funcs."""
    return float(dyn.CONTROL_TO_SI) * (1.0 if dyn.IMPULSIVE else float(decision_dt))


def horizon_steps(cfg: dict) -> int:
    """Decisions per game: t_f / T_d (the config checks that it is a whole number)."""
    g = cfg["game"]
    return int(round(g["horizon"] / g["decision_interval"]))


def initial_centres(cfg: dict) -> list[list[float]]:
    """Nominal start of every agent (pursuers first, then the evader)."""
    n = cfg["game"]["num_pursuers"]
    pursuers = cfg["init"]["pursuers"]
    if len(pursuers) == 1:
        pursuers = pursuers * n
    return [list(c) for c in pursuers] + [list(cfg["init"]["evader"])]


@dataclass(frozen=True)
class GameSpec:
    """One game's derived quantities, in the domain's kernel units (orbit: km, s, km/s; drone: m, s, m/s^2)."""

    domain: str
    num_pursuers: int
    horizon_steps: int  # decisions per game
    decision_dt: float  # T_d [s]
    substeps: int
    u_to_si: float  # kernel control units -> the configured unit (m/s of delta-v, or m/s^2)
    u_max_p: float  # the pursuers' control limit in kernel units
    u_max_e: float  # the evader's
    u_to_dv_mps: float  # delta-v [m/s] of one decision per kernel control unit
    impulsive: bool  # the control is a delta-v per decision (else an acceleration held over it)
    fault_step_p: float  # the fault rule's largest per-decision loss of a pursuer (fault_step_losses)
    fault_step_e: float  # of the evader
    capture_charge_e: float  # what a captured evader pays per decision left (fault_step_e, or 0 when off)
    eff_max_p: float  # a pursuer's largest weighted efficiency loss per decision (efficiency_max_p)
    failure_interest: float  # 1 / gamma with rewards.failure_charge, else 0 (failure_interest)

    @classmethod
    def from_config(cls, cfg: dict) -> "GameSpec":
        g = cfg["game"]
        rules = get_rules(cfg["domain"])
        fault_p, fault_e = fault_step_losses(cfg)
        return cls(
            domain=cfg["domain"], num_pursuers=int(g["num_pursuers"]), horizon_steps=horizon_steps(cfg),
            decision_dt=g["decision_interval"], substeps=int(g["substeps"]), u_to_si=rules.CONTROL_TO_SI,
            u_max_p=g["pursuer_u_max"] / rules.CONTROL_TO_SI, u_max_e=g["evader_u_max"] / rules.CONTROL_TO_SI,
            u_to_dv_mps=delta_v_mps_per_control(rules, g["decision_interval"]), impulsive=bool(rules.IMPULSIVE),
            fault_step_p=fault_p, fault_step_e=fault_e,
            capture_charge_e=fault_e if cfg["rewards"]["capture_charge"] else 0.0,
            eff_max_p=efficiency_max_p(cfg), failure_interest=failure_interest(cfg))
