"""Pure pursuit, the drone's scripted pursuer, with the brake-and-slide avoidance among obstacles (the package doc)."""

from __future__ import annotations


import torch

from pewarp.dynamics import get_rules

from pewarp.opponents.common import Policy, _clip_unit, _Layout, _perpendiculars, _policy_obs, _unit, aim_points


def brake_and_slide(v_des: torch.Tensor, toward: torch.Tensor, dist: torch.Tensor, v_now: torch.Tensor,
                    a_brake: float, margin: float) -> torch.Tensor:
    """``v_des`` [rows, 3] made safe against one surface: ``toward`` [rows, 3] is the unit vector from the agent
    to the nearest point of the surface, ``dist`` [rows, 1] its distance (m). The speed towards the surface is held
    to what a constant deceleration ``a_brake`` can still stop ``margin`` short of it, sqrt(2 a_brake (d - margin));
    the speed taken off goes sideways (along the desired velocity's part parallel to the surface, else the
    current velocity's, else any direction in the surface's tangent plane), so that the agent slides round."""
    allowed = (2.0 * a_brake * (dist - margin).clamp(min=0.0)).sqrt()
    along = (v_des * toward).sum(-1, keepdim=True)
    excess = (along - allowed).clamp(min=0.0)
    tangent = v_des - along * toward
    fallback = v_now - (v_now * toward).sum(-1, keepdim=True) * toward
    _, e2 = _perpendiculars(toward)
    side = torch.where(tangent.norm(dim=-1, keepdim=True) > 1e-3, tangent,
                       torch.where(fallback.norm(dim=-1, keepdim=True) > 1e-3, fallback, e2))
    return v_des - excess * toward + excess * _unit(side)


