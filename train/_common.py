"""What the command-line tools in train/ share: argument types and the evaluation task of a match-up.

The tools import it as ``train._common`` after putting the repository root on ``sys.path`` (as each does
for ``pewarp``), so that ``python train/X.py`` runs from a clean clone. Nothing heavy is imported at module
level: ``--help`` stays quick.
"""

from __future__ import annotations

import argparse
import os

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


def evaluation_config(task: str | None, preset: str | None, overrides, specs) -> dict:
    """The evaluation config of a match-up (``pewarp.evaluate.eval_config`` with the ``--set`` ``overrides``) of
    ``--task`` (with ``--preset``) or, without one, of the first run or checkpoint among the policy ``specs``
    (``ref:NAME`` specs are references and carry no task)."""
    from pewarp import evaluate as E
    from pewarp.config import load_task

    runs = [s for s in specs if not s.startswith("ref:")]
    if task:
        base = load_task(task, preset=preset)
    elif runs:
        base = E.load_checkpoint_file(runs[0])["cfg"]
    else:
        raise ValueError("only reference policies: give --task")
    return E.eval_config(base, overrides)


def ensure_writable(path: str, folder: bool = False) -> None:
    """Refuse, before any work, an output that cannot be written: ``path`` a file (its folder is made if missing) or,
    with ``folder``, a folder. A file is created there and removed again; an ``OSError`` names ``path`` and why."""
    target = path if folder else (os.path.dirname(os.path.abspath(path)) or ".")
    try:
        os.makedirs(target, exist_ok=True)
        probe = os.path.join(target, f".pewarp_write_test_{os.getpid()}")
        with open(probe, "w"):
            pass
        os.remove(probe)
    except OSError as e:
        raise OSError(f"{path}: cannot write there ({e.strerror or e})") from None
