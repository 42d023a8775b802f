"""Reference opponents that need no training: batched torch policies on the observation.

Each maker takes the task config and returns a callable ``obs -> actions`` with the interface of a
frozen actor: ``obs`` is the TensorDict of one side (``pewarp.rl.vecenv.observation_view``; only the
"policy" group is read) and the result is float32 ``[rows, 3]`` normalized control, every row of
norm <= 1 (the engine multiplies by u_max and norm-clips).

Everything is read from the observation by the named views of ``_Layout``, placed by the layout table
(``pewarp.game.layout``, which the kernel's ``obs_value`` writes):

* the pursuer slots first: slot k's position and velocity relative to the evader, scaled by
  ``1 / pos_scale`` and ``1 / vel_scale``; a pursuer's row lists itself first (k = 0), then the
  other pursuers in cyclic order; the evader's row lists pursuers 0..n-1;
* then the evader's keep-in offset (orbit: offset from its unforced reference trajectory over the
  keep-in radius; drone: offset from the arena centre over the half extents), the evader's velocity
  ``/ vel_scale``, the time left (fraction), L ``/ pos_scale``, theta [rad] and the cone axis (unit
  vector, in the evader frame);
* in the drone's arena the agent's own arena offset, and with obstacles the vector to the nearest
  obstacle surface and its distance (``/ pos_scale``).

The pursuer's row of game g and pursuer i is row ``g n + i``; CW guidance spreads a team's aim points
by ``i = row % n``, pure pursuit (the drone tasks' imitation teacher) away from the team's centroid,
from the observation alone (``aim_points``).

Orbit (kernel units km, s, km/s; the CW model of ``pewarp.dynamics.orbit``):

* ``cw_guidance_pursuer``: CW two-impulse targeting, re-planned at every decision. For transfer
  times T in ``transfer_steps`` decisions it solves the CW STM ``r(T) = Phi_rr r + Phi_rv (v + dv)``
  for the first impulse ``dv`` that brings the pursuer (relative to the evader) to an aim point
  on the cone axis at ``aim_frac * L`` (offset sideways per pursuer); it takes the shortest T whose
  impulse fits ``dv_max`` (else the cheapest one) and clips. The second impulse (arrival) is never
  fired as such: the re-plan at the next decision subsumes it.
* ``flee_evader``: flies away from the nearest pursuer under velocity control; the outward part is removed and an
  inward push added as the keep-in offset grows past ``margin`` (works for the orbit's sphere and
  the drone's box, the offset is per component in units of the zone).

Drone (m, s, m/s, acceleration control):

* ``pure_pursuit_pursuer``: steer the velocity towards an aim point ``aim_frac * L`` behind the
  evader along the cone axis (tail chase), at ``speed`` relative to the evader's velocity, with a
  proportional acceleration command; among obstacles it also avoids the spheres, the arena's faces and
  the evader's safety sphere.
* ``flee_evader`` as above (the ground is the lower face of the box).

``idle`` holds still (zero control), for either side and domain.
"""

from __future__ import annotations

import inspect
import math
import re
from typing import Callable

import torch

from pewarp.dynamics import get_rules
from pewarp.game.spec import GameSpec
from pewarp.game.layout import for_config as layout_for_config

Policy = Callable[[object], torch.Tensor]


def _policy_obs(obs) -> torch.Tensor:
    if isinstance(obs, torch.Tensor):
        return obs
    return obs["policy"]


class _Layout:
    """Named views of the columns of policy observations (the table ``pewarp.game.layout``, which the kernel's
    ``obs_value`` writes). ``rel``: [rows, n, 6] the pursuer slots, ``rel_pos`` / ``rel_vel`` their position and
    velocity parts; ``own_off``, ``obstacle_vec``, ``obstacle_dist`` ([rows, 1]): None where the task has none."""

    def __init__(self, o: torch.Tensor, cfg: dict):
        lay = layout_for_config(cfg)
        want = lay.policy_dim
        if o.shape[1] != want:
            raise ValueError(f"observations of width {o.shape[1]}, task {cfg['task']} has {want}")
        self.n = lay.num_pursuers
        self.base = lay.slots.stop
        self.rel = o[:, lay.slots].reshape(o.shape[0], self.n, lay.slot_width)  # [rows, n, 6], scaled
        self.rel_pos = self.rel[:, :, lay.slice("rel_pos", 0)]  # [rows, n, 3] (slot 0's columns: those in a slot)
        self.rel_vel = self.rel[:, :, lay.slice("rel_vel", 0)]
        self.off = o[:, lay.slice("keepin_offset")]
        self.ve = o[:, lay.slice("evader_vel")]
        self.tleft = o[:, lay.start("time_left")]
        self.L = o[:, lay.start("cone_L")]  # / pos_scale
        self.theta = o[:, lay.start("cone_theta")]
        self.axis = o[:, lay.slice("cone_axis")]

        def opt(key):
            return o[:, lay.slice(key)] if lay.has(key) else None

        self.own_off = opt("own_offset")  # this agent's own arena offset (bounded domains)
        self.obstacle_vec = opt("obstacle_vec")  # / pos_scale
        self.obstacle_dist = opt("obstacle_dist")  # [rows, 1], / pos_scale


