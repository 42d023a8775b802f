"""The scripted evader that charges the nearest pursuer and stands off just outside its safety sphere (drone)."""

from __future__ import annotations


import torch

from pewarp.dynamics import get_rules

from pewarp.opponents.common import Policy, _clip_unit, _Layout, _policy_obs, _unit
from pewarp.opponents.flee import keep_in_box
from pewarp.opponents.pursuit import brake_and_slide


def charge_evader(cfg: dict, speed: float = 5.0, standoff: float = 3.0, brake_frac: float = 0.8,
                  margin: float = 0.5, lookahead: int = 6) -> Policy:
    """Evader: fly at ``speed`` m/s at the nearest pursuer and, in that pursuer's moving frame, brake to stop
    ``standoff`` m from its centre (``brake_and_slide`` at ``brake_frac`` of the authority), sliding sideways with
    the speed it may not close; kept inside the arena as ``flee_evader`` is (``keep_in_box``) and under its speed
    limit. Behind the safety filter a pursuer that points at the evader backs away from it, and the charge keeps
    that pursuer's nose, not the evader's tail, towards it: the best response a fresh evader found against the
    learned drone pursuers (tasks/drone_2v1.yaml, selfplay.pursuer_anchors), as a fixed opponent to train against.

    Velocity control: the command is the velocity error over two decisions, clipped to the authority."""
    rules = get_rules(cfg["domain"])
    zone = rules.flee_zone(cfg)
    if rules.IMPULSIVE or rules.ZONE_MOVES or not zone["box"]:
        raise ValueError(f"charge_evader needs an acceleration control in a fixed box arena (IMPULSIVE and ZONE_MOVES "
                         f"false, a box keep-in zone); the {cfg['domain']} domain has none")
    g = cfg["game"]
    d_pe = g["d_safe_pe"]
    if not standoff > d_pe:
        raise ValueError(f"charge_evader: standoff={standoff} m must exceed game.d_safe_pe={d_pe} m")
    if not speed > 0.0:
        raise ValueError(f"charge_evader: speed={speed} must be positive")
    ps, vs, dt = g["pos_scale"], g["vel_scale"], g["decision_interval"]
    half = torch.tensor(zone["half"], dtype=torch.float32)
    u_max, vmax = zone["u_max"], zone["speed"]
    a_brake = brake_frac * g["evader_u_max"]
    tau = lookahead * dt

    def act(obs) -> torch.Tensor:
        o_ = _policy_obs(obs)
        lay = _Layout(o_, cfg)
        rows, dev = o_.shape[0], o_.device
        r = lay.rel_pos * ps  # [rows, n, 3] pursuers relative to the evader (m)
        d = r.norm(dim=-1)
        k = d.argmin(dim=1)
        idx = torch.arange(rows, device=dev)
        toward = _unit(r[idx, k])
        ve = lay.ve * vs
        v_p = lay.rel_vel[idx, k] * vs + ve  # the nearest pursuer's velocity
        v_des = v_p + brake_and_slide(toward * speed - v_p, toward, d[idx, k, None] - d_pe, ve - v_p, a_brake,
                                      standoff - d_pe)
        v_des = v_des * (vmax / v_des.norm(dim=-1, keepdim=True).clamp(min=1e-6)).clamp(max=1.0)
        v_des = keep_in_box(v_des, lay.off + ve * tau / half.to(dev), margin, vmax)
        return _clip_unit((v_des - ve) / max(2.0 * dt, 1e-6) / u_max)

    return act
