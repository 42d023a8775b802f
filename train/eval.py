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
import json
import os
import shlex
import sys
import time

# `python train/X.py` puts train/ on sys.path, not the repository root, and `train` is no installed package: add it
sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from pewarp import figures as FIG  # noqa: E402
from pewarp import tables as T  # noqa: E402
from pewarp.config import ConfigError, error_line  # noqa: E402
from train._common import ensure_writable, evaluation_config, positive_int  # noqa: E402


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
    from pewarp.selfplay import distributed as D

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


def run(args, command: str) -> int:
    from pewarp import evaluate as E
    from pewarp.config import config_hash
    from pewarp.selfplay import distributed as D

    main_rank = D.is_main()  # under torchrun every rank plays its share of the match-ups; rank 0 reports

    t0 = time.time()
    from pewarp import league as LG

    league_specs = LG.expand(args.league)
    exploit_specs = [x.rsplit("@", 1)[0] if "@" in x else x for x in args.exploit]
    all_specs = ([args.pursuer, args.evader] + args.pursuers + args.evaders + args.team + args.ablation
                 + [args.ablation_evader, args.team_evader] + [LG.split_label(x)[1].rsplit("@", 1)[0]
                                                             for x in league_specs] + exploit_specs
                 + [args.compare])
    all_specs = [LG.split_label(s)[1] for s in all_specs if s]
    if not all_specs and not args.mismatch_scaling:
        raise ValueError("nothing to evaluate: give --pursuer/--evader, --pursuers/--evaders, --team, --ablation, "
                         "--league or --exploit")
    for text in args.exploit:  # every target complete (side and budget) before anything runs
        exploit_target(text, args.side, args.budget_iterations)
    for flag, val in (("--side", args.side), ("--budget_iterations", args.budget_iterations),
                      ("--compare", args.compare), ("--exploit_out", args.exploit_out)):
        if val is not None and not args.exploit:
            raise ValueError(f"{flag} goes with --exploit")
    if args.exploit_games is not None and not (args.exploit or args.ablation_exploit):
        raise ValueError("--exploit_games goes with --exploit or --ablation_exploit")
    if args.ablation_exploit and not args.ablation:
        raise ValueError("--ablation_exploit goes with --ablation (the runs whose pursuers it attacks)")
    if args.side is not None and args.side not in ("pursuer", "evader"):
        raise ValueError(f"--side must be pursuer or evader (the side to freeze), got '{args.side}'")
    if args.report and main_rank:
        ensure_writable(args.report, folder=True)  # before the evaluations, not after them
    from pewarp.engine import resolve_device

    args.device = resolve_device(args.device)  # (under torchrun: the rank's device, checked again)
    import platform

    device_text = (f"{args.device}" + (f" ({os.cpu_count()}-core CPU, {platform.machine()})"
                                        if args.device == "cpu" else ""))
    cfg = evaluation_config(args.task, args.preset, args.overrides, all_specs)
    kw = {"num_games": args.num_games, "seed": args.seed, "device": args.device}
    G = args.num_games or cfg["eval"]["num_games"]
    seed = cfg["eval"]["seed"] if args.seed is None else args.seed
    out: dict = {"command": command, "config_hash": config_hash(cfg), "task": cfg["task"], "num_games": G, "seed": seed}
    md: list[str] = [f"# Evaluation report: {cfg['task']}", "",
                     f"Command: `{command}`", "",
                     f"Evaluation task `{cfg['task']}` ({cfg['domain']}), config hash `{config_hash(cfg)}`, "
                     f"{G} fixed-seed scenarios (seed {seed}), final cone L = {cfg['curriculum']['L'][1]:g}, "
                     f"theta = {cfg['curriculum']['theta'][1]:g} deg, "
                     f"{'actions sampled from the trained policies (--stochastic)' if args.stochastic else 'deterministic actions'}, "
                     "each game played once. "
                     "Capture time and pursuers' delta-v are means over captured games; the interval is the 95% Wilson "
                     "score interval of the success rate.", ""]
    cache: dict = {}

    def pol(text: str, side: str, c=cfg):
        label, spec = LG.split_label(text)
        key = (label, spec, side, config_hash(c) if spec.startswith("ref:") else None)
        if key not in cache:
            cache[key] = E.load_policy(spec, side, c, args.device, label, stochastic=args.stochastic)
        return cache[key]

    def provenance(specs) -> str:
        lines, seen = [], set()
        for s in specs:
            if (s.label, s.source) in seen:
                continue
            seen.add((s.label, s.source))
            h = f", trained config `{s.config_hash}`" if s.config_hash else ""
            ab = f", ablation `{s.ablation}`" if s.ablation else ""
            lines.append(f"- `{s.label}`: `{s.source}`{h}{ab}")
        return "\n".join(lines)

    def log(msg: str) -> None:
        if main_rank:
            print(f"[{time.time() - t0:6.1f} s] {msg}", flush=True)

    first_pair = None
    mm_head = ["mismatch mean [m]", "mismatch p95 [m]"] if args.mismatch else []

    def mm_cells(s: dict) -> list[str]:
        return [T.num(s.get("mismatch_mean_m"), "{:,.2f}"), T.num(s.get("mismatch_p95_m"), "{:,.2f}")] if mm_head else []

    figs = []
    if args.report and main_rank:
        os.makedirs(args.report, exist_ok=True)
    # -------------------------------------------------------------- single match
    if args.pursuer or args.evader:
        if not (args.pursuer and args.evader):
            raise ValueError("--pursuer and --evader go together")
        p, e = pol(args.pursuer, "pursuer"), pol(args.evader, "evader")
        s = E.evaluate_many([(cfg, p, e, {"mismatch": args.mismatch, **kw})])[0]
        log(f"{p.label} vs {e.label}: success {T.pct(s['success_rate'])} [{T.pct(s['ci_low'])}, {T.pct(s['ci_high'])}]")
        out["match"] = {"pursuer": p.label, "evader": e.label, "summary": s}
        md += ["## Match-up", "", T.md_table(["pursuer", "evader"] + T.summary_head(cfg) + mm_head,
                                             [[p.label, e.label] + T.summary_row(s) + mm_cells(s)]), "",
               provenance([p, e]), ""]
        first_pair = (p, e)
    # -------------------------------------------------------------- cross-play
    if args.pursuers or args.evaders:
        if not (args.pursuers and args.evaders):
            raise ValueError("--pursuers and --evaders go together")
        P = [pol(x, "pursuer") for x in args.pursuers]
        V = [pol(x, "evader") for x in args.evaders]
        mat = E.cross_play(cfg, P, V, mismatch=args.mismatch, **kw)
        for p, row in zip(P, mat):
            for e, s in zip(V, row):
                log(f"{p.label} vs {e.label}: success {T.pct(s['success_rate'])}")
        out["cross_play"] = {"pursuers": [p.label for p in P], "evaders": [e.label for e in V], "summaries": mat}
        head = ["pursuer \\ evader"] + [e.label for e in V]
        md += ["## Cross-play: pursuit success rate (Tables 6, 11)", "",
               T.md_table(head, [[p.label] + [f"{T.pct(s['success_rate'])} [{T.pct(s['ci_low'])}, {T.pct(s['ci_high'])}]"
                                               for s in row] for p, row in zip(P, mat)]), "",
               "## Cross-play: average capture time [s] over captured games (Tables 7, 12)", "",
               T.md_table(head, [[p.label] + [T.num(s["capture_time"], "{:,.1f}") for s in row] for p, row in zip(P, mat)]), "",
               "## Cross-play: pursuers' delta-v [m/s] over captured games (Table 7)", "",
               T.md_table(head, [[p.label] + [T.num(s["dv_pursuers"], "{:,.2f}") for s in row] for p, row in zip(P, mat)]), "",
               "## Cross-play: all metrics", "",
               T.md_table(["pursuer", "evader"] + T.summary_head(cfg) + mm_head,
                          [[p.label, e.label] + T.summary_row(s) + mm_cells(s) for p, row in zip(P, mat)
                           for e, s in zip(V, row)]), "",
               provenance(P + [v for v in V if v not in P]), ""]
        first_pair = first_pair or (P[0], V[0])
    # -------------------------------------------------------------- held-out gauntlet
    if args.gauntlet:
        from pewarp import gauntlet as GT

        g = GT.load_gauntlet(args.gauntlet, args.gauntlet_runs)
        cands = {"pursuer": [pol(x, "pursuer") for x in (args.pursuers or ([args.pursuer] if args.pursuer else []))],
                 "evader": [pol(x, "evader") for x in (args.evaders or ([args.evader] if args.evader else []))]}
        if not cands["pursuer"] and not cands["evader"]:
            raise ValueError("--gauntlet needs candidates: --pursuers/--evaders (or --pursuer/--evader)")
        res = GT.evaluate_gauntlet(cfg, g, {k: v for k, v in cands.items() if v}, **kw)
        for side, rows in res.items():
            for r in rows:
                log(f"gauntlet: {side} {r['label']}: mean {T.pct(r['mean'])}, worst {T.pct(r['worst'])} "
                    f"({r['worst_member']})")
        out["gauntlet"] = {"file": args.gauntlet, "runs": args.gauntlet_runs, **res}
        md += GT.markdown(g, res)
    # -------------------------------------------------------------- perturbation
    if args.perturbation is not None:
        P = [pol(x, "pursuer") for x in (args.pursuers or ([args.pursuer] if args.pursuer else []))]
        ev = args.evaders[0] if args.evaders else args.evader
        if not P or not ev:
            raise ValueError("--perturbation needs pursuers and an evader (--pursuer/--evader or --pursuers/--evaders)")
        e = pol(ev, "evader")
        rows = E.perturbed(cfg, P, e, sigma=args.perturbation, **kw)
        for p, r in zip(P, rows):
            log(f"{p.label} perturbed: {T.pct(r['nominal']['success_rate'])} -> {T.pct(r['perturbed']['success_rate'])}")
        out["perturbation"] = {"sigma": args.perturbation, "evader": e.label,
                               "rows": [{"pursuer": p.label, **r} for p, r in zip(P, rows)]}
        md += [f"## Nominal vs perturbed (Table 8): sigma_a = {args.perturbation:g} of the control authority, "
               f"evader `{e.label}`", "",
               f"Perturbed config hash `{rows[0]['config_hash_perturbed']}` (`--set game.perturbation={args.perturbation:g}`"
               " on the evaluation task).", "",
               T.md_table(["pursuer", "success (nominal)", "success (perturbed)", "relative change", "CI perturbed"],
                          [[p.label, T.pct(r["nominal"]["success_rate"]), T.pct(r["perturbed"]["success_rate"]),
                            T.pct(r["relative_change"]),
                            f"[{T.pct(r['perturbed']['ci_low'])}, {T.pct(r['perturbed']['ci_high'])}]"]
                           for p, r in zip(P, rows)]), ""]
    # -------------------------------------------------------------- team size
    if args.team:
        rows, specs, jobs = [], [], []
        for text in args.team:
            label, spec = LG.split_label(text)
            ck = E.load_checkpoint_file(spec)
            c = E.eval_config(ck["cfg"], args.overrides)
            p = pol(text, "pursuer", c)
            e = pol(args.team_evader, "evader", c) if args.team_evader else pol(text, "evader", c)
            jobs.append((c, p, e, kw))
        for (c, p, e, _), s in zip(jobs, E.evaluate_many(jobs)):
            log(f"team {p.label} ({c['game']['num_pursuers']}v1): success {T.pct(s['success_rate'])}")
            rows.append([f"{c['game']['num_pursuers']} vs. 1", p.label, e.label, f"`{config_hash(c)}`"] + T.summary_row(s))
            specs += [p, e]
            out.setdefault("team", []).append({"pursuer": p.label, "evader": e.label, "num_pursuers": c["game"]["num_pursuers"],
                                               "config_hash": config_hash(c), "summary": s})
        md += ["## Team size (Table 9): each run in its own task", "",
               T.md_table(["scenario", "pursuers", "evader", "config"] + T.summary_head(cfg), rows), "",
               provenance(list({id(s): s for s in specs}.values())), ""]
    # -------------------------------------------------------------- ablation
    if args.ablation:
        e = pol(args.ablation_evader or "ref:flee", "evader")
        rows, specs = [], [e]
        order = {"baseline": 0, "cl": 1, "pred": 2, "full": 3}
        P = sorted((pol(x, "pursuer") for x in args.ablation), key=lambda p: order.get(p.ablation or "", 9))
        names = {"baseline": "Baseline PPO", "cl": "PPO + CL", "pred": "PPO + R prediction", "full": "Full method"}
        for p, s in zip(P, E.evaluate_many([(cfg, p, e, kw) for p in P])):
            log(f"ablation {p.label} ({p.ablation}): success {T.pct(s['success_rate'])}")
            rows.append([names.get(p.ablation, p.ablation or "?"), p.label] + T.summary_row(s))
            specs.append(p)
            out.setdefault("ablation", []).append({"variant": p.ablation, "pursuer": p.label, "source": p.source,
                                                   "evader": e.label, "summary": s})
        md += [f"## Ablation (Table 5): pursuers against the fixed evader `{e.label}`", "",
               T.md_table(["configuration", "pursuers"] + T.summary_head(cfg), rows), "", provenance(specs), ""]
    if not main_rank:  # the rest (league and exploitability refused under torchrun, figures, files) is rank 0's
        return 0
    # -------------------------------------------------------------- league
    if league_specs:
        md += league_section(args, cfg, league_specs, kw, out, figs, device_text, log)
    # -------------------------------------------------------------- exploitability
    if args.exploit:
        md += exploit_section(args, cfg, out, device_text, log)
    if args.ablation and args.ablation_exploit:
        md += ablation_strength_section(args, out, device_text, log)
    # -------------------------------------------------------------- mismatch against the offset
    if args.mismatch_scaling:
        md += scaling_section(args, cfg, kw, out, figs, device_text, log)
    # -------------------------------------------------------------- figures
    if args.report:
        if args.curves:
            f = FIG.plot_learning_curves(args.curves, os.path.join(args.report, "learning_curves.png"))
            figs.append(("Learning curves of both sides (TensorBoard logs of "
                         f"`{args.curves}`: Game/success_rate, Train/mean_return)", f))
        if first_pair and not args.no_trajectory:
            p, e = first_pair
            res = E.evaluate(cfg, p, e, record=True, **kw)
            g = FIG.representative_game(res)
            f1 = FIG.plot_trajectory(res, os.path.join(args.report, "trajectory.png"), g)
            f2 = FIG.plot_distance_angle(res, os.path.join(args.report, "distance_angle.png"), g)
            figs.append((f"3D trajectories of game {g} (`{p.label}` vs `{e.label}`), capture cone at the final state", f1))
            figs.append((f"Distance and angle to the evader over time, game {g}, L and theta marked", f2))
        if figs:
            md += ["## Figures", ""]
            for cap, f in figs:
                md += [f"{cap}:", "", f"![{os.path.basename(f)}]({os.path.basename(f)})", ""]
        md += [f"_Generated in {time.time() - t0:.0f} s on {args.device}._", ""]
        with open(os.path.join(args.report, "report.md"), "w") as fh:
            fh.write("\n".join(md))
        with open(os.path.join(args.report, "results.json"), "w") as fh:
            json.dump(out, fh, indent=1, default=float)
        log(f"wrote {os.path.join(args.report, 'report.md')}")
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(out, fh, indent=1, default=float)
    if not args.report:
        print("\n".join(md))
    return 0


