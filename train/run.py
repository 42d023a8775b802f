#!/usr/bin/env python3
"""Train pursuers and evader of a task by self-play PPO (RSL-RL; or --algo sac: skrl's SAC) over batched Warp games.

    python train/run.py --task orbit_3v1
    python train/run.py --task orbit_2v1 --ablation baseline --phases 6 --iterations 20
    python train/run.py --task orbit_2v1 --algo sac     # skrl's SAC instead of PPO, the same self-play schedule
    python train/run.py --resume runs/orbit_3v1_full_20261212-101500
    torchrun --nproc_per_node=4 train/run.py --task orbit_3v1    # 4 processes, one GPU each, gradients averaged

Writes a run directory (``--log_dir``/<task>_<ablation>_<time>): config.yaml, checkpoint.pt,
phase_NNN.pt and TensorBoard events for both sides (``tensorboard --logdir runs``). At the end it
prints the commands that evaluate, export and replay the run (train/eval.py, train/export.py,
train/replay.py).

Under torchrun (``pewarp.selfplay.distributed``) each process trains on its own GPU (``cuda:LOCAL_RANK``; all on
the CPU with ``--device cpu``) with ``--num_games`` games of its own, the learners average their gradients, and
rank 0 alone writes the run directory and prints; ``--resume`` takes a run of any number of processes.
"""

from __future__ import annotations

import argparse
import os
import sys
import time

# `python train/X.py` puts train/ on sys.path, not the repository root, and `train` is no installed package: add it
sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from pewarp.config import ABLATIONS, SCHEMA, ConfigError, config_hash, error_line, load_task, scaled_stages  # noqa: E402
from train._common import non_negative_int, positive_int, train_sizes  # noqa: E402


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--task", help="task name in tasks/ (orbit_2v1, orbit_3v1, ...) or a YAML path")
    p.add_argument("--device", default=None, help="cpu, cuda, cuda:0 ... (default: CUDA when present)")
    p.add_argument("--num_games", type=positive_int, default=None, help="games stepped in parallel")
    p.add_argument("--phases", type=positive_int, default=None, help="self-play phases")
    p.add_argument("--iterations", type=positive_int, default=None, help="PPO iterations per phase")
    p.add_argument("--seed", type=int, default=None, help="seed of games and networks (default: the task's)")
    p.add_argument("--log_dir", default="runs", help="parent folder of run directories")
    p.add_argument("--run_name", default=None, help="run directory name (default: <task>_<ablation>_<time>)")
    p.add_argument("--warmup", type=non_negative_int, default=None, metavar="K",
                   help="PPO iterations of the pursuers' warm-up (selfplay.warmup_iterations; default: the task's, "
                   "shrunk in proportion when --phases or --iterations make the run smaller than the task's)")
    p.add_argument("--resume", metavar="RUN_DIR", default=None, help="continue a run from its last checkpoint")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="override a task value, e.g. --set game.pursuer_u_max=1.5 (repeatable)")
    p.add_argument("--ablation", choices=sorted(ABLATIONS), default="full", help="Table 5 variant")
    p.add_argument("--preset", default=None, help="a preset of the task file (e.g. paper)")
    p.add_argument("--algo", default=None, metavar="ALGO",
                   help="learner of both sides: ppo (RSL-RL, the default) or sac (skrl's SAC, the sac: settings; "
                        "needs pip install \"pewarp[sac]\"); sets train.algo")
    return p


def next_steps(run_dir: str) -> str:
    """The commands that evaluate, export and replay the run just trained (printed at the end of a run)."""
    import shlex

    r = shlex.quote(run_dir)
    rows = [
        (f"python train/eval.py --pursuer {r} --evader {r}", "its pursuers against its own evader"),
        (f"python train/eval.py --pursuers {r} ref:guidance --evaders {r} ref:flee ref:idle --report {r}/eval",
         "cross-play against the references, a report"),
        (f"python train/export.py --run {r}", "TorchScript + ONNX + policy.json under exported/"),
        (f"python train/replay.py --pursuer {r} --evader {r} --out {r}/replay.gif", "a GIF of a representative game"),
    ]
    return "next:\n" + "\n".join(f"  {cmd}    # {what}" for cmd, what in rows)


