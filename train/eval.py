#!/usr/bin/env python3
"""Evaluate trained policies (and reference opponents): the paper's Section 4 tables and figures.

A policy SPEC is a run directory (its checkpoint.pt), a checkpoint file, or ref:NAME (guidance, cw,
pursuit, flee, heuristic, idle; see pewarp/opponents/); prefix LABEL= to name it in the tables.

    # one match-up, 1000 fixed-seed scenarios of the run's task, final cone, deterministic actions
    python train/eval.py --pursuer runs/A --evader runs/A
    # cross-play matrix (Tables 6/11/12), perturbed runs (Table 8), figures, a Markdown report
    python train/eval.py --pursuers ours=runs/A ppo=runs/B ref:guidance --evaders ours=runs/A ppo=runs/B ref:flee \\
        --perturbation 0.05 --curves runs/A --report reports/orbit
    # team size (Table 9): each run against its own evader, in its own task
    python train/eval.py --team runs/orbit_2v1 runs/orbit_3v1 --report reports/team
    # ablation (Table 5): the pursuers of each run against one fixed evader
    python train/eval.py --ablation runs/base runs/cl runs/pred runs/full --ablation_evader runs/full --report reports/abl
    # ratings over a league (openskill): every pursuer against every evader, the references as fixed anchors,
    # the ratings of a run's phase snapshots over training (figure); the model mismatch of the prediction per pairing
    python train/eval.py --league runs/A/phase_*.pt runs/A ref:guidance ref:guidance*0.1 ref:flee ref:idle --report reports/league
    # exploitability: a fresh best response trained against the frozen evader of a run (and ref:guidance) for 40 PPO iterations
    python train/eval.py --exploit runs/A --side evader --budget_iterations 40 --report reports/exploit
    python train/eval.py --task orbit_2v1 --exploit ref:guidance --side pursuer --budget_iterations 40 --compare runs/A
    # model mismatch of the CW prediction: a column of every table, and its growth with the offset
    python train/eval.py --pursuers runs/A --evaders runs/A ref:flee --mismatch --mismatch_scaling --report reports/mm
    # several processes (torchrun): the match-ups of the tables split over the ranks, gathered on rank 0
    torchrun --nproc_per_node=4 train/eval.py --device cuda --pursuers runs/A runs/B ref:guidance --evaders runs/A ref:flee
"""

from __future__ import annotations

import argparse
import os
import shlex
import sys