def league_section(args, cfg, specs, kw, out, figs, device_text, log) -> list[str]:
    """Ratings over a league (pewarp/league.py): the rating table, the pairings, the snapshots' ratings over training."""
    from pewarp import league as LG

    P, V = LG.parse(specs, cfg, args.device)
    log(f"league: {len(P)} pursuers x {len(V)} evaders x {kw['num_games'] or cfg['eval']['num_games']} games")
    res = LG.play(cfg, P, V, num_games=kw["num_games"], seed=kw["seed"], device=args.device, mismatch=True)
    log(f"league played in {res.wall_s:.1f} s")
    table = LG.fit(res, seed=args.rating_seed)
    import openskill

    mp = LG.MODEL
    md = ["## League ratings (openskill)", "",
          f"{len(P)} pursuers x {len(V)} evaders, {res.num_games} games per pairing on the same fixed-seed scenarios, "
          f"played as one batched evaluation of {len(P) * len(V) * res.num_games:,} games in {res.wall_s:.1f} s on "
          f"{device_text}.", "",
          f"Ratings: openskill {getattr(openskill, '__version__', '')} Plackett-Luce, mu0 = {mp['mu']:g}, "
          f"sigma0 = {mp['sigma']:.4g}, beta = {mp['beta']:.4g}, tau = {mp['tau']:.4g}, kappa = {mp['kappa']:g}; one "
          "match per game (two one-player teams); ranked by the ordinal mu - 3 sigma. A game is won by the side not at "
          "fault: the pursuers win captures and the evader's faults (keep-in, evader crash), the evader time-outs and "
          "the pursuers' faults (collision, pursuer crash). Games are rated in an order that interleaves the pairings "
          f"(seed {args.rating_seed}). The references are fixed anchors: first rated among themselves from the prior, "
          "then frozen while the learned players are rated against them and each other.", "",
          T.md_table(T.RATING_HEAD, T.rating_rows(res)), ""]
    head = ["pursuer \\ evader"] + [f"`{v.name}`" for v in V]
    md += ["### Pursuers' win rate per pairing", "",
           T.md_table(head, [[f"`{p.name}`"] + [T.pct(res.summaries[i][j]["pursuer_win_rate"]) for j in range(len(V))]
                             for i, p in enumerate(P)]), ""]
    rows = []
    for i, p in enumerate(P):
        for j, v in enumerate(V):
            s = res.summaries[i][j]
            pred = LG.predicted_win(table, (p.name, "pursuer"), (v.name, "evader"))
            rows.append([f"`{p.name}`", f"`{v.name}`", T.pct(s["pursuer_win_rate"]), T.pct(pred), T.pct(s["success_rate"]),
                         T.num(s["capture_time"], "{:,.0f}"), T.pct(s["rate_keepin"]), T.pct(s["rate_collision"]),
                         T.num(s["mismatch_mean_m"], "{:,.2f}"), T.num(s["mismatch_p95_m"], "{:,.2f}")])
    mm = res.mismatch or {}
    md += ["### All pairings, with the model mismatch of the prediction", "",
           f"The mismatch is the distance between the CW prediction over t_p = {mm.get('tp', float('nan')):g} s (what "
           "R_pred uses) and the relative position the truth reaches after t_p from the same state without control, at "
           f"every decision of every game (pewarp/mismatch.py); over the whole league {mm.get('count', 0):,} samples, mean "
           f"{T.num(mm.get('mean_m'), '{:,.2f}')} m, 95th percentile {T.num(mm.get('p95_m'), '{:,.2f}')} m.", "",
           T.md_table(["pursuer", "evader", "pursuers' win", "predicted (ratings)", "capture", "capture time [s]",
                       "keep-in", "collision", "mismatch mean [m]", "mismatch p95 [m]"], rows), ""]
    out["league"] = {"players": {f"{k[0]}:{k[1]}": v for k, v in table.items()}, "num_games": res.num_games,
                     "wall_s": res.wall_s, "model": mp, "rating_seed": args.rating_seed, "mismatch": mm,
                     "pairings": [{"pursuer": p.name, "evader": v.name, "summary": res.summaries[i][j]}
                                  for i, p in enumerate(P) for j, v in enumerate(V)],
                     "snapshots": {r: {k: v for k, v in s.items() if k != "trained"} | {"trained": {str(a): b for a, b in
                                   s["trained"].items()}} for r, s in LG.snapshot_series(res).items()}}
    if args.report:
        f = FIG.plot_league_snapshots(res, os.path.join(args.report, "league_ratings.png"))
        if f:
            figs.append(("Ratings of the run's phase snapshots over training (mu with 3 sigma bars, mu - 3 sigma dotted), "
                         "the references as dashed lines", f))
    return md


