"""A test-only toy domain: a planar double integrator, registered through ``pewarp.dynamics.register_domain``.

It exists to show that a domain is one package: these host-side rules (NumPy only) and the Warp functions in
``funcs`` are everything the toy adds; the game kernels, engine, self-play, evaluation and export are shared.
``tests/test_toy_domain.py`` registers it as ``toy`` (package ``toy_domain``; ``tests/`` is on ``sys.path`` under
pytest) and trains, evaluates and exports ``tests/toy_2v1.yaml``.

Physics: point masses in the x-y plane of a fixed frame, z held at the arena's mid-plane
(``(arena_lo.z + arena_hi.z) / 2``); the control is an acceleration [m/s^2] held over the decision, of which
only the x-y part acts (see ``funcs``); a speed limit; a box arena whose walls end the game (a pursuer crashes,
the evader leaves its keep-in zone). There is no ground: the evader never crashes on its own.

The coupling that remains: the toy has no config section of its own. It reuses the drone's ``GameParams``
fields and schema keys (``drone.speed_max``, ``drone.evader_speed_max``, ``drone.arena_lo``/``arena_hi``,
``drone.axis_min_speed``), so its task file sets them in the ``drone:`` section, and the shared code that reads
``cfg["drone"]`` (``pewarp.export.game_section``, ``pewarp.evaluate`` for the cone axis, the scripted pure
pursuit) reads the toy's values from there. A domain with parameters of its own would need the schema and
``GameParams`` to grow per-domain sections, which is shared code.
"""

from __future__ import annotations

NAME = "toy"
CONTROL_TO_SI = 1.0
"""Kernel control units (m/s^2) to the configured unit (m/s^2)."""
IMPULSIVE = False
"""The control is an acceleration held over the decision interval."""
BOUNDED = True
"""Every agent is confined to the arena box: each observation row carries its own arena offset."""
REFERENCE_PURSUER = "pursuit"
"""``ref:guidance`` is pure pursuit (it needs only an acceleration control in a fixed frame)."""
ZONE_MOVES = False
"""The keep-in zone is the fixed arena."""
AXIS_DESCRIPTION = "unit cone axis: minus the evader's velocity direction, game.cone_axis below axis_min_speed"


# the box arena's rules are the drone's: shared, not copied (a domain may build on another's pieces)
from pewarp.dynamics.drone import (  # noqa: E402,F401
    UNITS, cone_axis, flee_zone, keepin_description, keepin_offset, keepin_scale)
from pewarp.dynamics.drone import config_problem as _drone_config_problem  # noqa: E402


def action_description(u_max: float) -> dict:
    return {"kind": "acceleration", "unit": "m/s^2", "unit_to_kernel_divisor": CONTROL_TO_SI,
            "frame": "fixed frame, motion in the x-y plane (the z component is ignored)",
            "meaning": f"acceleration command held over the decision interval: acc = a_max * a (a_max = {u_max} "
                       f"m/s^2), scaled down to norm a_max if longer, then its z part dropped; NaN/inf apply zero"}


def config_problem(cfg: dict) -> tuple[str, str] | None:
    bad = _drone_config_problem(cfg)
    if bad is not None:
        return bad
    if abs(cfg["game"]["cone_axis"][2]) > 0.0:
        return "game.cone_axis", "the toy is planar: the fallback cone axis must lie in the x-y plane"
    return None
