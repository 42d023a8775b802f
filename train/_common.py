"""What the command-line tools in train/ share: argument types and the evaluation task of a match-up.

The tools import it as ``train._common`` after putting the repository root on ``sys.path`` (as each does
for ``pewarp``), so that ``python train/X.py`` runs from a clean clone. Nothing heavy is imported at module
level: ``--help`` stays quick.
"""

from __future__ import annotations

import argparse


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


def train_sizes(cfg: dict, device: str, num_games: int | None = None, phases: int | None = None,
                iterations: int | None = None) -> tuple[int, int, int]:
    """Games, self-play phases and PPO iterations per phase of a training run on ``device``: each one given, else
    the task file's (``train.cuda`` on a CUDA device, ``train`` otherwise)."""
    tr = cfg["train"]["cuda"] if device.startswith("cuda") else cfg["train"]
    return num_games or tr["num_games"], phases or tr["phases"], iterations or tr["iterations"]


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
