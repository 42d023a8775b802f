"""Point-mass drone dynamics (paper Section 4.6, Table 10), as Warp functions (the host-side rules:
``pewarp.dynamics.drone``).

Frame: a fixed local frame, x and y horizontal, z up, the ground at z = ``drone.arena_lo[2]``.
Units inside kernels: metres, seconds, m/s, m/s^2, float32. The control is an acceleration command
[m/s^2], tracked perfectly and held constant over the decision interval (zero-order hold), so the
exact update over a substep h is p' = p + v h + (a + w) h^2 / 2, v' = v + (a + w) h (paper Section
4.6.1), w being the perturbation acceleration. A speed limit |v| <= ``drone.speed_max`` (``drone.evader_speed_max`` for the evader) is then
applied by scaling v', and the position moves by the mean of the velocities at both ends,
p' = p + (v + v') h / 2: this is the exact update above whenever the limit does not bind, and it keeps
a drone at the limit from covering more than speed_max * h per step (p + v h + a h^2 / 2 with a
clipped v' would move a drone thrusting at 10 m/s by 10.25 m/s at dt = 0.1 s, a = 5 m/s^2).

The capture cone's axis is opposite the evader's velocity (a tail chase), falling back to the
fixed ``game.cone_axis`` when the evader is almost still. The arena box is the evader's keep-in
zone (the analogue of the orbit's keep-in radius l); the ground and the box bound everyone. With
``drone.evader_net`` the box's faces stop the evader instead (``net``): it cannot leave.
"""

from __future__ import annotations

import warp as wp

from pewarp.dynamics import unit_axis
from pewarp.dynamics.drone import BOUNDED, CONTROL_TO_SI, IMPULSIVE, NAME  # noqa: F401  (the domain's rules)


@wp.struct
class Params:
    """The drone's own parameters, read by the functions below (the game's rules are in ``GameParams``)."""

    speed_max: float  # [m/s] pursuers' speed limit
    speed_max_e: float  # [m/s] evader's speed limit
    arena_lo: wp.vec3  # arena box, lower corner (the ground at arena_lo.z)
    arena_hi: wp.vec3  # arena box, upper corner
    axis_min_speed: float  # [m/s] below this evader speed the cone axis falls back to cone_axis
    evader_net: wp.int32  # 1: the arena's faces stop the evader (drone.evader_net)
    tail_speed: float  # [m/s] below this evader speed the capture cone widens towards a sphere (0: never)
    cone_axis: wp.vec3  # the fallback unit cone axis (game.cone_axis)


def make_params(cfg: dict, section: str = NAME) -> Params:
    """Fill ``Params`` from a validated task config: its ``section`` (this domain's, or that of a domain built on
    the drone's pieces) and ``game.cone_axis``."""
    d_cfg = cfg[section]
    d = Params()
    d.speed_max = d_cfg["speed_max"]
    d.speed_max_e = d_cfg["evader_speed_max"]
    d.arena_lo = wp.vec3(*d_cfg["arena_lo"])
    d.arena_hi = wp.vec3(*d_cfg["arena_hi"])
    d.axis_min_speed = d_cfg["axis_min_speed"]
    d.evader_net = 1 if d_cfg.get("evader_net", False) else 0
    d.tail_speed = d_cfg.get("tail_speed", 0.0)
    d.cone_axis = wp.vec3(*unit_axis(cfg["game"]["cone_axis"]))
    return d


@wp.func
def limit_speed(v: wp.vec3, v_max: float):
    """Scale v down to the speed v_max if it is faster (the direction is kept)."""
    s = wp.length(v)
    if s > v_max:
        return v * (v_max / s)
    return v


# ---- the domain interface used by the generic game kernels (pewarp/game/kernels.py) ----


@wp.func
def begin_decision(v: wp.vec3, u: wp.vec3, p: Params):
    """No impulse: the clipped acceleration u [m/s^2] is held over the interval (see substep)."""
    return v


@wp.func
def substep(r: wp.vec3, v: wp.vec3, u: wp.vec3, w: wp.vec3, h: float, evader: int, p: Params):
    """Constant-acceleration update over h [s] with the speed limit on v'; returns (r', v').

    Without the limit r' = r + v h + (u + w) h^2 / 2 exactly; with it r' = r + (v + v') h / 2. The
    limit is p.speed_max_e for the evader (evader != 0), p.speed_max for a pursuer.
    """
    v_max = p.speed_max
    if evader != 0:
        v_max = p.speed_max_e
    v1 = limit_speed(v + (u + w) * h, v_max)
    r1 = r + (v + v1) * (0.5 * h)
    if evader != 0 and p.evader_net != 0:
        return net(r1, v1, p.arena_lo, p.arena_hi)
    return r1, v1


