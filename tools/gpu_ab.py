#!/usr/bin/env python3
"""A/B of the engine step: game-steps/s of the ``pewarp/`` and ``tasks/`` of one or more source trees, on one device.

    git worktree add ../pewarp_old <rev>     # or an archive of it: mkdir ../pewarp_old &&
                                             #   git archive <rev> pewarp tasks | tar -x -C ../pewarp_old
    python tools/gpu_ab.py ../pewarp_old . ../pewarp_old          # old, new, old: each tree in its own process
    python tools/gpu_ab.py . --tasks orbit_3v1 --sizes 65536 --device cuda:0

Each TREE is a directory holding a ``pewarp/`` package (and the ``tasks/`` it reads): this checkout (``.``), a git
worktree or an extracted archive of another revision. With one TREE the step is timed in this process, with that
tree put first on ``sys.path`` (ahead of an installed pewarp, so the tree's own code is what runs); with several,
each is timed in a subprocess of its own, in the order given (repeat a tree, e.g. old new old, to see the machine's
drift). For each task and G: 5 warm-up steps, then ``--steps`` timed steps of uniformly random actions, with
``Game``'s default launch mode (CUDA graph replay on a CUDA device).

Needs a CUDA device (``--device cpu`` runs it on the CPU, with small ``--sizes``). Prints one line per task and G:
the pewarp directory measured, the task, G and game-steps/s. Writes nothing beyond Warp's usual kernel cache.
BENCHMARKS.md's A/B of the coalesced observation kernel was made with it (200 steps, the default tasks and sizes, on
an H100; the version of then took one tree per call, old, new and old in turn, with the same timing loop).
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("trees", nargs="+", metavar="TREE", help="source trees to time, in this order")
    p.add_argument("--tasks", nargs="+", default=["orbit_3v1", "drone_2v1"], help="tasks to time")
    p.add_argument("--sizes", type=int, nargs="+", default=[65536, 1048576], help="numbers of games G")
    p.add_argument("--steps", type=int, default=200, help="timed steps per task and size")
    p.add_argument("--device", default="cuda:0", help="Warp/torch device (default cuda:0)")
    return p


def main(argv: list[str] | None = None) -> int:
    args = parser().parse_args(argv)
    for tree in args.trees:
        if not os.path.isdir(os.path.join(tree, "pewarp")):
            print(f"error: {tree}: no pewarp/ package in this directory", file=sys.stderr)
            return 2
    if len(args.trees) == 1:
        time_tree(os.path.abspath(args.trees[0]), args)
        return 0
    rest = ["--tasks", *args.tasks, "--sizes", *map(str, args.sizes), "--steps", str(args.steps),
            "--device", args.device]
    for tree in args.trees:
        rc = subprocess.run([sys.executable, os.path.abspath(__file__), tree, *rest]).returncode
        if rc:
            return rc
    return 0


def time_tree(tree: str, args: argparse.Namespace) -> None:
    sys.path.insert(0, tree)  # the tree's pewarp ahead of any installed one
    import pewarp
    from pewarp.config import load_task
    from pewarp.engine import Game

    from gpu_check import step_rate  # tools/ is sys.path[0] when this file runs as a script

    where = os.path.dirname(os.path.dirname(os.path.abspath(pewarp.__file__)))
    if os.path.realpath(where) != os.path.realpath(tree):
        raise SystemExit(f"error: {tree}: pewarp was imported from {where} instead")
    dev = args.device
    for task in args.tasks:
        cfg = load_task(task)
        for G in args.sizes:
            g = Game(cfg, G, dev)
            rate = step_rate(g, args.steps)
            print(f"{where:>30} {task} G={G:>8}: {rate:.3e} game-steps/s", flush=True)
            del g


if __name__ == "__main__":
    sys.exit(main())