def ablation_strength_section(args, out, device_text, log) -> list[str]:
    """Table 5 with exploitability: each ablation run's pursuers frozen, a fresh evader trained against them."""
    from pewarp import exploit as X

    names = {"baseline": "Baseline PPO", "cl": "PPO + CL", "pred": "PPO + R prediction", "full": "Full method"}
    rows, by_variant = [], {}
    for a in out["ablation"]:
        spec = a["source"]
        log(f"ablation strength: {a['pursuer']} ({a['variant']}): a fresh evader for {args.ablation_exploit} "
            "iterations")
        r = X.best_response(spec, "pursuer", args.ablation_exploit, num_games=args.exploit_games,
                            eval_games=args.num_games, seed=args.seed or 0, device=args.device)
        a["exploit"] = {k: r[k] for k in ("best_response", "compare", "gap", "train_wall_s", "samples", "iterations")}
        w = r["best_response"]
        by_variant.setdefault(a["variant"], []).append(w["win_rate"])
        rows.append([names.get(a["variant"], a["variant"] or "?"), a["pursuer"], T.pct(a["summary"]["success_rate"]),
                     f"{T.pct(w['win_rate'])} [{T.pct(w['ci'][0])}, {T.pct(w['ci'][1])}]",
                     T.pct(r["compare"]["win_rate"]) if r["compare"] else "n/a", f"{r['train_wall_s']:.0f} s"])
    mean = [[names.get(v, v), str(len(x)), T.pct(sum(x) / len(x)), T.pct(max(x))] for v, x in by_variant.items()]
    return [f"## Ablation by strength (Table 5 with exploitability): {args.ablation_exploit} iterations of a fresh "
            "evader against each run's pursuers", "",
            f"Each row freezes the run's final pursuers and trains a fresh evader against them alone ({device_text}, "
            "pewarp/exploit.py: one phase, no anchors, the run's own task settings); its win rate over the "
            "evaluation's scenarios by the league's rule is what a cheap opponent takes from those pursuers. Success "
            "is against the fixed evader of the table above; the partner's win rate is the run's own evader's.", "",
            T.md_table(["configuration", "pursuers", "success (fixed evader)", "fresh evader's win rate [95% CI]",
                        "own evader's win rate", "best response's training"], rows), "",
            T.md_table(["configuration", "runs", "mean exploitability", "worst"], mean), ""]


