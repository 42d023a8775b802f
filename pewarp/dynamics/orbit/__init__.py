"""The orbital domain's host-side rules: units, control, keep-in zone and cone axis outside the kernels.

NumPy only (no Warp), so that the exported-policy runtime (``pewarp.inference``), the exporter, evaluation and
the scripted opponents read the domain's facts from here; the Warp functions the game kernels are built from
are in ``pewarp.dynamics.orbit.funcs``. Frame: Hill / QSW of a virtual point on a circular GEO orbit (x radial
outward, y along-track, z orbit normal); kernel units km, s, km/s.
"""

from __future__ import annotations

import math

import numpy as np

from pewarp.fields import F

NAME = "orbit"
MU_EARTH = 398600.4418
"""[km^3/s^2] Earth's gravitational parameter."""
R_GEO = 42164.17
"""[km] radius of the geostationary orbit."""
CONFIG = {
    "keepin_radius": F("float", 100.0, 1e-6, 1e6, doc="l [km]"),
    "mu": F("float", MU_EARTH, 1.0, 1e12, doc="[km^3/s^2]"),
    "a_ref": F("float", R_GEO, 1.0, 1e9, doc="[km] radius of the reference circular orbit"),
}
"""The domain's config section (``orbit:`` in a task file), in the schema's terms (``pewarp.fields.Field``)."""
CONTROL_TO_SI = 1000.0
"""Kernel control units (km/s of delta-v) to the configured unit (m/s)."""
IMPULSIVE = True
"""The control is an impulsive delta-v applied at each decision."""
BOUNDED = False
"""Only the evader has a keep-in zone; the pursuers fly free."""
UNITS = {"distance": "km", "velocity": "km/s", "time": "s", "control": "m/s", "control_kernel": "km/s"}
"""Units of the kernel state and of the configured control."""
REFERENCE_PURSUER = "cw"
"""The scripted pursuer ``ref:guidance`` stands for (``pewarp.opponents.REFERENCE``): CW two-impulse guidance."""
ZONE_MOVES = True
"""The keep-in zone moves with the evader's unforced reference trajectory, whose velocity is not observed."""
AXIS_DESCRIPTION = "unit cone axis in the evader frame (fixed: game.cone_axis)"


def mean_motion(section: dict) -> float:
    """[rad/s] of the reference point's circular orbit, sqrt(mu / a^3), of the ``orbit`` section's values."""
    return math.sqrt(section["mu"] / section["a_ref"] ** 3)


def contract(cfg: dict) -> dict:
    """The domain's part of an exported policy's game section (``pewarp.export.game_section``): its config section."""
    return dict(cfg[NAME])


def keepin_scale(game: dict) -> tuple[list[float], None]:
    """Per axis, the keep-in offset's scale, and no fixed centre: offset = (r_e - r_ref) / scale, r_ref the
    evader's unforced reference position. ``game``: a contract's game section (``pewarp.export.game_section``)."""
    r = float(game["keepin_radius"])
    return [r, r, r], None


def keepin_offset(r_e: np.ndarray, r_ref: np.ndarray | None, game: dict) -> np.ndarray:
    """The evader's keep-in offset [G, 3] in float32, as the kernel's ``keepin_offset``."""
    if r_ref is None:
        raise ValueError("orbit tasks need ref_pos, the evader's unforced reference position [G, 3] or [3]")
    rp = np.broadcast_to(np.asarray(r_ref, dtype=np.float32).reshape(-1, 3), r_e.shape)
    return (r_e - rp) / np.float32(game["keepin_radius"])


def keepin_description(axis: str) -> str:
    return f"evader position minus its unforced reference position, {axis}, over the keep-in radius"


def cone_axis(v_e: np.ndarray, game: dict) -> np.ndarray:
    """The capture cone's unit axis per row of ``v_e`` [..., 3]: fixed in the evader's Hill frame (``game``: a
    contract's game section, its unit ``cone_axis``)."""
    fixed = np.asarray(game["cone_axis"], dtype=v_e.dtype)
    return np.broadcast_to(fixed, v_e.shape).copy()


def action_description(u_max: float) -> dict:
    """What an action means, for the exported policy's contract (``pewarp.export.action_section``)."""
    return {"kind": "delta_v", "unit": "m/s", "unit_to_kernel_divisor": CONTROL_TO_SI,
            "frame": "Hill/QSW of the reference orbit: x radial outward, y along-track, z orbit normal",
            "meaning": f"impulsive delta-v added to the agent's velocity at the start of each decision: "
                       f"dv = dv_max * a (dv_max = {u_max} m/s), scaled down to norm dv_max if longer; "
                       f"NaN/inf actions apply zero"}


def flee_zone(cfg: dict) -> dict:
    """The keep-in zone as a scripted evader steers inside it (``pewarp.opponents.flee_evader``): ``half``, kernel
    distance per unit of offset; ``box``, a box (per-axis margins) rather than a sphere; ``u_max``, the evader's
    authority in kernel units; ``speed``, the default flee speed."""
    u_max = cfg["game"]["evader_u_max"] / CONTROL_TO_SI  # km/s per decision
    return {"half": [float(cfg[NAME]["keepin_radius"])] * 3, "box": False, "u_max": u_max, "speed": 4.0 * u_max}


def config_problem(cfg: dict) -> tuple[str, str] | None:
    """The domain's own check of a task config: (dotted key, what is wrong), or None when it holds."""
    return None