# `python train/X.py` puts train/ on sys.path, not the repository root, and `train` is no installed package: add it
sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from pewarp.config import ConfigError, error_line  # noqa: E402
from pewarp.report import run  # noqa: E402
from pewarp.selfplay import distributed as D  # noqa: E402
from train._common import positive_int  # noqa: E402


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--task", default=None, help="evaluation task (default: the task of the first run given)")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="override a value of the evaluation task (repeatable), e.g. game.perturbation=0.05")
    p.add_argument("--preset", default=None)
    p.add_argument("--device", default="cpu")
    p.add_argument("--num_games", type=positive_int, default=None, help="scenarios (default: eval.num_games)")
    p.add_argument("--seed", type=int, default=None, help="scenario seed (default: eval.seed)")
    p.add_argument("--pursuer", default=None, metavar="SPEC")
    p.add_argument("--evader", default=None, metavar="SPEC")
    p.add_argument("--pursuers", nargs="+", default=[], metavar="SPEC", help="rows of the cross-play matrix")
    p.add_argument("--evaders", nargs="+", default=[], metavar="SPEC", help="columns of the cross-play matrix")
    p.add_argument("--perturbation", type=float, default=None, metavar="SIGMA",
                   help="Table 8: every pursuer against the first evader, nominal and with game.perturbation=SIGMA")
    p.add_argument("--team", nargs="+", default=[], metavar="RUN", help="Table 9: runs of different team sizes")
    p.add_argument("--team_evader", default=None, metavar="SPEC",
                   help="Table 9 evader (default: each run's own evader); must fit each run's task (ref:...)")
    p.add_argument("--ablation", nargs="+", default=[], metavar="RUN", help="Table 5: runs of the ablation variants")
    p.add_argument("--ablation_evader", default=None, metavar="SPEC", help="Table 5 fixed evader (default ref:flee)")
    p.add_argument("--ablation_exploit", type=positive_int, default=None, metavar="K",
                   help="Table 5 by strength: a fresh evader trained K PPO iterations against each ablation run's "
                   "pursuers alone (pewarp/exploit.py, the run's own task settings), its win rate beside the success")
    p.add_argument("--curves", default=None, metavar="RUN", help="learning curves from this run's TensorBoard logs")
    p.add_argument("--no_trajectory", action="store_true", help="skip the trajectory figures")
    p.add_argument("--stochastic", action="store_true",
                   help="sample the trained policies' actions from their Gaussian (as in training) instead of the mean")
    p.add_argument("--league", nargs="+", default=[], metavar="SPEC",
                   help="ratings over a league: run directories, phase snapshots (RUN/phase_003.pt, RUN/phase_*.pt), "
                   "ref:NAME and ref:NAME*K (actions times K, a weakened reference); SPEC@pursuer / SPEC@evader for one "
                   "side; every pursuer plays every evader in one batched evaluation (pewarp/league.py)")
    p.add_argument("--rating_seed", type=int, default=0, help="seed of the order in which the league's games are rated")
    p.add_argument("--exploit", nargs="+", default=[], metavar="SPEC",
                   help="exploitability: freeze this run's (or checkpoint's, or ref:NAME's) side given by --side "
                   "(or SPEC@SIDE) and train a fresh best response of the other side against it alone (pewarp/exploit.py)")
    p.add_argument("--side", default=None, metavar="SIDE", help="--exploit: the side to freeze, pursuer or evader")
    p.add_argument("--budget_iterations", type=positive_int, default=None, metavar="K",
                   help="--exploit: PPO iterations of the best response (each of the task's train.num_games x "
                   "train.num_steps_per_env decisions, or --exploit_games)")
    p.add_argument("--exploit_games", type=positive_int, default=None, metavar="N",
                   help="--exploit: games stepped in parallel while training the best response (default: train.num_games)")
    p.add_argument("--compare", default=None, metavar="SPEC",
                   help="--exploit: the policy whose win rate against the frozen side stands next to the best response's "
                   "(default: the run's own other side)")
    p.add_argument("--exploit_out", default=None, metavar="DIR",
                   help="--exploit: keep each best response as a run directory under DIR")
    p.add_argument("--gauntlet", default=None, metavar="FILE",
                   help="a held-out gauntlet (tasks/gauntlet/TASK.yaml, pewarp/gauntlet.py): every pursuer of --pursuers "
                   "(or --pursuer) and evader of --evaders against every member of the other side, mean and worst case")
    p.add_argument("--gauntlet_runs", default="runs/reproduce_cpu", metavar="DIR",
                   help="--gauntlet: the folder holding the gauntlet's trained runs (train/reproduce.py's --runs)")
    p.add_argument("--mismatch", action="store_true",
                   help="also measure the model mismatch of the prediction (CW over t_p against the truth after t_p, m) "
                   "in every evaluation: a column of the tables (always on in --league)")
    p.add_argument("--mismatch_scaling", action="store_true",
                   help="the mismatch against the offset from the reference orbit: whole states scaled by s (table, PNG)")
    p.add_argument("--report", default=None, metavar="DIR", help="write DIR/report.md and its PNGs")
    p.add_argument("--json", default=None, metavar="FILE", help="write every summary as JSON")
    return p


def main(argv: list[str] | None = None) -> int:
    args = parser().parse_args(argv)
    command = "python train/eval.py " + " ".join(shlex.quote(a) for a in (sys.argv[1:] if argv is None else argv))
    started = False  # a process group this call started (and leaves at the end)
    try:
        launch = D.from_env()
        D.quiet_unless_main(launch)
        if launch.distributed:  # torchrun: the match-ups split over the ranks (pewarp.evaluate.evaluate_many)
            if args.league or args.exploit or args.ablation_exploit:
                raise D.DistributedError("--league, --exploit and --ablation_exploit run in one process: start "
                                         "train/eval.py without "
                                         "torchrun for them")
            args.device = D.rank_device(launch, args.device)
            started = D.init(launch, args.device)
        return run(args, command)
    except (ConfigError, OSError, ValueError) as e:  # bad input files included (CheckpointError is a ValueError)
        if D.main_process():  # (the same line on every rank: rank 0 prints it)
            print(error_line(e), file=sys.stderr)
        return 2
    finally:
        if started:
            D.shutdown()


if __name__ == "__main__":
    sys.exit(main())