def exploit_target(text: str, side: str | None, budget: int | None) -> tuple[str, str, int]:
    """``--exploit`` SPEC, SPEC@SIDE or SPEC@SIDE:K (K: this one's PPO iterations instead of --budget_iterations)."""
    spec, k = text, budget
    if "@" in text:
        spec, tail = text.rsplit("@", 1)
        side_text, _, ktext = tail.partition(":")
        if side_text not in ("pursuer", "evader"):
            raise ValueError(f"{text}: the side after @ must be pursuer or evader, got '{side_text}'")
        side = side_text
        if ktext:
            if not ktext.isdigit() or int(ktext) < 1:
                raise ValueError(f"{text}: the budget after ':' must be a positive number of iterations")
            k = int(ktext)
    if side is None:
        raise ValueError(f"--exploit {text}: give --side pursuer|evader (the side to freeze) or write SPEC@SIDE")
    if not k:
        raise ValueError(f"--exploit {text}: give --budget_iterations K or write SPEC@SIDE:K")
    return spec, side, k


def exploit_section(args, cfg, out, device_text, log) -> list[str]:
    """Exploitability by trained best responses (pewarp/exploit.py)."""
    from pewarp import exploit as X

    import re

    def progress(line: str, **_) -> None:
        """The runner's progress line every 10 iterations and at the end."""
        m = re.search(r"\((\d+)/(\d+)\)", line)
        if m and (int(m.group(1)) % 10 == 0 or m.group(1) == m.group(2)):
            log(f"  {line}")

    results = []
    for k, text in enumerate(args.exploit):
        spec, side, budget = exploit_target(text, args.side, args.budget_iterations)
        base = cfg if spec.startswith("ref:") or args.task else None
        log(f"exploit {spec} ({side} frozen): training a fresh {X.other(side)} for {budget} iterations")
        out_dir = os.path.join(args.exploit_out, f"br_{k}_{X.other(side)}") if args.exploit_out else None
        r = X.best_response(spec, side, budget, base, compare=args.compare,
                            num_games=args.exploit_games, eval_games=args.num_games, seed=args.seed or 0,
                            device=args.device, overrides=args.overrides, out_dir=out_dir, print_fn=progress)
        log(f"  best response {T.pct(r['best_response']['win_rate'])} (untrained {T.pct(r['untrained']['win_rate'])}, "
            f"comparison {T.pct(r['compare']['win_rate']) if r['compare'] else 'n/a'}) after {r['train_wall_s']:.0f} s")
        results.append(r)
    out["exploit"] = [{k: v for k, v in r.items()} for r in results]
    return ["## Exploitability by a trained best response", "",
            f"Each row freezes one side and trains a fresh learner of the other side against it alone with the "
            f"project's PPO (SelfPlayRunner, one phase, no warm-up, no anchors unless the frozen side is a reference, "
            f"the task's network, PPO and curriculum settings), on {device_text}. Win rates are the learner's side's, by "
            "the league's rule (the side not at fault wins), over the evaluation's fixed-seed scenarios at the final "
            "cone with mean actions, with 95% Wilson intervals. The gap between the best response and the comparison "
            "(by default the run's own other side: its own cross-play figure) is a lower bound on the frozen side's "
            "exploitability.", "",
            T.md_table(X.HEAD, X.rows(results)), ""]


