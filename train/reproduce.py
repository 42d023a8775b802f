#!/usr/bin/env python3
"""Reproduce the paper's tables: train every run behind Tables 5-13 and rebuild every report in docs/.

    python train/reproduce.py --device cuda:0                # GPU sizes (each task's train.cuda)
    python train/reproduce.py --device cpu                   # CPU sizes (hours on 2 cores)
    python train/reproduce.py --device cpu --only orbit_3v1  # one report and the runs it needs
    python train/reproduce.py --device cpu --skip_train      # reports from runs already trained

Runs (``--runs``/NAME, each ``train/run.py`` at the task file's defaults for the device):
  orbit_2v1_{full,baseline,cl,pred}_s{0,1}   Table 5 (two seeds of each ablation), Tables 6-8
  orbit_3v1_full_s0                           Table 9 (team size) and the README's main job
  drone_2v1_full_s0, drone_2v1_obstacles_full_s0   Tables 10-13
  orbit_3v1_full_s1, drone_2v1_full_s1        the other seed of a held-out gauntlet (tasks/gauntlet/)
  {orbit_2v1,drone_2v1}_{baseline,sac}_s0    the three methods (Tables 6-8): plain PPO (the baseline
                                              ablation) and skrl's SAC (--algo sac) on the baseline's settings
Reports (``--out``/<report>_<cpu|gpu>/report.md, each with the command, device, wall times and config
hashes at the top):
  orbit_2v1       cross-play (Tables 6, 7), perturbation (Table 8), ablation (Table 5), team (Table 9), curves
  orbit_3v1       cross-play of the 3v1 run against its own evader and the scripted ones
  drone_2v1, drone_2v1_obstacles   cross-play (Tables 11, 12) and obstacles vs none (Table 13)
  methods_orbit_2v1, methods_drone_2v1   ours / PPO / SAC pursuers against ours / PPO / SAC evaders plus the
                  scripted ones: cross-play (Table 6), capture time and delta-v (Table 7), perturbation (Table 8)
  gauntlet_orbit_2v1, gauntlet_orbit_3v1, gauntlet_drone_2v1   the seed-0 run's pursuers and evader and the
                  scripted law against the task's held-out gauntlet (tasks/gauntlet/TASK.yaml): each member,
                  the mean and the worst case

Table 8 uses ``--perturbation`` = ``PERTURBATION`` (below): the sigma_a that moves a learned
baseline measurably while the re-planning CW law keeps its success.
"""

from __future__ import annotations

import argparse
import json
import os
import shlex
import subprocess
import sys
import time

# `python train/X.py` puts train/ on sys.path, not the repository root, and `train` is no installed package: add it
sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
from pewarp.gauntlet import load_gauntlet  # noqa: E402
from train._common import positive_int, train_sizes  # noqa: E402

PERTURBATION = 0.5
"""Table 8's sigma_a as a fraction of the control authority per axis: large enough to move a learned pursuer
measurably while the re-planning CW law keeps its success (the measurements: docs/DESIGN.md, Evaluation)."""

RUNS = {
    **{f"orbit_2v1_{ab}_s{seed}": ("orbit_2v1", ab, seed, "ppo") for ab in ("full", "baseline", "cl", "pred")
       for seed in (0, 1)},
    "orbit_3v1_full_s0": ("orbit_3v1", "full", 0, "ppo"),
    "orbit_3v1_full_s1": ("orbit_3v1", "full", 1, "ppo"),
    "drone_2v1_full_s0": ("drone_2v1", "full", 0, "ppo"),
    "drone_2v1_full_s1": ("drone_2v1", "full", 1, "ppo"),
    "drone_2v1_obstacles_full_s0": ("drone_2v1_obstacles", "full", 0, "ppo"),
    # the paper's SAC baseline stands for plain RL: the baseline ablation's rewards and curriculum, SAC's learner
    "orbit_2v1_sac_s0": ("orbit_2v1", "baseline", 0, "sac"),
    "drone_2v1_baseline_s0": ("drone_2v1", "baseline", 0, "ppo"),
    "drone_2v1_sac_s0": ("drone_2v1", "baseline", 0, "sac"),
}
"""name: (task, ablation, seed, learner): train/run.py --task --ablation --seed --algo."""


METHODS = (("ours", "full"), ("ppo", "baseline"), ("sac", "sac"))
"""The three methods of Tables 6-8: (label in the report, run name part)."""


