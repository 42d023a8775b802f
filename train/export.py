#!/usr/bin/env python3
"""Export the trained policies of a run to TorchScript and ONNX, each with a policy.json contract.

    python train/export.py --run runs/orbit_2v1_full_20261212-101500
    python train/export.py --run runs/orbit_2v1_full_20261212-101500 --side evader --out exported/

Writes <out>/<side>/policy.pt, policy.onnx and policy.json for each side (default out: RUN/exported);
load them with pewarp.inference.load_policy.
"""

from __future__ import annotations

import argparse
import os
import sys

# `python train/X.py` puts train/ on sys.path, not the repository root, and `train` is no installed package: add it
sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from pewarp.game.layout import SIDES  # noqa: E402


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--run", required=True, metavar="RUN_DIR", help="run directory (holding checkpoint.pt)")
    p.add_argument("--out", default=None, metavar="DIR", help="output folder (default: RUN_DIR/exported)")
    p.add_argument("--side", choices=SIDES, default=None, help="export one side only (default: both)")
    p.add_argument("--checkpoint", default=None, help="checkpoint file, relative to RUN_DIR (default: checkpoint.pt)")
    return p


def main(argv: list[str] | None = None) -> int:
    args = parser().parse_args(argv)
    if not os.path.isdir(args.run):
        what = "not a directory (--run takes a run directory)" if os.path.exists(args.run) else "no such run directory"
        print(f"error: {args.run}: {what}", file=sys.stderr)
        return 2
    try:
        from pewarp.config import ConfigError, error_line
        from pewarp.export import ExportError, export_run
        from pewarp.inference import PolicyContractError

        sides = (args.side,) if args.side else SIDES
        done = export_run(args.run, args.out, sides, args.checkpoint)
    except (ConfigError, ExportError, PolicyContractError, OSError, ValueError) as e:  # incl. CheckpointError
        print(error_line(e), file=sys.stderr)
        return 2
    for side, folder in done.items():
        print(f"{side}: {folder}/policy.pt, policy.onnx, policy.json")
    return 0


if __name__ == "__main__":
    sys.exit(main())
