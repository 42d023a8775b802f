"""A test-only toy domain: a planar double integrator, registered through ``pewarp.dynamics.register_domain``.

It exists to show that a domain is one package: these host-side rules (NumPy only) and the Warp functions in
``funcs`` are everything the toy adds; the game kernels, engine, self-play, evaluation and export are shared.
``tests/test_toy_domain.py`` registers it as ``toy`` (package ``toy_domain``; ``tests/`` is on ``sys.path`` under
pytest) and trains, evaluates and exports ``tests/toy_2v1.yaml``.

Physics: point masses in the x-y plane of a fixed frame, z held at the arena's mid-plane
(``(arena_lo.z + arena_hi.z) / 2``); the control is an acceleration [m/s^2] held over the decision, of which
only the x-y part acts (see ``funcs``); a speed limit; a box arena whose walls end the game (a pursuer crashes,
the evader leaves its keep-in zone). There is no ground: the evader never crashes on its own.

Its parameters are its own: the ``toy:`` section of a task file (``CONFIG`` below: speed limits, arena, the cone
axis's fallback speed), read into the drone's ``Params`` struct by ``funcs.make_params`` (the toy builds on the
drone's point-mass pieces, so it shares their parameter struct, filled from its own section). Nothing in ``pewarp/``
names the toy: the shared code asks the rules below (``contract``, ``flee_zone``, ``pursuit_limits``, ...).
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


# the box arena's rules are the drone's: shared, not copied (a domain may build on another's pieces), each reading the
# toy's own section
from pewarp.dynamics import drone as _drone  # noqa: E402
from pewarp.dynamics.drone import UNITS, cone_axis, keepin_description, keepin_offset, keepin_scale  # noqa: E402,F401

CONFIG = {k: f for k, f in _drone.CONFIG.items() if k != "evader_net"}
"""The toy's config section (``toy:``): the drone's speed, arena and cone-axis keys, without the net."""


def contract(cfg: dict) -> dict:
    return _drone.contract(cfg, NAME)


def flee_zone(cfg: dict) -> dict:
    return _drone.flee_zone(cfg, NAME)


def pursuit_limits(cfg: dict):
    return _drone.pursuit_limits(cfg, NAME)


def action_description(u_max: float) -> dict:
    return {"kind": "acceleration", "unit": "m/s^2", "unit_to_kernel_divisor": CONTROL_TO_SI,
            "frame": "fixed frame, motion in the x-y plane (the z component is ignored)",
            "meaning": f"acceleration command held over the decision interval: acc = a_max * a (a_max = {u_max} "
                       f"m/s^2), scaled down to norm a_max if longer, then its z part dropped; NaN/inf apply zero"}


def config_problem(cfg: dict) -> tuple[str, str] | None:
    bad = _drone.config_problem(cfg, NAME)
    if bad is not None:
        return bad
    if abs(cfg["game"]["cone_axis"][2]) > 0.0:
        return "game.cone_axis", "the toy is planar: the fallback cone axis must lie in the x-y plane"
    return None