def reports(runs: str) -> dict[str, dict]:
    """Each report: the runs it needs and its train/eval.py arguments."""
    r = lambda name: os.path.join(runs, name)  # noqa: E731

    def methods(task: str) -> dict:
        """ours / PPO / SAC of ``task`` on both sides of one cross-play, with the scripted opponents."""
        names = [f"{task}_{part}_s0" for _, part in METHODS]
        specs = [f"{label}={r(name)}" for (label, _), name in zip(METHODS, names)]
        return {"needs": names, "args": ["--pursuers", *specs, "ref:guidance", "--evaders", *specs, "ref:flee",
                                         "ref:idle", "--perturbation", str(PERTURBATION)]}

    def gauntlet(task: str) -> dict:
        """The seed-0 run of ``task`` and the scripted law, pursuers and evader, against the task's held-out gauntlet
        (tasks/gauntlet/TASK.yaml; its learned members are the runs it names)."""
        path = os.path.join("tasks", "gauntlet", f"{task}.yaml")
        own = r(f"{task}_full_s0")
        return {"needs": [f"{task}_full_s0"] + load_gauntlet(os.path.join(REPO, path)).runs(),
                "args": ["--pursuers", f"full={own}", "ref:guidance", "--evaders", f"full={own}", "--gauntlet", path,
                         "--gauntlet_runs", runs, "--no_trajectory"]}

    o2 = {ab: r(f"orbit_2v1_{ab}_s0") for ab in ("full", "baseline", "cl", "pred")}
    abl = [r(f"orbit_2v1_{ab}_s{s}") for ab in ("baseline", "cl", "pred", "full") for s in (0, 1)]
    return {
        "orbit_2v1": {
            "needs": [k for k, (task, _, _, algo) in RUNS.items() if task == "orbit_2v1" and algo == "ppo"]
            + ["orbit_3v1_full_s0"],
            "args": ["--pursuers", f"full={o2['full']}", f"baseline={o2['baseline']}", "ref:guidance",
                     "--evaders", f"full={o2['full']}", f"baseline={o2['baseline']}", "ref:flee", "ref:idle",
                     "--perturbation", str(PERTURBATION),
                     "--ablation", *abl, "--ablation_evader", f"full={o2['full']}",
                     "--team", o2["full"], r("orbit_3v1_full_s0"), "--curves", o2["full"]]},
        "orbit_3v1": {
            "needs": ["orbit_3v1_full_s0"],
            "args": ["--pursuers", f"full={r('orbit_3v1_full_s0')}", "ref:guidance",
                     "--evaders", f"full={r('orbit_3v1_full_s0')}", "ref:flee", "ref:idle",
                     "--curves", r("orbit_3v1_full_s0")]},
        "drone_2v1": {
            "needs": ["drone_2v1_full_s0"],
            "args": ["--pursuers", f"full={r('drone_2v1_full_s0')}", "ref:guidance",
                     "--evaders", f"full={r('drone_2v1_full_s0')}", "ref:flee", "ref:idle",
                     "--perturbation", str(PERTURBATION), "--curves", r("drone_2v1_full_s0")]},
        **{f"methods_{t}": methods(t) for t in ("orbit_2v1", "drone_2v1")},
        **{f"gauntlet_{t}": gauntlet(t) for t in ("orbit_2v1", "orbit_3v1", "drone_2v1")},
        "drone_2v1_obstacles": {
            "needs": ["drone_2v1_obstacles_full_s0", "drone_2v1_full_s0"],
            "args": ["--pursuers", f"obstacles={r('drone_2v1_obstacles_full_s0')}", "ref:guidance",
                     "--evaders", f"obstacles={r('drone_2v1_obstacles_full_s0')}", "ref:flee", "ref:idle",
                     "--team", r("drone_2v1_full_s0"), r("drone_2v1_obstacles_full_s0"),
                     "--curves", r("drone_2v1_obstacles_full_s0")]},
    }


