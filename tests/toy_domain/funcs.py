"""The toy domain's Warp functions (planar double integrator; host-side rules: ``toy_domain``).

Over a substep h with acceleration a (the clipped command, its z part dropped) and perturbation w (likewise):
v' = limit(v + (a + w) h), r' = r + (v + v') h / 2, which is r + v h + (a + w) h^2 / 2 exactly while the speed
limit does not bind; z is then set to the arena's mid-plane and v'_z to zero. Starts are drawn by the shared
kernels in 3-D balls, so a start off the mid-plane is put on it by the first substep (the task file starts
everyone on it). The speed limits, the arena and the axis fallback speed are the toy's section's, in the drone's ``Params``.
"""

from __future__ import annotations

import warp as wp

from toy_domain import BOUNDED, CONTROL_TO_SI, IMPULSIVE, NAME  # noqa: F401  (the domain's rules)
from pewarp.dynamics.drone import funcs as _drone

# the drone's point-mass pieces, shared rather than copied: the speed limit, the straight-line prediction, the cone
# axis opposite the evader's velocity, starts at rest and the arena offset
Params = _drone.Params


def make_params(cfg: dict) -> Params:
    """The drone's parameter struct, filled from the toy's own section (``toy:``)."""
    return _drone.make_params(cfg, NAME)


limit_speed = _drone.limit_speed
predict = _drone.predict
cone_axis = _drone.cone_axis
cone_half_angle = _drone.cone_half_angle
initial_velocity = _drone.initial_velocity
keepin_offset = _drone.keepin_offset


@wp.func
def planar(v: wp.vec3):
    return wp.vec3(v[0], v[1], 0.0)


@wp.func
def begin_decision(v: wp.vec3, u: wp.vec3, p: Params):
    """No impulse: the acceleration is held over the interval."""
    return v


@wp.func
def substep(r: wp.vec3, v: wp.vec3, u: wp.vec3, w: wp.vec3, h: float, evader: int, p: Params):
    v_max = p.speed_max
    if evader != 0:
        v_max = p.speed_max_e
    v0 = planar(v)
    v1 = limit_speed(v0 + planar(u + w) * h, v_max)
    r1 = r + (v0 + v1) * (0.5 * h)
    z = 0.5 * (p.arena_lo[2] + p.arena_hi[2])
    return wp.vec3(r1[0], r1[1], z), v1


@wp.func
def keepin_violated(off: wp.vec3):
    """Beyond a wall of the box (x or y; z stays on the mid-plane)."""
    return wp.max(wp.abs(off[0]), wp.abs(off[1])) > 1.0


@wp.func
def hits_ground(r: wp.vec3, p: Params):
    """No ground in the plane: the evader never crashes on its own."""
    return r[2] < -1.0e30


@wp.func
def bounds_margin(r: wp.vec3, p: Params):
    """Distance to the nearest edge of the plane's box."""
    return wp.min(wp.min(r[0] - p.arena_lo[0], r[1] - p.arena_lo[1]), wp.min(p.arena_hi[0] - r[0], p.arena_hi[1] - r[1]))


@wp.func
def out_of_bounds(r: wp.vec3, p: Params):
    lo = p.arena_lo
    hi = p.arena_hi
    return r[0] < lo[0] or r[0] > hi[0] or r[1] < lo[1] or r[1] > hi[1]