@wp.func
def net_axis(x: float, vx: float, lo: float, hi: float):
    """One axis of ``net``: x clamped to [lo, hi], vx zeroed where it points out of a face that x is on."""
    if x <= lo:
        return lo, wp.max(vx, 0.0)
    if x >= hi:
        return hi, wp.min(vx, 0.0)
    return x, vx


@wp.func
def net(r: wp.vec3, v: wp.vec3, lo: wp.vec3, hi: wp.vec3):
    """The arena as a net (drone.evader_net): a drone past a face is put back on it, its outward velocity lost."""
    x, vx = net_axis(r[0], v[0], lo[0], hi[0])
    y, vy = net_axis(r[1], v[1], lo[1], hi[1])
    z, vz = net_axis(r[2], v[2], lo[2], hi[2])
    return wp.vec3(x, y, z), wp.vec3(vx, vy, vz)


@wp.func
def predict(r: wp.vec3, v: wp.vec3, tp: float, p: Params):
    """Linear kinematic prediction of a relative position over tp [s]: r + v tp (Section 4.6.3)."""
    return r + v * tp


@wp.func
def cone_axis(v_e: wp.vec3, p: Params):
    """Opposite the evader's velocity; the fixed p.cone_axis when |v_e| < p.axis_min_speed (or 0)."""
    s = wp.length(v_e)
    if s < p.axis_min_speed or s <= 0.0:
        return p.cone_axis
    return v_e * (-1.0 / s)


@wp.func
def cone_half_angle(v_e: wp.vec3, theta: float, p: Params):
    """The capture cone's half-angle [rad] at evader velocity v_e: theta, widened below p.tail_speed linearly in the
    speed to pi (a sphere) at rest."""
    s = wp.length(v_e)
    if s < p.tail_speed:
        return theta + (wp.pi - theta) * (1.0 - s / p.tail_speed)
    return theta


@wp.func
def initial_velocity(r: wp.vec3, p: Params):
    """Every drone starts at rest."""
    return wp.vec3(0.0, 0.0, 0.0)


@wp.func
def keepin_offset(r_e: wp.vec3, r_ref: wp.vec3, p: Params):
    """Evader offset from the arena centre in units of the arena half extents (r_ref is unused)."""
    centre = 0.5 * (p.arena_lo + p.arena_hi)
    half = 0.5 * (p.arena_hi - p.arena_lo)
    return wp.cw_div(r_e - centre, half)


@wp.func
def keepin_violated(off: wp.vec3):
    """Outside the arena box: some component of the normalized offset beyond +-1."""
    return wp.max(wp.max(wp.abs(off[0]), wp.abs(off[1])), wp.abs(off[2])) > 1.0


@wp.func
def hits_ground(r: wp.vec3, p: Params):
    """Below the ground (z < arena_lo.z): the evader crashes (leaving the box elsewhere is keep-in)."""
    return r[2] < p.arena_lo[2]


NUM_FACES = 6
"""The arena box's faces (``face``): the ground last, for the pursuers' safety filter."""


@wp.func
def face(r: wp.vec3, k: int, p: Params):
    """Face k of the arena box seen from r: (the unit normal pointing out of the box through it, r's distance to it).
    k = 0..3: x low, x high, y low, y high; 4: the ceiling; 5: the ground."""
    axis = k // 2
    toward = wp.vec3(0.0)
    if (k % 2 == 0) != (k >= 4):  # a low face: x low, y low, the ground
        toward[axis] = -1.0
        return toward, r[axis] - p.arena_lo[axis]
    toward[axis] = 1.0
    return toward, p.arena_hi[axis] - r[axis]


@wp.func
def bounds_margin(r: wp.vec3, p: Params):
    """Distance from r to the nearest face of the arena box (the ground is its lower face); negative outside."""
    margin = float(1.0e30)
    for k in range(NUM_FACES):
        toward, gap = face(r, k, p)
        margin = wp.min(margin, gap)
    return margin


@wp.func
def out_of_bounds(r: wp.vec3, p: Params):
    """Below the ground (z < arena_lo.z) or outside the arena box."""
    lo = p.arena_lo
    hi = p.arena_hi
    if r[2] < lo[2]:
        return True
    return r[0] < lo[0] or r[0] > hi[0] or r[1] < lo[1] or r[1] > hi[1] or r[2] > hi[2]