def stale(runs: str, name: str, overrides: list[str], device: str, sizes: dict) -> str | None:
    """The config hash a finished run was trained on when it differs from what ``train/run.py`` would train now
    (the task file, its ablation and learner, ``--set``) or when its games, phases or iterations differ from the
    ones asked for (``sizes``: None takes the task file's for ``device``), else None."""
    from pewarp import evaluate as E
    from pewarp.config import config_hash, load_task

    task, ablation, _, algo = RUNS[name]
    ck = E.load_checkpoint_file(os.path.join(runs, name))
    cfg = load_task(task, list(overrides) + [f"train.algo={algo}"], ablation=ablation)
    want = dict(zip(("num_games", "phases", "iterations"), train_sizes(cfg, device, **sizes)))
    plan = ck.get("plan") or {}
    had = {"num_games": ck.get("num_games"), "phases": plan.get("phases"), "iterations": plan.get("iterations")}
    trained = ck["config_hash"]
    if trained != config_hash(cfg):
        return trained
    return None if had == want else f"{trained}-" + "x".join(str(had[k]) for k in want)


def sh(cmd: list[str], log) -> float:
    """Run a project tool in a subprocess (its output streamed); returns its wall time, raises on failure."""
    log("$ " + " ".join(shlex.quote(c) for c in cmd))
    t0 = time.time()
    rc = subprocess.call(cmd, cwd=REPO)
    if rc != 0:
        raise RuntimeError(f"exit {rc}: {' '.join(cmd[:4])} ...")
    return time.time() - t0


def sh_parallel(cmds: dict[str, list[str]], n: int, runs: str, log, done) -> None:
    """Run up to n tools at once, each one's output in <runs>/<name>.log, calling done(name, wall time) as each
    one succeeds. Raises after all have ended if any failed."""
    queue, running, failed = list(cmds), {}, []
    while queue or running:
        while queue and len(running) < n:
            name = queue.pop(0)
            path = os.path.join(runs, f"{name}.log")
            log(f"$ {' '.join(shlex.quote(c) for c in cmds[name])} > {path}")
            f = open(path, "w")
            running[name] = (subprocess.Popen(cmds[name], cwd=REPO, stdout=f, stderr=subprocess.STDOUT), f, time.time())
        time.sleep(1.0)
        for name, (proc, f, t0) in list(running.items()):
            if proc.poll() is None:
                continue
            f.close()
            del running[name]
            if proc.returncode == 0:
                wall = time.time() - t0
                log(f"{name}: done in {wall:.0f} s")
                done(name, wall)
            else:
                failed.append(name)
                log(f"{name}: exit {proc.returncode} (see {f.name})")
    if failed:
        raise RuntimeError(f"{len(failed)} run(s) failed: {', '.join(failed)}")


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--device", required=True, help="cpu or cuda:N: the training sizes follow it")
    p.add_argument("--runs", default=None, help="folder of the runs (default runs/reproduce_<cpu|gpu>)")
    p.add_argument("--out", default="docs", help="parent folder of the reports")
    p.add_argument("--only", nargs="+", default=None, help="reports to build (default: all)")
    p.add_argument("--skip_train", action="store_true", help="use the runs already in --runs")
    p.add_argument("--eval_device", default=None, help="device of the evaluations (default: --device)")
    p.add_argument("--parallel", type=int, default=1, metavar="N",
                   help="train up to N runs at once, each one's output in <runs>/<name>.log (a GPU runs several "
                        "side by side; on the 2-core CPU keep 1)")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="override for every training run (tests: tiny sizes)")
    p.add_argument("--num_games", type=positive_int, default=None, help="training games (default: the task's for the device)")
    p.add_argument("--phases", type=positive_int, default=None)
    p.add_argument("--iterations", type=positive_int, default=None)
    p.add_argument("--eval_games", type=positive_int, default=None, help="evaluation scenarios (default: each task's eval.num_games)")
    return p


