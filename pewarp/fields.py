"""A task config's schema entry, ``Field``: the one type both the shared schema (``pewarp.config``) and each domain's
own section (``CONFIG`` in ``pewarp.dynamics.NAME``) are written in. No imports from the package, so that domains
below the config can use it."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any


@dataclass(frozen=True)
class Field:
    kind: str  # int, float, bool, str, vec3, range2 (two floats lo <= hi), ints (list of int)
    default: Any
    lo: float | None = None
    hi: float | None = None
    choices: tuple | None = None
    doc: str = ""
    hashed_when_set: bool = False  # added after runs were made: hashed only where it departs from its default


F = Field
