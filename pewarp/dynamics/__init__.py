"""Dynamics, one module per domain, each exposing the same Warp-function interface.

A domain module provides ``NAME`` and the ``@wp.func``s ``begin_decision``, ``substep``, ``predict``,
``cone_axis``, ``initial_velocity``, ``keepin_offset``, ``keepin_violated``, ``out_of_bounds`` (pursuers)
and ``hits_ground`` (evader);
the generic game kernels (``pewarp.game.kernels``) are built from them.
"""

from __future__ import annotations

import importlib

DOMAINS = ("orbit", "drone")


def get_domain(name: str):
    """Return the dynamics module of a domain by name."""
    if name not in DOMAINS:
        raise ValueError(f"unknown domain '{name}': valid domains are {', '.join(DOMAINS)}")
    return importlib.import_module(f"pewarp.dynamics.{name}")