def scaling_section(args, cfg, kw, out, figs, device_text, log) -> list[str]:
    """The mismatch against the offset from the reference orbit (pewarp.evaluate.mismatch_scaling)."""
    from pewarp import evaluate as E
    from pewarp.dynamics import circular_orbit, get_rules

    if not circular_orbit(get_rules(cfg["domain"])):
        raise ValueError(f"--mismatch_scaling is for orbital relative motion (the {cfg['domain']} domain's prediction "
                         f"has no model error to grow)")
    rows = E.mismatch_scaling(cfg, num_games=min(int(kw["num_games"] or cfg["eval"]["num_games"]), 500), seed=kw["seed"],
                           device=args.device)
    log("mismatch scaling: " + ", ".join(f"s={r['scale']:g}: {r['mean_m']:.2f} m" for r in rows))
    out["mismatch_scaling"] = rows
    md = ["## Model mismatch against the offset from the reference orbit", "",
          "The task's initial states with every position and velocity (the reference trajectory's too) multiplied by s, "
          "both sides holding still; the mismatch of the first decision's state (CW over t_p against the nonlinear truth "
          f"after t_p, zero control), on {device_text}. The CW model drops the second-order terms of the differential "
          "gravity, so the error should grow as s^2: the slope is the log-log slope from the row above.", "",
          T.md_table(["s", "evader's offset from the reference point [km]", "mismatch mean [m]", "mismatch p95 [m]",
                      "mean / s^2 [m]", "slope"],
                     [[f"{r['scale']:g}", f"{r['offset'] / 1000:,.1f}", f"{r['mean_m']:,.3f}", f"{r['p95_m']:,.3f}",
                       f"{r['per_s2']:.3f}", f"{r['slope']:.3f}" if "slope" in r else ""] for r in rows]), ""]
    if args.report:
        plt = FIG._plt()
        fig, ax = plt.subplots(figsize=(5.5, 3.8))
        x = [r["offset"] / 1000 for r in rows]
        ax.loglog(x, [rows[0]["mean_m"] * (xi / x[0]) ** 2 for xi in x], "-", color="0.6", lw=4, alpha=0.5,
                  label="slope 2 through the first mean")
        ax.loglog(x, [r["mean_m"] for r in rows], "o-", label="mean")
        ax.loglog(x, [r["p95_m"] for r in rows], "s--", label="95th percentile")
        ax.minorticks_off()
        ax.set_xticks(x, [f"{v:,.0f}" for v in x])
        ax.set_xlabel("evader's offset from the reference point [km]")
        ax.set_ylabel("CW prediction error after t_p [m]")
        ax.set_title(f"{cfg['task']}: model mismatch over t_p = {cfg['curriculum']['tp'][1]:g} s")
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=8)
        fig.tight_layout()
        f = os.path.join(args.report, "mismatch_scaling.png")
        fig.savefig(f, dpi=90)
        plt.close(fig)
        figs.append(("Model mismatch against the offset (log-log), with a slope-2 line", f))
    return md


if __name__ == "__main__":
    sys.exit(main())
