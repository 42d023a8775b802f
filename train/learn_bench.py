#!/usr/bin/env python3
"""Learning benchmark: how fast does a training recipe produce policies that win against fixed opponents?

    python train/learn_bench.py --task orbit_2v1 --device cpu --out reports/learn_orbit_2v1
    python train/learn_bench.py --task orbit_2v1 --variants tasks/variants/orbit_recipes.yaml --parallel 4 \\
        --device cuda:0 --out reports/learn_gpu

Each variant (a name and ``--set`` overrides on the task, optionally its own phases and iterations) is
trained by self-play exactly as ``train/run.py`` would, while a snapshot of both learners is evaluated
every ``--eval_every`` PPO iterations (and at the end) on fixed scenarios at the final cone, with
deterministic actions: the pursuers against ``ref:idle``, ``ref:flee`` and the run's own current evader,
the evader against ``ref:guidance``. Evaluation time is kept out of the training clock. A variant with an
imitation stage (``selfplay.imitation_iterations``) is evaluated twice at iteration 0: before the cloning and
after it, the cloning's time and samples on the clock.

Writes ``OUT/results.json`` (every evaluation of every variant), ``OUT/table.md`` (the headline per
variant: final success against each opponent and the training time and agent-samples to the first
evaluation at >= 90% against the own evader and >= 95% against ``ref:flee``) and ``OUT/learning.png``
(success against training seconds and against agent-samples). Variants run one after another, or
``--parallel K`` at a time in subprocesses sharing the device (on a GPU several fit at once).

A variants file is YAML: a list of ``{name: ..., set: [key=value, ...], phases: P, iterations: K}``.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time

# `python train/X.py` puts train/ on sys.path, not the repository root, and `train` is no installed package: add it
sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


from pewarp.bench.learning import load_variants, plot, plot_exploit, run_variant, table  # noqa: E402
from pewarp.config import ConfigError  # noqa: E402

def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--task", required=True, help="task name or YAML path")
    p.add_argument("--variants", default=None, help="YAML list of variants (default: the task as it is)")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="override applied to every variant (repeatable)")
    p.add_argument("--device", default=None)
    p.add_argument("--num_games", type=int, default=None, help="games in parallel (default: the task's size)")
    p.add_argument("--eval_every", type=int, default=10, help="PPO iterations between evaluations")
    p.add_argument("--eval_games", type=int, default=500, help="scenarios per evaluation")
    p.add_argument("--exploit_every", type=int, default=0, metavar="N",
                   help="measure the exploitability of the snapshots every N PPO iterations and at the end (0: never)")
    p.add_argument("--exploit_budget", type=int, default=None, metavar="K",
                   help="PPO iterations of each best response (default: 40 on a CPU, 200 on CUDA)")
    p.add_argument("--exploit_games", type=int, default=None, metavar="G",
                   help="games of each best response (default: the task's size on the device)")
    p.add_argument("--exploit_sides", default="pursuer", metavar="SIDES",
                   help="the frozen sides, comma-separated: pursuer (a fresh evader attacks the pursuers), evader")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--parallel", type=int, default=1, help="variants trained at once (subprocesses)")
    p.add_argument("--out", required=True, help="output folder")
    p.add_argument("--only", default=None, help="train this one variant and write OUT/variant_NAME.json")
    p.add_argument("--collect", action="store_true",
                   help="build the table and figure from the OUT/variant_*.json already there (no training)")
    return p


def main(argv: list[str] | None = None) -> int:
    args = parser().parse_args(argv)
    try:
        from pewarp.engine import resolve_device

        device = resolve_device(args.device)
        variants = load_variants(args.variants, args.overrides)
        if args.eval_every < 1 or args.eval_games < 1 or args.parallel < 1:
            raise ConfigError("--eval_every, --eval_games and --parallel must be positive")
        exploit = None
        if args.exploit_every < 0:
            raise ConfigError("--exploit_every must be 0 (never) or positive")
        if args.exploit_every > 0:
            sides = [x.strip() for x in args.exploit_sides.split(",") if x.strip()]
            if not sides or any(x not in ("pursuer", "evader") for x in sides):
                raise ConfigError(f"--exploit_sides {args.exploit_sides}: a comma-separated list of pursuer, evader")
            budget = args.exploit_budget or (200 if device.startswith("cuda") else 40)
            if budget < 1 or (args.exploit_games is not None and args.exploit_games < 1):
                raise ConfigError("--exploit_budget and --exploit_games must be positive")
            exploit = {"every": args.exploit_every, "budget": budget, "games": args.exploit_games, "sides": sides}
        os.makedirs(args.out, exist_ok=True)
        log = lambda m: print(m, flush=True)  # noqa: E731
        if args.only is not None:
            v = next(v for v in variants if v["name"] == args.only)
            path = os.path.join(args.out, f"variant_{v['name']}.json")
            rec = run_variant(args.task, v, device, args.num_games, args.eval_every, args.eval_games, args.seed, log,
                              partial=path, exploit=exploit, run_dir=os.path.join(args.out, "runs", v["name"]))
            with open(path, "w") as f:
                json.dump(rec, f, indent=1)
            return 0
        t0 = time.time()
        records = []
        if args.collect:
            import glob

            for path in sorted(glob.glob(os.path.join(args.out, "variant_*.json"))):
                with open(path) as f:
                    records.append(json.load(f))
            if not records:
                raise ConfigError(f"{args.out}: no variant_*.json to collect")
        elif args.parallel == 1:
            for v in variants:
                path = os.path.join(args.out, f"variant_{v['name']}.json")
                records.append(run_variant(args.task, v, device, args.num_games, args.eval_every, args.eval_games,
                                           args.seed, log, partial=path, exploit=exploit,
                                           run_dir=os.path.join(args.out, "runs", v["name"])))
                with open(path, "w") as f:
                    json.dump(records[-1], f, indent=1)
        else:
            base = [sys.executable, os.path.abspath(__file__)] + [a for a in (argv if argv is not None else sys.argv[1:])]
            queue, running = list(variants), []
            while queue or running:
                while queue and len(running) < args.parallel:
                    v = queue.pop(0)
                    running.append((v, subprocess.Popen(base + ["--only", v["name"]])))
                time.sleep(1.0)
                for item in list(running):
                    if item[1].poll() is not None:
                        running.remove(item)
                        if item[1].returncode != 0:
                            raise ConfigError(f"variant '{item[0]['name']}' failed (exit {item[1].returncode})")
            for v in variants:
                with open(os.path.join(args.out, f"variant_{v['name']}.json")) as f:
                    records.append(json.load(f))
        with open(os.path.join(args.out, "results.json"), "w") as f:
            json.dump({"task": args.task, "device": records[0]["device"], "wall_s": time.time() - t0,
                       "variants": records}, f, indent=1)
        tab = table(records)
        with open(os.path.join(args.out, "table.md"), "w") as f:
            f.write(f"Learning benchmark of `{args.task}` on `{records[0]['device']}` "
                    f"(`{' '.join(['python', 'train/learn_bench.py'] + (argv if argv is not None else sys.argv[1:]))}`)"
                    f"\n\n{tab}")
        plot(records, os.path.join(args.out, "learning.png"))
        xfig = plot_exploit(records, os.path.join(args.out, "exploitability.png"))
        print(tab)
        print(f"wrote {args.out}/results.json, table.md, learning.png" + (", exploitability.png" if xfig else ""))
    except (ConfigError, FileNotFoundError, ValueError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
