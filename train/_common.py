"""What the command-line tools in train/ share: argument types.

The tools import it as ``train._common`` after putting the repository root on ``sys.path`` (as each does
for ``pewarp``), so that ``python train/X.py`` runs from a clean clone. Nothing heavy is imported at module
level: ``--help`` stays quick.
"""

from __future__ import annotations

import argparse

from pewarp.config import train_sizes  # noqa: F401  (the tools import it from here)


def int_at_least(minimum: int, what: str):
    """An argparse type: an integer >= ``minimum``; anything else is refused as "expected WHAT, got ..."."""

    def parse(text: str) -> int:
        try:
            v = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected {what}, got {text!r}") from None
        if v < minimum:
            raise argparse.ArgumentTypeError(f"expected {what}, got {v}")
        return v

    return parse


positive_int = int_at_least(1, "a positive integer")
positive_int.__name__ = "positive_int"
non_negative_int = int_at_least(0, "a non-negative integer")
non_negative_int.__name__ = "non_negative_int"