def plan_line(cfg: dict, phases: int, iterations: int, scaled: list[str]) -> str:
    """A fresh run's plan in one line: its stages, phases and PPO iterations in all, and how to change them."""
    from pewarp.selfplay.schedule import schedule

    sp = cfg["selfplay"]
    plan = schedule(cfg, phases, iterations)
    total = sum(k for _, k, _ in plan)
    parts = []
    if sp["imitation_iterations"] > 0 and sp["mode"] == "alternating":
        parts.append(f"imitation of ref:{sp['imitation_teacher']} ({count(sp['imitation_iterations'], 'rollout')})")
    warmup = next((k for lb, k, _ in plan if lb == "warm-up"), 0)
    if warmup:
        parts.append(f"warm-up of {count(warmup, 'iteration')}")
    parts.append(f"{count(phases, 'phase')} x {count(iterations, 'iteration')}")
    xs = [lb for lb, _, _ in plan if lb.startswith("exploiter:")]
    if xs:
        parts.append(f"{count(len(xs), 'exploiter phase')} x {count(sp['exploiter_iterations'], 'iteration')}")
    note = (f" (stages shrunk with the run's size: {', '.join(x.split('.', 1)[1] for x in scaled)}; --warmup K "
            "sets the warm-up)" if scaled else " (--warmup K sets the warm-up)" if warmup else "")
    return f"plan: {', then '.join(parts)}: {count(total, 'PPO iteration')}{note}"


def count(n: int, what: str) -> str:
    return f"{n} {what}" + ("" if n == 1 else "s")


def _silent(*_, **__) -> None:
    pass