def pure_pursuit_pursuer(cfg: dict, aim_frac: float = 0.6, spread: float = 0.7, gain: float = 1.0,
                         avoid: bool | None = None, brake_frac: float = 0.5, margin: float = 2.0,
                         evader_brake_frac: float = 0.8, evader_margin: float = 2.0,
                         cap_frac: float = 0.2, cap_floor: float = 4.0, aim_by: str = "team", mates: bool = False,
                         mate_brake_frac: float = 0.8, mate_margin: float = 1.0) -> Policy:
    """Drone pursuer: tail chase towards an aim point behind the evader (see the module doc).

    ``avoid`` (default: when the task has obstacles) adds, in this order:

    * ``brake_and_slide`` against the evader's safety sphere (radius ``d_safe_pe``), in the evader's moving
      frame, braking at ``evader_brake_frac`` of the authority to stop ``evader_margin`` m outside it: a pursuer
      whose aim point lies behind the evader slides round it instead of flying through it;
    * ``brake_and_slide`` against the arena's faces (the pursuer's own arena offset) and the nearest sphere
      (the observation's obstacle columns), braking at ``brake_frac`` of the authority to stop ``margin`` m
      short of a surface;
    * a speed limit near the nearest sphere, ``sqrt(2 cap_frac a_max (gap - margin)) + cap_floor`` m/s. The
      observation shows one sphere only, so a pursuer sliding fast round it can meet a second one too close
      to stop: without the limit most of the teacher's failures were such crashes.

    The values of these settings and what each added are measured in tasks/drone_2v1_obstacles.yaml's notes.
    ``avoid=False`` (drone_2v1, no spheres) is plain pursuit.

    ``mates`` adds, first of all, ``brake_and_slide`` against the nearest teammate's safety sphere (radius
    ``d_safe_pp``) in that teammate's moving frame, braking at ``mate_brake_frac`` of the authority to stop
    ``mate_margin`` m outside it: both pursuers fly the same law, so each gives way. Without it a fresh evader
    learns to make the two chasers meet (the pursuers' fault, the evader's win).

    ``aim_by`` (``aim_points``' ``by``): ``"team"`` spreads the two aim points away from each other by what the
    pursuer observes, which a shared policy imitating it can see (by the pursuer's index it cannot: its pupils met
    each other where the teacher did not; tasks/drone_2v1_obstacles.yaml, selfplay.imitation_teacher)."""
    rules = get_rules(cfg["domain"])
    if rules.IMPULSIVE or rules.ZONE_MOVES:
        # what the chase assumes: an acceleration command held over the decision, and observed velocities in a
        # fixed frame (the zone does not move), where a coasting agent flies straight (the drone's rules)
        raise ValueError(f"pure_pursuit_pursuer needs an acceleration control in a fixed frame (IMPULSIVE and "
                         f"ZONE_MOVES false in the domain's rules); the {cfg['domain']} domain has "
                         f"IMPULSIVE={rules.IMPULSIVE}, ZONE_MOVES={rules.ZONE_MOVES}")
    g = cfg["game"]
    ps, vs = g["pos_scale"], g["vel_scale"]
    a_max = g["pursuer_u_max"]
    speed, lo, hi = rules.pursuit_limits(cfg)
    dt = g["decision_interval"]
    obstacles = cfg["obstacles"]["count"] > 0
    avoid = obstacles if avoid is None else bool(avoid)
    if avoid and not (rules.BOUNDED and rules.flee_zone(cfg)["box"]):
        raise ValueError(f"pure_pursuit_pursuer's avoidance needs a box arena that bounds every agent (BOUNDED and a "
                         f"box keep-in zone in the domain's rules); the {cfg['domain']} domain has none")
    lo, hi = torch.tensor(lo, dtype=torch.float32), torch.tensor(hi, dtype=torch.float32)
    a_brake = brake_frac * a_max
    a_brake_e = evader_brake_frac * a_max
    a_cap = cap_frac * a_max
    a_brake_m = mate_brake_frac * a_max
    d_pe, d_pp = g["d_safe_pe"], g["d_safe_pp"]

    def act(obs) -> torch.Tensor:
        o_ = _policy_obs(obs)
        lay = _Layout(o_, cfg)
        rows = o_.shape[0]
        r = lay.rel_pos[:, 0] * ps
        v_rel = lay.rel_vel[:, 0] * vs
        ve = lay.ve * vs
        aim = aim_points(lay, rows, o_.device, aim_frac, spread, aim_by) * ps
        to_aim = aim - r
        dist = to_aim.norm(dim=-1, keepdim=True)
        # closing speed: full speed when far, slowing down near the aim point (no overshoot)
        closing = torch.minimum(torch.full_like(dist, speed), gain * dist / max(dt * 5.0, 1e-6))
        v_des = ve + _unit(to_aim) * closing
        v_p = v_rel + ve
        if mates and lay.n > 1:  # the nearest teammate's safety sphere, in its frame (it moves)
            rel_m = (lay.rel_pos[:, 1:] - lay.rel_pos[:, :1]) * ps  # [rows, n-1, 3] from this pursuer to the others
            d_m = rel_m.norm(dim=-1)
            k = d_m.argmin(dim=1)
            idx = torch.arange(rows, device=o_.device)
            v_mate = lay.rel_vel[idx, 1 + k] * vs + ve
            v_des = v_mate + brake_and_slide(v_des - v_mate, _unit(rel_m[idx, k]), d_m[idx, k, None] - d_pp,
                                             v_p - v_mate, a_brake_m, mate_margin)
        if avoid:  # the evader's safety sphere, in its frame (it moves)
            v_des = ve + brake_and_slide(v_des - ve, _unit(-r), r.norm(dim=-1, keepdim=True) - d_pe, v_rel,
                                         a_brake_e, evader_margin)
            half = 0.5 * (hi - lo).to(o_.device)
            off = lay.own_off  # the pursuer's own arena offset
            for k in range(3):  # the arena's faces: the ground (z = lo) first of all
                for sign in (-1.0, 1.0):
                    toward = torch.zeros_like(v_des)
                    toward[:, k] = sign
                    gap = (half[k] * (1.0 - sign * off[:, k])).unsqueeze(-1)
                    v_des = brake_and_slide(v_des, toward, gap, v_p, a_brake, margin)
            if obstacles:
                vec = lay.obstacle_vec * ps
                gap = lay.obstacle_dist * ps
                v_des = brake_and_slide(v_des, _unit(vec), gap, v_p, a_brake, margin)
                cap = (2.0 * a_cap * (gap - margin).clamp(min=0.0)).sqrt() + cap_floor
                v_des = v_des * (cap / v_des.norm(dim=-1, keepdim=True).clamp(min=1e-6)).clamp(max=1.0)
        acc = (v_des - v_p) / max(dt * 2.0, 1e-6)
        return _clip_unit(acc / a_max)

    return act
