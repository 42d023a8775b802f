"""Evaluate the pursuer snapshots of runs against fixed evaders at the final cone; one JSON line each.

    python tools/snapshot_eval.py RUN [RUN ...] --evaders ref:idle ref:flee final [--num_games 500]

``final`` is each run's last evader snapshot. Used by tools/drone_sweep.sh to compare training
variants by whether the pursuers' success against a fixed evader rises over the phases.
"""

import argparse
import glob
import json
import os
import sys

from pewarp import evaluate as E
from pewarp.config import ConfigError, error_line


def main() -> None:
    try:
        run()
    except (ConfigError, OSError, ValueError) as e:  # a bad checkpoint or task file: one line, exit status 2
        print(error_line(e), file=sys.stderr)
        sys.exit(2)


def run() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("runs", nargs="+")
    ap.add_argument("--evaders", nargs="+", default=["ref:idle", "ref:flee", "final"])
    ap.add_argument("--num_games", type=int, default=500)
    ap.add_argument("--device", default=None)
    ap.add_argument("--out", default=None, help="append the JSON lines to this file")
    a = ap.parse_args()
    for run in a.runs:
        snaps = sorted(glob.glob(os.path.join(run, "phase_*.pt")))
        if not snaps:
            print(f"{run}: no snapshots")
            continue
        ck = E.load_checkpoint_file(snaps[0])
        cfg = E.eval_config(ck["cfg"])
        sp = cfg["selfplay"]
        first = 0 if sp["first_side"] == "pursuer" else 1  # phase k trained the pursuers when k % 2 == first
        pursuer_snaps = [s for s in snaps if sp["mode"] == "simultaneous" or int(s[-6:-3]) % 2 == first]
        evaders = {}
        for spec in a.evaders:
            path = snaps[-1] if spec == "final" else spec
            evaders[spec] = E.load_policy(path, "evader", cfg, a.device)
        for s in pursuer_snaps:
            P = E.load_policy(s, "pursuer", cfg, a.device)
            for name, ev in evaders.items():
                S = E.evaluate(cfg, P, ev, num_games=a.num_games, device=a.device).summary
                row = {"run": os.path.basename(os.path.normpath(run)), "snapshot": os.path.basename(s), "evader": name,
                       **{k: round(S[k], 4) for k in ("success_rate", "rate_timeout", "rate_pursuer_crash", "rate_collision",
                                                       "rate_keepin", "rate_evader_crash", "final_distance", "capture_time")}}
                line = json.dumps(row)
                print(line, flush=True)
                if a.out:
                    with open(a.out, "a") as f:
                        f.write(line + "\n")


if __name__ == "__main__":
    main()