def main(argv: list[str] | None = None) -> int:
    args = parser().parse_args(argv)
    from pewarp.selfplay import distributed as D

    started = False  # a process group this call started (and leaves at the end)
    try:
        algos = SCHEMA["train"]["algo"].choices
        if args.algo is not None and args.algo not in algos:
            raise ConfigError(f"--algo {args.algo}: unknown algorithm (valid are {', '.join(algos)})")
        launch = D.from_env()  # torchrun's variables; a plain run: one process, rank 0
        D.quiet_unless_main(launch)
        from pewarp.checkpoint import load_checkpoint
        from pewarp.selfplay.runner import SAC_NOT_DISTRIBUTED, SelfPlayRunner

        say = print if launch.main else _silent
        if launch.distributed and args.algo == "sac":
            raise D.DistributedError(SAC_NOT_DISTRIBUTED)
        device = D.rank_device(launch, args.device)  # resolve_device(args.device) without torchrun
        cuda = device.startswith("cuda")
        where = (device if not launch.distributed else f"{device} in each of {launch.world_size} processes"
                 + (" (cuda:LOCAL_RANK)" if cuda else ""))
        if args.resume:
            if os.path.isfile(args.resume):
                if os.path.basename(args.resume) != "checkpoint.pt":
                    raise ConfigError(f"{args.resume}: --resume takes a run directory (or its checkpoint.pt), "
                                      f"not another file")
                args.resume = os.path.dirname(args.resume) or "."
            named_task = args.task if args.task and not os.path.isfile(args.task) else None
            ckpt = load_checkpoint(args.resume, expect_task=named_task)
            trained = ckpt["cfg"]["train"]["algo"]
            if args.algo is not None and args.algo != trained:
                raise ConfigError(f"{ckpt['_path']}: a run trained with {trained}, not {args.algo} (--algo {args.algo}); "
                                  f"resume it without --algo, or start a new run")
            if launch.distributed and trained == "sac":
                raise D.DistributedError(f"{ckpt['_path']}: a SAC run: {SAC_NOT_DISTRIBUTED}")
            started = D.init(launch, device)
            runner = SelfPlayRunner.resume(args.resume, device, ckpt=ckpt)
            plan = ckpt.get("plan") or {}
            phases = args.phases or plan.get("phases")
            iterations = args.iterations or plan.get("iterations")
            before = int(ckpt.get("world_size", 1))
            plan_len = len(runner.schedule(int(phases), int(iterations)))
            if runner.phase >= plan_len:
                say(f"{args.resume} is complete: all {plan_len} phases of its plan ({phases} phases x {iterations} "
                    f"iterations after the warm-up) are done, nothing to train; to train it further, resume with a "
                    f"larger --phases")
                say(next_steps(args.resume))
                runner.close()
                return 0
            say(f"resuming {args.resume} at phase {runner.phase + 1}, iteration {runner.iter_in_phase} "
                f"(pursuer {runner.iterations['pursuer']}, evader {runner.iterations['evader']} iterations done): "
                f"{runner.num_games} games on {where}, {phases} phases x {iterations} iterations"
                + (f" (trained so far by {before} process{'es' if before > 1 else ''})"
                   if before != launch.world_size else ""))
        else:
            if not args.task:
                raise ConfigError("--task is required (or --resume RUN_DIR)")
            overrides = list(args.overrides) + ([f"train.algo={args.algo}"] if args.algo is not None else [])
            if args.warmup is not None:
                overrides.append(f"selfplay.warmup_iterations={args.warmup}")
            cfg = load_task(args.task, overrides, preset=args.preset, ablation=args.ablation)
            scaled = []
            if args.phases or args.iterations:  # a smaller run than the task's: its stages shrink with it
                _, P0, K0 = train_sizes(cfg, device)
                _, P1, K1 = train_sizes(cfg, device, None, args.phases, args.iterations)
                given = {o.split("=", 1)[0].strip() for o in overrides}  # what the user set keeps its value
                scaled = [x for x in scaled_stages(cfg, P1 * K1 / (P0 * K0)) if x.split("=", 1)[0] not in given]
                if scaled:
                    cfg = load_task(args.task, overrides + scaled, preset=args.preset, ablation=args.ablation)
            if launch.distributed and cfg["train"]["algo"] == "sac":
                raise D.DistributedError(f"{cfg['_meta'].get('source', args.task)}: train.algo is sac: "
                                         f"{SAC_NOT_DISTRIBUTED}")
            num_games, phases, iterations = train_sizes(cfg, device, args.num_games, args.phases, args.iterations)
            algo = cfg["train"]["algo"]
            tag = args.ablation if algo == "ppo" else f"{algo}_{args.ablation}"  # PPO runs keep their names
            name = args.run_name or f"{cfg['task']}_{tag}_{time.strftime('%Y%m%d-%H%M%S')}"
            started = D.init(launch, device)
            name = D.broadcast_object(name)  # rank 0's clock names the run of every rank
            run_dir = os.path.join(args.log_dir, name)
            if os.path.exists(os.path.join(run_dir, "checkpoint.pt")):
                raise ConfigError(f"{run_dir} already holds a run: use --resume {run_dir} or another --run_name")
            runner = SelfPlayRunner(cfg, run_dir, device, num_games, args.seed)
            runner.write_config()
            say(f"run directory {run_dir}: task {cfg['task']} ({cfg['domain']}), config hash {config_hash(cfg)}, "
                f"ablation {args.ablation}, {num_games} games on {where}, {cfg['train']['num_steps_per_env']} decisions per rollout, mode "
                f"{cfg['selfplay']['mode']}" + (f", learner {algo} (skrl)" if algo == "sac" else ""))
            say(plan_line(cfg, phases, iterations, scaled))
        t0 = time.time()
        try:
            runner.learn(phases, iterations)
        except KeyboardInterrupt:
            runner.close()
            if launch.main:
                print(f"interrupted: the last checkpoint is in {runner.run_dir}; continue with --resume "
                      f"{runner.run_dir}", file=sys.stderr)
            return 130
        runner.close()
        say(f"done in {time.time() - t0:.0f} s: {runner.run_dir}/checkpoint.pt")
        say(next_steps(runner.run_dir))
    except (ConfigError, OSError, ValueError, TypeError) as e:  # bad input (checkpoints: CheckpointError)
        if D.main_process():  # under torchrun every rank refuses the same input: rank 0 says so
            print(error_line(e), file=sys.stderr)
        return 2
    finally:
        if started:
            D.shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
