"""The drone domain's host-side rules: units, control, arena and cone axis outside the kernels.

NumPy only (no Warp), so that the exported-policy runtime (``pewarp.inference``), the exporter, evaluation and
the scripted opponents read the domain's facts from here; the Warp functions the game kernels are built from
are in ``pewarp.dynamics.drone.funcs``. Frame: a fixed local frame, x and y horizontal, z up; kernel units m, s,
m/s, m/s^2. The arena box is the evader's keep-in zone and bounds every drone.
"""

from __future__ import annotations

import numpy as np

from pewarp.fields import F

NAME = "drone"
CONFIG = {
    "speed_max": F("float", 10.0, 1e-6, 1e4, doc="[m/s] pursuers' speed limit"),
    "evader_speed_max": F("float", 10.0, 1e-6, 1e4, doc="[m/s] evader's speed limit"),
    "arena_lo": F("vec3", [-200.0, -200.0, 0.0]),
    "arena_hi": F("vec3", [200.0, 200.0, 50.0]),
    "axis_min_speed": F("float", 0.5, 0.0, 1e4, doc="[m/s] below it the cone axis is game.cone_axis"),
    "tail_speed": F("float", 0.0, 0.0, 1e4, hashed_when_set=True,
                    doc="[m/s] below this evader speed the capture cone widens, linearly in the speed, to a sphere at "
                        "rest: half-angle theta + (180 deg - theta)(1 - s / tail_speed) (a slow evader can swing its "
                        "velocity, the cone's axis, round within a decision); 0: the cone keeps theta at every speed"),
    "evader_net": F("bool", False, hashed_when_set=True,
                    doc="the arena's faces (the ground too) stop the evader: a substep that would take it out leaves it "
                        "on the face with its outward velocity zeroed, so it never leaves"),
}
"""The domain's config section (``drone:`` in a task file), in the schema's terms (``pewarp.fields.Field``). The
functions below that read a config take ``section``: a domain built on the drone's pieces passes its own."""
CONTROL_TO_SI = 1.0
"""Kernel control units (m/s^2) to the configured unit (m/s^2)."""
IMPULSIVE = False
"""The control is an acceleration held over the decision interval."""
BOUNDED = True
"""Every drone is confined to the arena box (a pursuer leaving it crashes): each observation row
carries its own arena offset (``keepin_offset`` of its own position)."""
UNITS = {"distance": "m", "velocity": "m/s", "time": "s", "control": "m/s^2", "control_kernel": "m/s^2"}
"""Units of the kernel state and of the configured control."""
REFERENCE_PURSUER = "pursuit"
"""The scripted pursuer ``ref:guidance`` stands for (``pewarp.opponents.REFERENCE``): pure pursuit."""
ZONE_MOVES = False
"""The keep-in zone is the fixed arena: the evader's observed velocity is its velocity relative to the zone."""
AXIS_DESCRIPTION = "unit cone axis: minus the evader's velocity direction, game.cone_axis below axis_min_speed"


def contract(cfg: dict, section: str = NAME) -> dict:
    """The domain's part of an exported policy's game section (``pewarp.export.game_section``): its config section."""
    return dict(cfg[section])


def pursuit_limits(cfg: dict, section: str = NAME) -> tuple[float, list[float], list[float]]:
    """What scripted pure pursuit (``pewarp.opponents.pure_pursuit_pursuer``) flies within: the pursuers' speed limit
    and the arena's corners."""
    d = cfg[section]
    return d["speed_max"], list(d["arena_lo"]), list(d["arena_hi"])


def keepin_scale(game: dict) -> tuple[list[float], list[float]]:
    """Per axis, the keep-in offset's scale and centre: offset = (r - centre) / scale, the arena's half extent
    and centre. ``game``: a contract's game section (``pewarp.export.game_section``)."""
    lo, hi = game["arena_lo"], game["arena_hi"]
    return [0.5 * (hi[i] - lo[i]) for i in range(3)], [0.5 * (lo[i] + hi[i]) for i in range(3)]


def keepin_offset(r: np.ndarray, r_ref: np.ndarray | None, game: dict) -> np.ndarray:
    """The arena offset [..., 3] of positions ``r`` in float32, as the kernel's ``keepin_offset`` (r_ref unused)."""
    lo, hi = (np.asarray(game[k], dtype=np.float32) for k in ("arena_lo", "arena_hi"))
    return (r - np.float32(0.5) * (lo + hi)) / (np.float32(0.5) * (hi - lo))


def keepin_description(axis: str) -> str:
    return f"evader position minus the arena centre, {axis}, over the arena half extent"


def cone_axis(v_e: np.ndarray, game: dict) -> np.ndarray:
    """The capture cone's unit axis per row of ``v_e`` [..., 3], as the kernel's ``cone_axis``: opposite the
    evader's velocity, the fixed unit ``game["cone_axis"]`` where the evader is slower than
    ``game["axis_min_speed"]`` (``game``: a contract's game section)."""
    fixed = np.asarray(game["cone_axis"], dtype=v_e.dtype)
    axis_min_speed = game["axis_min_speed"]
    s = np.linalg.norm(v_e, axis=-1, keepdims=True)
    slow = (s < v_e.dtype.type(axis_min_speed)) | (s <= 0)
    return np.where(slow, fixed, v_e * (v_e.dtype.type(-1.0) / np.where(slow, 1, s)))


def action_description(u_max: float) -> dict:
    """What an action means, for the exported policy's contract (``pewarp.export.action_section``)."""
    return {"kind": "acceleration", "unit": "m/s^2", "unit_to_kernel_divisor": CONTROL_TO_SI,
            "frame": "fixed local frame: x, y horizontal, z up",
            "meaning": f"acceleration command held over the decision interval: acc = a_max * a (a_max = {u_max} "
                       f"m/s^2), scaled down to norm a_max if longer; NaN/inf actions apply zero"}


def flee_zone(cfg: dict, section: str = NAME) -> dict:
    """The keep-in zone as a scripted evader steers inside it (``pewarp.opponents.flee_evader``): ``half``, kernel
    distance per unit of offset; ``box``, a box (per-axis margins); ``u_max``, the evader's authority in kernel
    units; ``speed``, the default flee speed."""
    lo, hi = cfg[section]["arena_lo"], cfg[section]["arena_hi"]
    return {"half": [0.5 * (hi[i] - lo[i]) for i in range(3)], "box": True,
            "u_max": cfg["game"]["evader_u_max"] / CONTROL_TO_SI, "speed": cfg[section]["evader_speed_max"]}


def config_problem(cfg: dict, section: str = NAME) -> tuple[str, str] | None:
    """The domain's own check of a task config: (dotted key, what is wrong), or None when it holds."""
    lo, hi = cfg[section]["arena_lo"], cfg[section]["arena_hi"]
    if any(a >= b for a, b in zip(lo, hi)):
        return f"{section}.arena_hi", f"every component must exceed {section}.arena_lo"
    return None