def _unit(v: torch.Tensor, eps: float = 1e-9) -> torch.Tensor:
    return v / v.norm(dim=-1, keepdim=True).clamp(min=eps)


def _clip_unit(a: torch.Tensor) -> torch.Tensor:
    """Scale each row to norm <= 1; NaN/inf rows become zero."""
    a = torch.nan_to_num(a, nan=0.0, posinf=0.0, neginf=0.0)
    return a / a.norm(dim=-1, keepdim=True).clamp(min=1.0)


def _perpendiculars(axis: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """Two unit vectors orthogonal to each (unit) axis row."""
    helper = torch.zeros_like(axis)
    use_z = axis[:, 2].abs() < 0.9
    helper[use_z, 2] = 1.0
    helper[~use_z, 0] = 1.0
    e1 = _unit(torch.cross(axis, helper, dim=-1))
    e2 = torch.cross(axis, e1, dim=-1)
    return e1, e2


def aim_points(lay: _Layout, rows: int, device, aim_frac: float, spread: float, by: str = "index") -> torch.Tensor:
    """Scaled aim point (relative to the evader) of each pursuer row: on the axis at aim_frac L,
    offset sideways by ``spread`` of the cone radius there.

    ``by`` sets the sideways direction: ``"index"``, evenly round the axis by the pursuer's index (``row % n``,
    which the policy observation does not show); ``"team"``, away from the team's centroid across the axis,
    from the observed positions alone (the index's direction where the team is bunched on the axis). A
    teacher that a learner imitates must act on what the learner observes: with ``"index"`` the shared
    pursuer policy cannot tell which side its teacher meant and learns the average, the axis, where both
    pursuers meet and collide."""
    n = lay.n
    idx = torch.arange(rows, device=device) % n
    axis = _unit(lay.axis)
    d = aim_frac * lay.L  # scaled distance along the axis
    radius = d * torch.tan(lay.theta.clamp(max=1.5))
    e1, e2 = _perpendiculars(axis)
    ang = (2.0 * math.pi / max(n, 1)) * idx.float()
    side = spread * radius * (n > 1)
    direction = torch.cos(ang)[:, None] * e1 + torch.sin(ang)[:, None] * e2
    if by == "team" and n > 1:
        rel = lay.rel_pos[:, 0] - lay.rel_pos.mean(dim=1)  # own position from the team's centroid
        across = rel - (rel * axis).sum(-1, keepdim=True) * axis
        norm = across.norm(dim=-1, keepdim=True)
        direction = torch.where(norm > 1e-4, across / norm.clamp(min=1e-9), direction)
    elif by not in ("index", "team"):
        raise ValueError(f"aim_points: by must be 'index' or 'team', got {by!r}")
    return axis * d[:, None] + direction * side[:, None]


# ----------------------------------------------------------------------------- orbit


def cw_blocks(n_motion: float, t: torch.Tensor):
    """CW STM position blocks Phi_rr, Phi_rv [K, 3, 3] for transfer times t [K] (x radial, y along, z normal)."""
    nt = n_motion * t
    s, c = torch.sin(nt), torch.cos(nt)
    K = t.shape[0]
    rr = torch.zeros(K, 3, 3, dtype=t.dtype, device=t.device)
    rv = torch.zeros_like(rr)
    rr[:, 0, 0] = 4.0 - 3.0 * c
    rr[:, 1, 0] = 6.0 * (s - nt)
    rr[:, 1, 1] = 1.0
    rr[:, 2, 2] = c
    rv[:, 0, 0] = s / n_motion
    rv[:, 0, 1] = 2.0 * (1.0 - c) / n_motion
    rv[:, 1, 0] = -2.0 * (1.0 - c) / n_motion
    rv[:, 1, 1] = (4.0 * s - 3.0 * nt) / n_motion
    rv[:, 2, 2] = s / n_motion
    return rr, rv


def cw_guidance_pursuer(cfg: dict, transfer_steps=tuple(range(2, 41)), aim_frac: float = 0.6,
                        spread: float = 0.35, aim_by: str = "index") -> Policy:
    """Orbit pursuer: CW two-impulse targeting of an aim point inside the cone (see the module doc). ``aim_by``:
    how the team's aim points are spread (``aim_points``); ``"team"`` for a teacher that a shared policy imitates."""
    rules = get_rules(cfg["domain"])
    if not hasattr(rules, "mean_motion"):
        raise ValueError(f"cw_guidance_pursuer needs Clohessy-Wiltshire relative motion about a circular orbit (the "
                         f"domain's mean_motion); the {cfg['domain']} domain has none")
    g = cfg["game"]
    ps, vs = g["pos_scale"], g["vel_scale"]
    spec = GameSpec.from_config(cfg)
    u_max = spec.u_max_p  # km/s
    dt = spec.decision_dt
    n_motion = rules.mean_motion(cfg[cfg["domain"]])
    T = torch.tensor([k * dt for k in transfer_steps], dtype=torch.float64)
    rr64, rv64 = cw_blocks(n_motion, T)
    rv_inv64 = torch.linalg.inv(rv64)
    cache: dict = {}

    def act(obs) -> torch.Tensor:
        o_ = _policy_obs(obs)
        dev = o_.device
        if dev not in cache:
            cache[dev] = (rr64.to(dev), rv_inv64.to(dev))
        rr, rv_inv = cache[dev]
        lay = _Layout(o_, cfg)
        rows = o_.shape[0]
        r = (lay.rel_pos[:, 0] * ps).double()  # km, own position relative to the evader
        v = (lay.rel_vel[:, 0] * vs).double()  # km/s
        aim = (aim_points(lay, rows, dev, aim_frac, spread, by=aim_by) * ps).double()
        # dv_k = Phi_rv^-1 (aim - Phi_rr r) - v for every transfer time k: [rows, K, 3]
        miss = aim[:, None, :] - torch.einsum("kij,bj->bki", rr, r)
        dv = torch.einsum("kij,bkj->bki", rv_inv, miss) - v[:, None, :]
        norm = dv.norm(dim=-1)  # [rows, K]
        feasible = norm <= u_max
        K = norm.shape[1]
        kidx = torch.arange(K, device=dev).expand_as(norm)
        first = torch.where(feasible, kidx, torch.full_like(kidx, K)).min(dim=1).values
        cheapest = norm.argmin(dim=1)
        pick = torch.where(first < K, first, cheapest)
        chosen = dv[torch.arange(rows, device=dev), pick]
        return _clip_unit((chosen / u_max).float())

    return act


# ----------------------------------------------------------------------------- drone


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

    Measured (drone_2v1_obstacles, 500 games of eval seed 12345, still evader / ``ref:flee``; 2-core CPU):
    the nearest sphere and the faces alone 90.4 / 89.0% (5.8 / 8.6% crashes, 3.8 / 2.4% within d_safe_pe of
    the evader); with the evader's sphere 92.6 / 90.2%; with the speed limit as well 97.2 / 94.8% (0.8 / 1.6%
    crashes). A lower floor (2-3 m/s) let ``ref:flee`` escape (time-outs), a higher one (5-6 m/s) crashed more.
    ``avoid=False`` (drone_2v1, no spheres) is plain pursuit.

    ``mates`` adds, first of all, ``brake_and_slide`` against the nearest teammate's safety sphere (radius
    ``d_safe_pp``) in that teammate's moving frame, braking at ``mate_brake_frac`` of the authority to stop
    ``mate_margin`` m outside it: both pursuers fly the same law, so each gives way. Without it a fresh evader
    learns to make the two chasers meet (the pursuers' fault, the evader's win).

    ``aim_by`` (``aim_points``' ``by``): ``"team"`` spreads the two aim points away from each other by what the
    pursuer observes. Pursuers that learned from the index-spread teacher (spread 0.35) met each other in 9.6% of
    games against a still evader, against the teacher's 0%: they could not see which side their teacher meant.
    With ``"team"`` and a spread of 0.7 (the aim points 4.2 m apart at the final cone): 98.6 / 97.6% among the
    spheres, 100 / 100% in drone_2v1 (was 99.4 / 98.6%)."""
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


# ----------------------------------------------------------------------------- both domains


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
            excess = ((pred.abs() - margin) / (1.0 - margin)).clamp(0.0, 1.0)
            sgn = torch.sign(pred)
            outward = (v_des * sgn) > 0
            v_des = torch.where(outward & (excess > 0), v_des * (1.0 - excess), v_des) - sgn * excess * vmax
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


def idle(cfg: dict | None = None) -> Policy:
    """Zero control (holds its current orbit / keeps its velocity)."""

    def act(obs) -> torch.Tensor:
        o_ = _policy_obs(obs)
        return torch.zeros(o_.shape[0], 3, dtype=torch.float32, device=o_.device)

    return act


def reference_pursuer(cfg: dict, **params) -> Policy:
    """The domain's reference pursuer (``pewarp.dynamics.NAME.REFERENCE_PURSUER``): CW guidance (orbit) or pure
    pursuit (drone), with that law's keyword ``params``."""
    return REFERENCE[get_rules(cfg["domain"]).REFERENCE_PURSUER][1](cfg, **params)


REFERENCE = {
    # name: (side or None for both, maker)
    "guidance": ("pursuer", reference_pursuer),
    "cw": ("pursuer", cw_guidance_pursuer),
    "pursuit": ("pursuer", pure_pursuit_pursuer),
    "flee": ("evader", flee_evader),
    "heuristic": ("evader", flee_evader),
    "idle": (None, idle),
}


def make_reference(name: str, side: str, cfg: dict, **params) -> Policy:
    """A reference policy by name (``guidance``, ``cw``, ``pursuit``, ``flee``/``heuristic``, ``idle``); ``params``
    are its maker's keyword arguments (``reference_spec`` checks them)."""
    if name not in REFERENCE:
        raise ValueError(f"unknown reference policy '{name}': valid are {', '.join(REFERENCE)}")
    for_side, maker = REFERENCE[name]
    if for_side is not None and for_side != side:
        raise ValueError(f"reference policy '{name}' plays the {for_side}, not the {side}")
    return maker(cfg, **params)


_SPEC = re.compile(r"^ref:([A-Za-z_]+)(?:\(([^()]*)\))?(?:\*([0-9.eE+-]+))?$")


def reference_spec(text: str) -> tuple[str, dict, float | None]:
    """Parse a reference spec: ``ref:NAME``, ``ref:NAME(key=value, ...)`` (the maker's numeric, boolean or word keyword
    arguments: another parameterization of the law) and either with ``*K`` (its actions scaled by K in (0, 1], a
    weaker law). Returns (name, params, K or None); a bad spec is a ValueError naming what is wrong."""
    m = _SPEC.match(text.replace(" ", ""))
    if not m:
        raise ValueError(f"{text}: not a reference spec (ref:NAME, ref:NAME(key=value,...), ref:NAME*K)")
    name, body, k = m.group(1), m.group(2), m.group(3)
    if name not in REFERENCE:
        raise ValueError(f"unknown reference policy '{name}': valid are {', '.join(REFERENCE)}")
    params: dict = {}
    if body:
        sig = inspect.signature(REFERENCE[name][1]).parameters
        for item in body.split(","):
            key, eq, val = item.partition("=")
            forwards = any(p.kind is inspect.Parameter.VAR_KEYWORD for p in sig.values())
            if not eq or key == "cfg" or not (key in sig or forwards):
                known = [p for p in sig if p != "cfg"]
                raise ValueError(f"{text}: '{item}' is not KEY=VALUE of a parameter of ref:{name} "
                                 f"({', '.join(known) or 'it has none'})")
            default = sig[key].default if key in sig else _guess(val)
            try:
                if isinstance(default, str):
                    if not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*", val):
                        raise ValueError
                    params[key] = val
                elif isinstance(default, bool):
                    if val not in ("true", "false"):
                        raise ValueError
                    params[key] = val == "true"
                elif isinstance(default, int):
                    params[key] = int(val)
                else:
                    params[key] = float(val)
            except ValueError:
                what = ("a word" if isinstance(default, str) else "true or false" if isinstance(default, bool)
                        else "a number")
                raise ValueError(f"{text}: {key}={val} is not a valid value ({what})") from None
    scale = None
    if k is not None:
        try:
            scale = float(k)
        except ValueError:
            scale = float("nan")
        if not 0.0 < scale <= 1.0:
            raise ValueError(f"{text}: the factor K of ref:NAME*K must be in (0, 1], got {k}")
    return name, params, scale


def _guess(text: str):
    """A stand-in default that types a parameter the signature does not list (a maker that forwards its keywords)."""
    if text in ("true", "false"):
        return False
    try:
        int(text)
        return 0
    except ValueError:
        return 0.0


def scaled(fn: Policy, k: float) -> Policy:
    """A policy whose actions are ``k`` times ``fn``'s (a weaker reference); ``reset`` passes through."""

    def act(obs):
        return fn(obs) * k

    if callable(getattr(fn, "reset", None)):
        act.reset = fn.reset
    return act


def reference_from_spec(text: str, side: str, cfg: dict) -> Policy:
    """The policy of a reference spec (``reference_spec``) for ``side``."""
    name, params, k = reference_spec(text)
    try:
        fn = make_reference(name, side, cfg, **params)
    except TypeError as e:  # a keyword the domain's law behind ref:guidance does not take
        raise ValueError(f"{text}: {e}") from None
    return fn if k is None else scaled(fn, k)