def main(argv: list[str] | None = None) -> int:
    args = parser().parse_args(argv)
    argv = sys.argv[1:] if argv is None else argv
    kind = "gpu" if args.device.startswith("cuda") else "cpu"
    runs = args.runs or os.path.join("runs", f"reproduce_{kind}")
    plan = reports(runs)
    only = args.only or list(plan)
    bad = [x for x in only if x not in plan]
    if bad:
        print(f"error: unknown report '{bad[0]}': valid are {', '.join(plan)}", file=sys.stderr)
        return 2
    log = lambda m: print(f"[reproduce {time.strftime('%H:%M:%S')}] {m}", flush=True)  # noqa: E731
    command = "python train/reproduce.py " + " ".join(shlex.quote(a) for a in argv)
    py = sys.executable
    walls: dict[str, float] = {}
    wall_file = os.path.join(runs, "wall_times.json")
    if os.path.isfile(wall_file):
        with open(wall_file) as f:
            walls.update(json.load(f))
    try:
        needed = sorted({n for rep in only for n in plan[rep]["needs"]})
        finished = [n for n in needed if os.path.isfile(os.path.join(runs, n, "checkpoint.pt")) and n in walls]
        for name in finished if not args.skip_train else []:
            old = stale(runs, name, args.overrides, args.device,
                        {k: getattr(args, k) for k in ("num_games", "phases", "iterations")})
            if old:  # trained on another config: kept aside under its hash, and trained again
                aside = os.path.join(runs, f"{name}.stale-{old}")
                os.replace(os.path.join(runs, name), aside)
                walls.pop(name, None)
                log(f"{name} was trained on config {old} (hash, or hash-games x phases x iterations), not what is "
                    f"asked for now: moved to {aside}")
        held = [n for n in needed if n not in finished and not args.skip_train and os.path.exists(os.path.join(runs, n))]
        if held:  # not moved aside: another reproduce.py on these runs may be training it now
            raise ValueError(f"{os.path.join(runs, held[0])} holds a run with no wall time in {wall_file} (stopped "
                             "part-way, being trained by another reproduce.py, or not trained by this tool): move it "
                             "away to train it here, or pass --skip_train to use it as it is")
        todo = [n for n in needed if not (args.skip_train or n in finished and n in walls)]
        os.makedirs(runs, exist_ok=True)
        cmds = {}
        for name in todo:
            task, ablation, seed, algo = RUNS[name]
            cmd = [py, "train/run.py", "--task", task, "--ablation", ablation, "--seed", str(seed), "--algo", algo,
                   "--device", args.device, "--log_dir", runs, "--run_name", name]
            for flag in ("num_games", "phases", "iterations"):
                if getattr(args, flag):
                    cmd += [f"--{flag}", str(getattr(args, flag))]
            for o in args.overrides:
                cmd += ["--set", o]
            cmds[name] = cmd

        def done(name: str, wall: float) -> None:
            walls[name] = wall
            merged = {}
            if os.path.isfile(wall_file):  # another reproduce.py on the same runs may have added its own since
                with open(wall_file) as f:
                    merged = json.load(f)
            merged.update(walls)
            walls.update(merged)
            with open(wall_file, "w") as f:
                json.dump(merged, f, indent=1)

        if args.parallel <= 1:
            for name, cmd in cmds.items():
                done(name, sh(cmd, log))
        else:
            sh_parallel(cmds, args.parallel, runs, log, done)
        for rep in only:
            dest = os.path.join(args.out, f"{rep}_{kind}")
            cmd = [py, "train/eval.py", "--device", args.eval_device or args.device, *plan[rep]["args"], "--report", dest]
            if args.eval_games:
                cmd += ["--num_games", str(args.eval_games)]
            t_eval = sh(cmd, log)
            from pewarp import evaluate as E

            lines = [f"Made by `{command}` on `{args.device}`; evaluation {t_eval:.0f} s on "
                     f"`{args.eval_device or args.device}`.", "", "| run | task | ablation | seed | learner | config | training wall time |",
                     "|---|---|---|---|---|---|---|"]
            if args.parallel > 1:
                lines[0] += (f" Up to {args.parallel} training runs shared the device at once, so each one's wall "
                             "time below is longer than it would be alone.")
            for name in plan[rep]["needs"]:
                ck = E.load_checkpoint_file(os.path.join(runs, name))
                w = walls.get(name)
                _, ablation, seed, algo = RUNS[name]
                lines.append(f"| `{name}` | {ck['task']} | {ablation} | {seed} | {algo} | `{ck['config_hash']}` | "
                             + (f"{w:.0f} s |" if w is not None else "n/a |"))
            path = os.path.join(dest, "report.md")
            with open(path) as f:
                body = f.read()
            head, rest = body.split("\n", 1)
            with open(path, "w") as f:
                f.write(head + "\n\n" + "\n".join(lines) + "\n" + rest)
            log(f"wrote {path}")
    except (RuntimeError, OSError, ValueError) as e:  # a failed tool, a file, a bad task or checkpoint (ConfigError)
        print(f"error: {e}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
