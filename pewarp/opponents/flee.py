"""The scripted evader that flees inside its keep-in zone, and ``idle`` (either side, any domain)."""

from __future__ import annotations


import torch

from pewarp.dynamics import get_rules

from pewarp.opponents.common import Policy, _clip_unit, _Layout, _policy_obs, _unit


def flee_evader(cfg: dict, margin: float = 0.5, flee_speed: float | None = None, lookahead: int = 6) -> Policy:
    """Evader: fly away from the nearest pursuer, kept inside its keep-in zone (velocity control).

    The evader commands a desired velocity (relative to its keep-in zone): ``flee_speed`` away from
    the nearest pursuer; wherever the offset predicted ``lookahead`` decisions ahead passes
    ``margin`` of the zone, the outward part of that velocity is replaced by an inward one growing
    to ``flee_speed`` at the boundary (per component for the drone's box, radially for the orbit's
    sphere). The control is the velocity error, clipped to the authority.

    Drone: the zone is the fixed arena, so the evader's velocity in the observation is the velocity
    relative to it. Orbit: the zone moves with the evader's unforced reference trajectory, whose
    velocity is not observed; it is estimated from the change of the keep-in offset between calls
    (zero at the first call, true at a game's start since the evader starts on its reference). The
    policy therefore keeps one offset per row between calls: use one instance per evaluation
    (``make_reference`` builds a new one); a jump of the offset (a reset game) restarts the estimate.
    """
    g = cfg["game"]
    vs = g["vel_scale"]
    dt = g["decision_interval"]
    rules = get_rules(cfg["domain"])
    zone = rules.flee_zone(cfg)
    half = torch.tensor(zone["half"], dtype=torch.float32)  # kernel distance per unit of offset
    u_max = zone["u_max"]  # kernel units: km/s per decision (impulsive) or m/s^2
    vmax = flee_speed or zone["speed"]
    box, moving, impulsive = zone["box"], rules.ZONE_MOVES, rules.IMPULSIVE
    tau = lookahead * dt
    memory: dict = {}

    def act(obs) -> torch.Tensor:
        o_ = _policy_obs(obs)
        lay = _Layout(o_, cfg)
        dev = o_.device
        h = half.to(dev)
        rows = o_.shape[0]
        rel = lay.rel_pos  # pursuers relative to the evader (scaled)
        near = rel.norm(dim=-1).argmin(dim=1)
        away = -_unit(rel[torch.arange(rows, device=dev), near])
        off = lay.off
        if not moving:
            v = lay.ve * vs  # the evader's velocity is its velocity relative to the zone
        else:
            prev = memory.get("off")
            if prev is None or prev.shape != off.shape or prev.device != dev:
                v = torch.zeros_like(off)
            else:
                v = (off - prev) * h / dt  # km/s relative to the reference trajectory
                jump = ((off - prev).norm(dim=-1) * h[0]) > 5.0 * (memory["vnorm"] * dt + u_max * dt + 1e-3)
                v[jump] = 0.0
            memory["off"] = off.clone()
        pred = off + v * tau / h
        v_des = away * vmax
        if box:
            v_des = keep_in_box(v_des, pred, margin, vmax)
        else:
            r = pred.norm(dim=-1, keepdim=True)
            radial = _unit(pred)
            excess = ((r - margin) / (1.0 - margin)).clamp(0.0, 1.0)
            out = (v_des * radial).sum(-1, keepdim=True).clamp(min=0.0)
            v_des = v_des - radial * out * excess - radial * excess * vmax
        if not impulsive:
            cmd = (v_des - v) / max(2.0 * dt, 1e-6)  # acceleration
        else:
            cmd = v_des - v  # impulse
            memory["vnorm"] = (v + _clip_unit(cmd / u_max) * u_max).norm(dim=-1)
        return _clip_unit(cmd / u_max)

    act.reset = memory.clear  # evaluate() starts every evaluation from a clean estimate
    return act


def keep_in_box(v_des: torch.Tensor, pred: torch.Tensor, margin: float, vmax: float) -> torch.Tensor:
    """``v_des`` [rows, 3] (m/s) kept inside a box zone: where the offset ``pred`` predicted ahead (per component, in
    units of the zone's half extents) passes ``margin``, each outward component shrinks and an inward one grows,
    both linearly, to -``vmax`` at the face."""
    excess = ((pred.abs() - margin) / (1.0 - margin)).clamp(0.0, 1.0)
    sgn = torch.sign(pred)
    outward = (v_des * sgn) > 0
    return torch.where(outward & (excess > 0), v_des * (1.0 - excess), v_des) - sgn * excess * vmax


def idle(cfg: dict | None = None) -> Policy:
    """Zero control (holds its current orbit / keeps its velocity)."""

    def act(obs) -> torch.Tensor:
        o_ = _policy_obs(obs)
        return torch.zeros(o_.shape[0], 3, dtype=torch.float32, device=o_.device)

    return act
