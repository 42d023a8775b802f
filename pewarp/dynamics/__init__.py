"""Dynamics, one package per domain.

A domain package ``pewarp.dynamics.NAME`` holds its host-side rules in ``__init__`` (NumPy only; ``get_rules``),
among them its config section ``CONFIG`` (the task file's ``NAME:`` section), and its Warp functions in ``funcs``
(``get_domain``), among them its parameter struct ``Params`` and ``make_params(cfg)``, each function taking that
struct; the generic game kernels (``pewarp.game.kernels``) are built from them. ``RULES_REQUIRED`` and
``FUNCS_REQUIRED`` below are the one list of that interface. Dynamics import nothing from the game; the shared code
asks a domain's flags and functions, never its name.

The built-in domains are ``orbit`` and ``drone``. Another package laid out the same way (its rules in its
``__init__``, its Warp functions in its ``.funcs``) joins them with ``register_domain(name, package)``, after
which ``get_domain``/``get_rules``, ``DOMAINS`` (a live view) and the config's ``domain`` field accept ``name``.
Registration lives in the process that makes it: a run or checkpoint of a registered domain is loaded again only
where the same registration has been made first. A process that cannot call ``register_domain`` itself (the
command-line tools, torchrun's workers) is given its domains by the environment variable ``PEWARP_DOMAINS``,
``NAME=PACKAGE[,NAME=PACKAGE...]`` (the package importable there), registered at the first look-up.
"""

from __future__ import annotations

import importlib
import math
import os
import re
from collections.abc import Sequence

_BUILTIN = {"orbit": "pewarp.dynamics.orbit", "drone": "pewarp.dynamics.drone"}
_REGISTERED: dict[str, str] = {}

RULES_REQUIRED = ("NAME", "CONTROL_TO_SI", "IMPULSIVE", "BOUNDED", "UNITS", "REFERENCE_PURSUER", "ZONE_MOVES",
                  "AXIS_DESCRIPTION", "CONFIG", "contract", "keepin_scale", "keepin_offset", "keepin_description",
                  "cone_axis", "action_description", "flee_zone", "config_problem")
"""What a domain's rules module must define. Optional, asked for by the scripted laws that need them:
``mean_motion(section)`` (CW guidance: relative motion about a circular orbit) and ``pursuit_limits(cfg)`` (pure
pursuit: the speed limit and the arena)."""
FUNCS_REQUIRED = ("NAME", "Params", "make_params", "begin_decision", "substep", "predict", "cone_axis",
                  "cone_half_angle", "initial_velocity", "keepin_offset", "keepin_violated", "out_of_bounds", "hits_ground",
                  "bounds_margin")
"""What a domain's Warp-function module must define (``out_of_bounds`` ends a pursuer, ``hits_ground`` the evader;
``bounds_margin`` is a pursuer's distance to where ``out_of_bounds`` begins, for the clearance reward)."""


_ENV = "PEWARP_DOMAINS"
_env_done = False


def _load_env() -> None:
    """Register the domains named by ``PEWARP_DOMAINS`` (once; a bad entry raises at every look-up until fixed)."""
    global _env_done
    if _env_done:
        return
    _env_done = True
    try:
        for item in filter(None, (x.strip() for x in os.environ.get(_ENV, "").split(","))):
            name, sep, package = item.partition("=")
            if not sep or not package.strip():
                raise ValueError(f"{_ENV}: entry {item!r}: expected NAME=PACKAGE")
            register_domain(name.strip(), package.strip())
    except Exception:
        _env_done = False
        raise


def domains() -> tuple[str, ...]:
    """Every domain known now: the built-in ones, then the registered ones in registration order."""
    _load_env()
    return tuple(_BUILTIN) + tuple(_REGISTERED)


class _DomainNames(Sequence):
    """A live, read-only view of ``domains()``: membership, iteration and ``join`` see registrations made later
    (the config schema holds this object as the ``domain`` field's choices)."""

    def __getitem__(self, i):
        return domains()[i]

    def __len__(self) -> int:
        return len(domains())

    def __contains__(self, name) -> bool:
        _load_env()
        return name in _BUILTIN or name in _REGISTERED

    def __eq__(self, other) -> bool:
        return tuple(self) == (tuple(other) if isinstance(other, (tuple, list, _DomainNames)) else other)

    __hash__ = object.__hash__

    def __repr__(self) -> str:
        return repr(domains())


DOMAINS = _DomainNames()
"""The known domains (a live view of ``domains()``)."""


def register_domain(name: str, package: str) -> None:
    """Make the domain package ``package`` (a dotted module name: its rules in its ``__init__``, its Warp
    functions in ``package.funcs``) known as ``name``. Its rules are imported and checked now (``NAME`` must equal
    ``name``, every name of ``RULES_REQUIRED`` must be there); the Warp functions are imported when first asked for.
    Registering the same package again is a no-op; a built-in name or a name taken by another package is refused."""
    if not isinstance(name, str) or not re.fullmatch(r"[a-z][a-z0-9_]*", name):
        raise ValueError(f"domain name {name!r}: expected lower-case letters, digits and '_', starting with a letter")
    if name in _BUILTIN:
        raise ValueError(f"domain '{name}' is built in and cannot be registered again")
    if _REGISTERED.get(name, package) != package:
        raise ValueError(f"domain '{name}' is already registered to {_REGISTERED[name]}, not {package}")
    rules = importlib.import_module(package)
    missing = [k for k in RULES_REQUIRED if not hasattr(rules, k)]
    if missing:
        raise ValueError(f"domain package {package}: its rules lack {', '.join(missing)}")
    if rules.NAME != name:
        raise ValueError(f"domain package {package}: its NAME is '{rules.NAME}', registered as '{name}'")
    _REGISTERED[name] = package


def unregister_domain(name: str) -> None:
    """Forget a registered domain (tests); built-in domains stay."""
    if name in _BUILTIN:
        raise ValueError(f"domain '{name}' is built in and cannot be unregistered")
    _REGISTERED.pop(name, None)


def _package(name: str) -> str:
    _load_env()
    pkg = _BUILTIN.get(name) or _REGISTERED.get(name)
    if pkg is None:
        raise ValueError(f"unknown domain '{name}': valid domains are {', '.join(domains())}")
    return pkg


def unit_axis(axis) -> tuple[float, float, float]:
    """A configured axis (``game.cone_axis``) scaled to unit length, in float64 (the domains' ``make_params``)."""
    norm = math.sqrt(sum(c * c for c in axis))
    return tuple(c / norm for c in axis)


def circular_orbit(rules) -> bool:
    """Whether a domain (its rules module) is relative motion about a circular orbit, the capability that CW
    guidance, the float64 reference and the torch step need: it defines ``mean_motion(section)``."""
    return callable(getattr(rules, "mean_motion", None))


def get_domain(name: str):
    """The Warp-function module of a domain (``pewarp.dynamics.NAME.funcs``, or ``PACKAGE.funcs`` if registered)."""
    funcs = importlib.import_module(f"{_package(name)}.funcs")
    missing = [k for k in FUNCS_REQUIRED if not hasattr(funcs, k)]
    if missing:
        raise ValueError(f"domain package {_package(name)}: its funcs lack {', '.join(missing)}")
    return funcs


def get_rules(name: str):
    """The host-side rules of a domain (``pewarp.dynamics.NAME``, or the registered package; NumPy only)."""
    return importlib.import_module(_package(name))
