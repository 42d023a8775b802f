"""The references by name (``REFERENCE``) and their specs ``ref:NAME(key=value,...)*K``: parsed, checked, made."""

from __future__ import annotations

import inspect
import re


from pewarp.dynamics import get_rules

from pewarp.opponents.common import Policy
from pewarp.opponents.charge import charge_evader
from pewarp.opponents.cw import cw_guidance_pursuer
from pewarp.opponents.flee import flee_evader, idle
from pewarp.opponents.pursuit import pure_pursuit_pursuer


def reference_pursuer(cfg: dict, **params) -> Policy:
    """The domain's reference pursuer (``pewarp.dynamics.NAME.REFERENCE_PURSUER``): CW guidance (orbit) or pure
    pursuit (drone), with that law's keyword ``params``."""
    return REFERENCE[get_rules(cfg["domain"]).REFERENCE_PURSUER][1](cfg, **params)


REFERENCE = {
    # name: (side or None for both, maker)
    "guidance": ("pursuer", reference_pursuer),
    "cw": ("pursuer", cw_guidance_pursuer),
    "pursuit": ("pursuer", pure_pursuit_pursuer),
    "flee": ("evader", flee_evader),
    "heuristic": ("evader", flee_evader),
    "charge": ("evader", charge_evader),
    "idle": (None, idle),
}


def make_reference(name: str, side: str, cfg: dict, **params) -> Policy:
    """A reference policy by name (``guidance``, ``cw``, ``pursuit``, ``flee``/``heuristic``, ``charge``, ``idle``);
    ``params`` are its maker's keyword arguments (``reference_spec`` checks them)."""
    if name not in REFERENCE:
        raise ValueError(f"unknown reference policy '{name}': valid are {', '.join(REFERENCE)}")
    for_side, maker = REFERENCE[name]
    if for_side is not None and for_side != side:
        raise ValueError(f"reference policy '{name}' plays the {for_side}, not the {side}")
    return maker(cfg, **params)


_SPEC = re.compile(r"^ref:([A-Za-z_]+)(?:\(([^()]*)\))?(?:\*([0-9.eE+-]+))?$")


def reference_spec(text: str) -> tuple[str, dict, float | None]:
    """Parse a reference spec: ``ref:NAME``, ``ref:NAME(key=value, ...)`` (the maker's numeric, boolean or word keyword
    arguments: another parameterization of the law) and either with ``*K`` (its actions scaled by K in (0, 1], a
    weaker law). Returns (name, params, K or None); a bad spec is a ValueError naming what is wrong."""
    m = _SPEC.match(text.replace(" ", ""))
    if not m:
        raise ValueError(f"{text}: not a reference spec (ref:NAME, ref:NAME(key=value,...), ref:NAME*K)")
    name, body, k = m.group(1), m.group(2), m.group(3)
    if name not in REFERENCE:
        raise ValueError(f"unknown reference policy '{name}': valid are {', '.join(REFERENCE)}")
    params: dict = {}
    if body:
        sig = inspect.signature(REFERENCE[name][1]).parameters
        for item in body.split(","):
            key, eq, val = item.partition("=")
            forwards = any(p.kind is inspect.Parameter.VAR_KEYWORD for p in sig.values())
            if not eq or key == "cfg" or not (key in sig or forwards):
                known = [p for p in sig if p != "cfg"]
                raise ValueError(f"{text}: '{item}' is not KEY=VALUE of a parameter of ref:{name} "
                                 f"({', '.join(known) or 'it has none'})")
            default = sig[key].default if key in sig else _guess(val)
            try:
                if isinstance(default, str):
                    if not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*", val):
                        raise ValueError
                    params[key] = val
                elif isinstance(default, bool):
                    if val not in ("true", "false"):
                        raise ValueError
                    params[key] = val == "true"
                elif isinstance(default, int):
                    params[key] = int(val)
                else:
                    params[key] = float(val)
            except ValueError:
                what = ("a word" if isinstance(default, str) else "true or false" if isinstance(default, bool)
                        else "a number")
                raise ValueError(f"{text}: {key}={val} is not a valid value ({what})") from None
    scale = None
    if k is not None:
        try:
            scale = float(k)
        except ValueError:
            scale = float("nan")
        if not 0.0 < scale <= 1.0:
            raise ValueError(f"{text}: the factor K of ref:NAME*K must be in (0, 1], got {k}")
    return name, params, scale


def _guess(text: str):
    """A stand-in default that types a parameter the signature does not list (a maker that forwards its keywords)."""
    if text in ("true", "false"):
        return False
    try:
        int(text)
        return 0
    except ValueError:
        return 0.0


def scaled(fn: Policy, k: float) -> Policy:
    """A policy whose actions are ``k`` times ``fn``'s (a weaker reference); ``reset`` passes through."""

    def act(obs):
        return fn(obs) * k

    if callable(getattr(fn, "reset", None)):
        act.reset = fn.reset
    return act


def reference_from_spec(text: str, side: str, cfg: dict) -> Policy:
    """The policy of a reference spec (``reference_spec``) for ``side``."""
    name, params, k = reference_spec(text)
    try:
        fn = make_reference(name, side, cfg, **params)
    except TypeError as e:  # a keyword the domain's law behind ref:guidance does not take
        raise ValueError(f"{text}: {e}") from None
    return fn if k is None else scaled(fn, k)


def imitation_teacher(cfg: dict) -> Policy:
    """The task's scripted teacher, ``selfplay.imitation_teacher`` (the cloning stage, the teacher loss and the
    residual pursuer's law all fly this one)."""
    return reference_from_spec("ref:" + cfg["selfplay"]["imitation_teacher"], "pursuer", cfg)
