#!/usr/bin/env python3
"""Write an animated replay (GIF, or MP4 where ffmpeg is installed) of one game of an evaluation match-up.

A SPEC is a run directory, a checkpoint file or ref:NAME (guidance, flee, idle, ...), as in train/eval.py.
Game N is game N of the evaluation's fixed-seed scenarios (eval.seed, final cone, deterministic
actions), the same game that train/eval.py plays for that match-up.

    # game 17 of a run's pursuers against its own evader
    python train/replay.py --pursuer runs/A --evader runs/A --game 17 --out runs/A/replay_17.gif
    # the representative game (captured nearest the median capture time, else the longest) of 200 scenarios
    python train/replay.py --pursuer runs/A --evader ref:flee --num_games 200 --out replay.gif
    # reference policies only: name the task
    python train/replay.py --task drone_2v1 --pursuer ref:guidance --evader ref:flee --game 3 --out drone.gif

The frame shows the 3D trajectories so far, the capture cone (half-angle theta, generatrix L) with its
apex at the evader and its axis where it points at that moment (orbit: fixed radial axis; drone:
opposite the evader's velocity), and each pursuer's distance and angle to the cone axis over time,
L and theta marked. One frame per decision (strided down to --max_frames).
"""

from __future__ import annotations

import argparse
import os
import sys


# `python train/X.py` puts train/ on sys.path, not the repository root, and `train` is no installed package: add it
sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from pewarp import figures as FIG  # noqa: E402
from pewarp.animation import write_animation  # noqa: E402
from pewarp.config import ConfigError, error_line  # noqa: E402
from pewarp.evaluate import match_config  # noqa: E402
from pewarp.outputs import ensure_writable  # noqa: E402
from train._common import non_negative_int, positive_int  # noqa: E402


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--pursuer", required=True, metavar="SPEC", help="the pursuers: run dir, checkpoint or ref:NAME")
    p.add_argument("--evader", required=True, metavar="SPEC", help="the evader: run dir, checkpoint or ref:NAME")
    p.add_argument("--out", required=True, metavar="FILE", help="output file, .gif (pillow) or .mp4 (needs ffmpeg)")
    p.add_argument("--game", type=non_negative_int, default=None, metavar="N",
                   help="game index of the evaluation scenarios (default: the representative game of --num_games)")
    p.add_argument("--num_games", type=positive_int, default=None,
                   help="scenarios to choose the representative game from (default: eval.num_games); with --game, "
                        "only games 0..N are played")
    p.add_argument("--task", default=None, help="evaluation task (default: the task of the first run given)")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="override a value of the evaluation task (repeatable)")
    p.add_argument("--preset", default=None)
    p.add_argument("--seed", type=int, default=None, help="scenario seed (default: eval.seed)")
    p.add_argument("--device", default="cpu")
    p.add_argument("--stochastic", action="store_true", help="sample the trained policies' actions (as in training)")
    p.add_argument("--fps", type=positive_int, default=8, help="frames per second (the last frame is held 2 s)")
    p.add_argument("--max_frames", type=positive_int, default=100, help="at most this many frames (strided)")
    p.add_argument("--dpi", type=positive_int, default=72, help="resolution (the figure is 11 x 5 inches)")
    return p


def main(argv: list[str] | None = None) -> int:
    args = parser().parse_args(argv)
    try:
        path, info = replay(args)
    except (ConfigError, OSError, ValueError) as e:  # bad input (CheckpointError is a ValueError)
        print(error_line(e), file=sys.stderr)
        return 2
    print(f"wrote {path}: {info}")
    return 0


def replay(args) -> tuple[str, str]:
    from pewarp import evaluate as E
    from pewarp.engine import resolve_device
    from pewarp.game import kernels as K

    ext = os.path.splitext(args.out)[1].lower()
    if ext not in (".gif", ".mp4"):
        raise ValueError(f"{args.out}: the output must end in .gif or .mp4")
    if ext == ".mp4":
        from matplotlib import animation

        if not animation.writers.is_available("ffmpeg"):
            raise ValueError(f"{args.out}: writing MP4 needs the ffmpeg program (not found); write a .gif instead")
    ensure_writable(args.out)  # before the rendering, not after it
    args.device = resolve_device(args.device)
    cfg = match_config(args.task, args.preset, args.overrides, (args.pursuer, args.evader))
    p = E.load_policy(args.pursuer, "pursuer", cfg, args.device, stochastic=args.stochastic)
    e = E.load_policy(args.evader, "evader", cfg, args.device, stochastic=args.stochastic)
    if args.game is not None:
        G = args.game + 1
        if args.num_games is not None and args.game >= args.num_games:
            raise ValueError(f"--game {args.game} is not one of the --num_games {args.num_games} scenarios (0..{args.num_games - 1})")
    else:
        G = args.num_games or cfg["eval"]["num_games"]
    res = E.evaluate(cfg, p, e, num_games=G, seed=args.seed, device=args.device, record=True)
    g = args.game if args.game is not None else FIG.representative_game(res)
    label = f"{p.label} vs {e.label}"
    path = write_animation(res, g, args.out, label, fps=args.fps, max_frames=args.max_frames, dpi=args.dpi)
    cause = K.CAUSES[res.cause[g]]
    return path, f"game {g} of {label}: {cause} after {res.steps[g]} decisions ({res.time[g]:,.0f} s)"


if __name__ == "__main__":
    sys.exit(main())
