"""Orbital relative dynamics near GEO, as Warp functions (the host-side rules: ``pewarp.dynamics.orbit``).

Frame: Hill / QSW centred on a virtual point on a circular GEO orbit, x radial outward, y along-track,
z orbit normal (DESIGN.md). Units inside kernels: km, s, km/s, float32, always relative to the
reference point.

The truth model is the full two-body relative motion for a circular chief, with the differential
gravity in Battin's cancellation-free form; the agents' internal model (prediction reward) is the
Clohessy-Wiltshire state transition matrix in closed form.
"""

from __future__ import annotations


import warp as wp

from pewarp.dynamics import unit_axis
from pewarp.dynamics.orbit import BOUNDED, CONTROL_TO_SI, IMPULSIVE, NAME, mean_motion  # noqa: F401  (the domain's rules)


@wp.struct
class Params:
    """The orbit's own parameters, read by the functions below (the game's rules are in ``GameParams``)."""

    mean_motion: float  # [rad/s] of the reference point
    mu: float  # [km^3/s^2]
    a_ref: float  # [km] radius of the reference circular orbit
    cone_axis: wp.vec3  # unit axis of the capture cone in the evader's Hill frame (game.cone_axis)
    keepin_radius: float  # [km]


def make_params(cfg: dict) -> Params:
    """Fill ``Params`` from a validated task config (its ``orbit`` section and ``game.cone_axis``)."""
    o = cfg[NAME]
    d = Params()
    d.mean_motion = mean_motion(o)
    d.mu = o["mu"]
    d.a_ref = o["a_ref"]
    d.cone_axis = wp.vec3(*unit_axis(cfg["game"]["cone_axis"]))
    d.keepin_radius = o["keepin_radius"]
    return d


@wp.func
def one_minus_cos(x: float):
    """1 - cos(x) without cancellation for small x."""
    s = wp.sin(0.5 * x)
    return 2.0 * s * s


@wp.func
def sin_minus_x(x: float):
    """sin(x) - x without cancellation for small x (odd Taylor series below |x| < 0.5)."""
    if wp.abs(x) < 0.5:
        x2 = x * x
        return -x * x2 / 6.0 * (1.0 - x2 / 20.0 * (1.0 - x2 / 42.0 * (1.0 - x2 / 72.0)))
    return wp.sin(x) - x


@wp.func
def cw_stm_apply(r: wp.vec3, v: wp.vec3, t: float, n: float):
    """Propagate a relative state (r, v) by t seconds with the CW state transition matrix.

    Returns the pair (r(t), v(t)). Closed form of DESIGN.md (x radial, y along-track, z normal).
    """
    nt = n * t
    c = wp.cos(nt)
    s = wp.sin(nt)
    omc = one_minus_cos(nt)  # 1 - c
    smx = sin_minus_x(nt)  # s - nt
    inv_n = 1.0 / n
    x = r[0]
    y = r[1]
    z = r[2]
    vx = v[0]
    vy = v[1]
    vz = v[2]
    # Phi_rr r + Phi_rv v
    rx = (1.0 + 3.0 * omc) * x + (s * inv_n) * vx + (2.0 * omc * inv_n) * vy
    ry = 6.0 * smx * x + y - (2.0 * omc * inv_n) * vx + ((4.0 * smx + nt) * inv_n) * vy
    rz = c * z + (s * inv_n) * vz
    # Phi_vr r + Phi_vv v
    wx = 3.0 * n * s * x + c * vx + 2.0 * s * vy
    wy = -6.0 * n * omc * x - 2.0 * s * vx + (1.0 - 4.0 * omc) * vy
    wz = -n * s * z + c * vz
    return wp.vec3(rx, ry, rz), wp.vec3(wx, wy, wz)


@wp.func
def cw_accel(r: wp.vec3, v: wp.vec3, n: float):
    """Acceleration of the linear CW model: (3n^2 x + 2n y', -2n x', -n^2 z)."""
    return wp.vec3(3.0 * n * n * r[0] + 2.0 * n * v[1], -2.0 * n * v[0], -n * n * r[2])


