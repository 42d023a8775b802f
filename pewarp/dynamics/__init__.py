"""Dynamics, one package per domain.

A domain package ``pewarp.dynamics.NAME`` holds its host-side rules in ``__init__`` (NumPy only: ``NAME``,
``CONTROL_TO_SI``, ``IMPULSIVE``, ``BOUNDED``, ``UNITS``, ``REFERENCE_PURSUER``, ``ZONE_MOVES``, ``keepin_scale``,
``keepin_offset``, ``cone_axis``, ``action_description``, ``flee_zone``; ``get_rules``) and its Warp functions in
``funcs`` (``get_domain``): ``begin_decision``, ``substep``, ``predict``, ``cone_axis``, ``initial_velocity``,
``keepin_offset``, ``keepin_violated``, ``out_of_bounds`` (pursuers) and ``hits_ground`` (evader), from which
the generic game kernels (``pewarp.game.kernels``) are built.
"""

from __future__ import annotations

import importlib

DOMAINS = ("orbit", "drone")


def _check(name: str) -> None:
    if name not in DOMAINS:
        raise ValueError(f"unknown domain '{name}': valid domains are {', '.join(DOMAINS)}")


def get_domain(name: str):
    """The Warp-function module of a domain (``pewarp.dynamics.NAME.funcs``)."""
    _check(name)
    return importlib.import_module(f"pewarp.dynamics.{name}.funcs")


def get_rules(name: str):
    """The host-side rules of a domain (``pewarp.dynamics.NAME``, NumPy only)."""
    _check(name)
    return importlib.import_module(f"pewarp.dynamics.{name}")
