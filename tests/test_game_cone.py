"""The capture cone (``in_cone``, ``angle_between`` of ``pewarp.game.kernels``) on a hand-checked table."""

from __future__ import annotations

import math

import numpy as np
import warp as wp

from pewarp.game import kernels as K


@wp.kernel
def _cone_kernel(r: wp.array(dtype=wp.vec3), u: wp.array(dtype=wp.vec3), L: float, theta: float, d_min: float,
                 inside: wp.array(dtype=wp.int32), angle: wp.array(dtype=float)):
    i = wp.tid()
    inside[i] = wp.where(K.in_cone(r[i], u[i], L, theta, d_min), 1, 0)
    angle[i] = K.angle_between(r[i], u[i])


def _deg(d: float) -> float:
    return math.radians(d)


def _at(dist: float, angle_deg: float, axis=(1.0, 0.0, 0.0)):
    """A point at a distance and angle from the axis (rotated towards +y, or +x for an axis along y/z)."""
    u = np.asarray(axis, float)
    u /= np.linalg.norm(u)
    side = np.array([0.0, 1.0, 0.0]) if abs(u[1]) < 0.9 else np.array([1.0, 0.0, 0.0])
    side = side - side.dot(u) * u
    side /= np.linalg.norm(side)
    a = _deg(angle_deg)
    return dist * (math.cos(a) * u + math.sin(a) * side)


L, THETA, D_MIN = 50.0, _deg(30.0), 1.0  # the final cone of the orbital game, d_safe_pe 1 km
XAX = (1.0, 0.0, 0.0)
DIAG = (1.0 / math.sqrt(2.0), 0.0, 1.0 / math.sqrt(2.0))
# (point r_tp, cone axis u, inside?, angle [rad]); the expected values are written by hand
TABLE = [
    ((10.0, 0.0, 0.0), XAX, True, 0.0),  # on the axis
    ((49.9, 0.0, 0.0), XAX, True, 0.0),  # on the axis, just inside L
    ((50.0, 0.0, 0.0), XAX, True, 0.0),  # exactly L (inclusive)
    ((50.1, 0.0, 0.0), XAX, False, 0.0),  # beyond L
    ((200.0, 0.0, 0.0), XAX, False, 0.0),  # far beyond L
    (tuple(_at(20.0, 29.5)), XAX, True, _deg(29.5)),  # just inside the half-angle
    (tuple(_at(20.0, 30.5)), XAX, False, _deg(30.5)),  # just outside the half-angle
    (tuple(_at(49.0, 29.0)), XAX, True, _deg(29.0)),  # the far rim, inside
    (tuple(_at(51.0, 10.0)), XAX, False, _deg(10.0)),  # inside the angle, beyond L
    ((0.0, 10.0, 0.0), XAX, False, math.pi / 2),  # beside the evader
    ((-10.0, 0.0, 0.0), XAX, False, math.pi),  # behind the evader
    ((0.5, 0.0, 0.0), XAX, False, 0.0),  # on the axis, inside d_safe
    ((0.0, 0.0, 0.0), XAX, False, 0.0),  # rho = 0: not inside, angle finite
    ((1.5, 0.0, 0.0), XAX, True, 0.0),  # just outside d_safe
    ((30.0, 0.0, 30.0), DIAG, True, 0.0),  # a tilted axis
    ((30.0, 0.0, 0.0), DIAG, False, math.pi / 4),  # 45 deg from the tilted axis
    ((0.0, 0.0, 40.0), (0.0, 0.0, 1.0), True, 0.0),  # axis +z
    ((0.0, 0.0, 40.0), XAX, False, math.pi / 2),  # same point, axis +x
    ((1e-7, 0.0, 0.0), XAX, False, 0.0),  # tiny offset: finite
]


def test_cone_table(device):
    r = np.array([row[0] for row in TABLE], np.float32)
    u = np.array([row[1] for row in TABLE], np.float32)
    inside = wp.zeros(len(TABLE), dtype=wp.int32, device=device)
    angle = wp.zeros(len(TABLE), dtype=float, device=device)
    wp.launch(_cone_kernel, len(TABLE), inputs=[wp.array(r, dtype=wp.vec3, device=device),
                                                wp.array(u, dtype=wp.vec3, device=device), L, THETA, D_MIN],
              outputs=[inside, angle], device=device)
    got_in, got_angle = inside.numpy(), angle.numpy()
    assert np.all(np.isfinite(got_angle))
    for k, (pt, ax, want_in, want_angle) in enumerate(TABLE):
        assert bool(got_in[k]) == want_in, f"row {k}: r={pt} u={ax}: in_cone={bool(got_in[k])}, expected {want_in}"
        assert abs(got_angle[k] - want_angle) < 2e-4, f"row {k}: angle {got_angle[k]} expected {want_angle}"