@wp.func
def nonlinear_accel(r: wp.vec3, v: wp.vec3, n: float, mu: float, a: float):
    """Exact relative two-body acceleration in the rotating Hill frame of a circular chief of radius a.

    x'' = 2n y' + n^2 x + dg_x, y'' = -2n x' + n^2 y + dg_y, z'' = dg_z with the differential gravity
    dg = -mu/r_d^3 (rho - f(q) r_c), q = rho.(2 r_c + rho)/a^2, f(q) = q(3+3q+q^2)/(1+(1+q)^1.5).
    """
    q = (2.0 * r[0] + wp.dot(r, r) / a) / a
    opq = 1.0 + q
    sq = wp.sqrt(opq)
    f = q * (3.0 + 3.0 * q + q * q) / (1.0 + opq * sq)
    rd3 = a * a * a * opq * sq  # |r_c + rho|^3 = a^3 (1+q)^1.5
    k = -mu / rd3
    dg = wp.vec3(k * (r[0] - f * a), k * r[1], k * r[2])
    return wp.vec3(
        2.0 * n * v[1] + n * n * r[0] + dg[0],
        -2.0 * n * v[0] + n * n * r[1] + dg[1],
        dg[2],
    )


@wp.func
def rk4_step(r: wp.vec3, v: wp.vec3, w: wp.vec3, h: float, n: float, mu: float, a: float):
    """One classical RK4 step of the nonlinear relative motion with a constant extra acceleration w."""
    a1 = nonlinear_accel(r, v, n, mu, a) + w
    r2 = r + (0.5 * h) * v
    v2 = v + (0.5 * h) * a1
    a2 = nonlinear_accel(r2, v2, n, mu, a) + w
    r3 = r + (0.5 * h) * v2
    v3 = v + (0.5 * h) * a2
    a3 = nonlinear_accel(r3, v3, n, mu, a) + w
    r4 = r + h * v3
    v4 = v + h * a3
    a4 = nonlinear_accel(r4, v4, n, mu, a) + w
    rn = r + (h / 6.0) * (v + 2.0 * v2 + 2.0 * v3 + v4)
    vn = v + (h / 6.0) * (a1 + 2.0 * a2 + 2.0 * a3 + a4)
    return rn, vn


# ---- the domain interface used by the generic game kernels (pewarp/game/kernels.py) ----


@wp.func
def begin_decision(v: wp.vec3, u: wp.vec3, p: Params):
    """Impulsive control: the clipped delta-v u [km/s] is added at the start of the interval."""
    return v + u


@wp.func
def substep(r: wp.vec3, v: wp.vec3, u: wp.vec3, w: wp.vec3, h: float, evader: int, p: Params):
    """Truth propagation over one substep h [s] (the impulse u was applied in begin_decision; evader unused)."""
    return rk4_step(r, v, w, h, p.mean_motion, p.mu, p.a_ref)


@wp.func
def predict(r: wp.vec3, v: wp.vec3, tp: float, p: Params):
    """Zero-control prediction of a relative position over tp [s] with the CW STM."""
    rp, vp = cw_stm_apply(r, v, tp, p.mean_motion)
    return rp


@wp.func
def cone_axis(v_e: wp.vec3, p: Params):
    """The capture cone's axis is fixed in the evader's Hill frame (default +x, radial outward)."""
    return p.cone_axis


@wp.func
def cone_half_angle(v_e: wp.vec3, theta: float, p: Params):
    """The capture cone's half-angle [rad]: theta (the axis is fixed in the Hill frame, whatever the evader's speed)."""
    return theta


@wp.func
def initial_velocity(r: wp.vec3, p: Params):
    """A closed (non-drifting) CW relative orbit: y'(0) = -2n x(0), x'(0) = z'(0) = 0."""
    return wp.vec3(0.0, -2.0 * p.mean_motion * r[0], 0.0)


@wp.func
def keepin_offset(r_e: wp.vec3, r_ref: wp.vec3, p: Params):
    """Evader offset from its unforced reference trajectory, in units of the keep-in radius."""
    return (r_e - r_ref) / p.keepin_radius


@wp.func
def keepin_violated(off: wp.vec3):
    """Outside the keep-in sphere."""
    return wp.length_sq(off) > 1.0


@wp.func
def out_of_bounds(r: wp.vec3, p: Params):
    """No ground or walls in orbit."""
    return False


@wp.func
def bounds_margin(r: wp.vec3, p: Params):
    """No walls in orbit: an unbounded margin."""
    return 1.0e30


@wp.func
def hits_ground(r: wp.vec3, p: Params):
    """No ground in orbit."""
    return False
