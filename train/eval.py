#!/usr/bin/env python3
"""Evaluate trained policies (and reference opponents): the paper's Section 4 tables and figures.

A policy SPEC is a run directory (its checkpoint.pt), a checkpoint file, or ref:NAME (guidance, cw,
pursuit, flee, heuristic, idle; see pewarp/opponents.py); prefix LABEL= to name it in the tables.

    # one match-up, 1000 fixed-seed scenarios of the run's task, final cone, deterministic actions
    python train/eval.py --pursuer runs/A --evader runs/A
    # cross-play matrix (Tables 6/11/12), perturbed runs (Table 8), figures, a Markdown report
    python train/eval.py --pursuers ours=runs/A ppo=runs/B ref:guidance --evaders ours=runs/A ppo=runs/B ref:flee \\
        --perturbation 0.05 --curves runs/A --report reports/orbit
    # team size (Table 9): each run against its own evader, in its own task
    python train/eval.py --team runs/orbit_2v1 runs/orbit_3v1 --report reports/team
    # ablation (Table 5): the pursuers of each run against one fixed evader
    python train/eval.py --ablation runs/base runs/cl runs/pred runs/full --ablation_evader runs/full --report reports/abl
"""

from __future__ import annotations

import argparse
import json
import os
import shlex
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from pewarp.config import ConfigError, error_line  # noqa: E402


def positive_int(text: str) -> int:
    v = int(text)
    if v < 1:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {v}")
    return v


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
    p.add_argument("--curves", default=None, metavar="RUN", help="learning curves from this run's TensorBoard logs")
    p.add_argument("--no_trajectory", action="store_true", help="skip the trajectory figures")
    p.add_argument("--stochastic", action="store_true",
                   help="sample the trained policies' actions from their Gaussian (as in training) instead of the mean")
    p.add_argument("--report", default=None, metavar="DIR", help="write DIR/report.md and its PNGs")
    p.add_argument("--json", default=None, metavar="FILE", help="write every summary as JSON")
    return p


def split_label(text: str) -> tuple[str | None, str]:
    if "=" in text and not text.startswith("ref:") and not os.path.exists(text):
        label, spec = text.split("=", 1)
        return label, spec
    if text.startswith("ref:") or "=" not in text:
        return None, text
    return None, text


def main(argv: list[str] | None = None) -> int:
    args = parser().parse_args(argv)
    command = "python train/eval.py " + " ".join(shlex.quote(a) for a in (sys.argv[1:] if argv is None else argv))
    try:
        return run(args, command)
    except (ConfigError, OSError, ValueError) as e:  # bad input files included (CheckpointError is a ValueError)
        print(error_line(e), file=sys.stderr)
        return 2


def run(args, command: str) -> int:
    from pewarp import evaluate as E
    from pewarp.config import config_hash, load_task

    t0 = time.time()
    all_specs = ([args.pursuer, args.evader] + args.pursuers + args.evaders + args.team + args.ablation
                 + [args.ablation_evader, args.team_evader])
    all_specs = [split_label(s)[1] for s in all_specs if s]
    if not all_specs:
        raise ValueError("nothing to evaluate: give --pursuer/--evader, --pursuers/--evaders, --team or --ablation")
    runs = [s for s in all_specs if not s.startswith("ref:")]
    if args.task:
        base = load_task(args.task, preset=args.preset)
    elif runs:
        base = E.load_checkpoint_file(runs[0])["cfg"]
    else:
        raise ValueError("only reference policies: give --task")
    cfg = E.eval_config(base, args.overrides)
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
        label, spec = split_label(text)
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
        print(f"[{time.time() - t0:6.1f} s] {msg}", flush=True)

    first_pair = None
    # -------------------------------------------------------------- single match
    if args.pursuer or args.evader:
        if not (args.pursuer and args.evader):
            raise ValueError("--pursuer and --evader go together")
        p, e = pol(args.pursuer, "pursuer"), pol(args.evader, "evader")
        s = E.evaluate(cfg, p, e, **kw).summary
        log(f"{p.label} vs {e.label}: success {E.pct(s['success_rate'])} [{E.pct(s['ci_low'])}, {E.pct(s['ci_high'])}]")
        out["match"] = {"pursuer": p.label, "evader": e.label, "summary": s}
        md += ["## Match-up", "", E.md_table(["pursuer", "evader"] + E.SUMMARY_HEAD,
                                             [[p.label, e.label] + E.summary_row(s)]), "", provenance([p, e]), ""]
        first_pair = (p, e)
    # -------------------------------------------------------------- cross-play
    if args.pursuers or args.evaders:
        if not (args.pursuers and args.evaders):
            raise ValueError("--pursuers and --evaders go together")
        P = [pol(x, "pursuer") for x in args.pursuers]
        V = [pol(x, "evader") for x in args.evaders]
        mat = []
        for p in P:
            row = []
            for e in V:
                s = E.evaluate(cfg, p, e, **kw).summary
                log(f"{p.label} vs {e.label}: success {E.pct(s['success_rate'])}")
                row.append(s)
            mat.append(row)
        out["cross_play"] = {"pursuers": [p.label for p in P], "evaders": [e.label for e in V], "summaries": mat}
        head = ["pursuer \\ evader"] + [e.label for e in V]
        md += ["## Cross-play: pursuit success rate (Tables 6, 11)", "",
               E.md_table(head, [[p.label] + [f"{E.pct(s['success_rate'])} [{E.pct(s['ci_low'])}, {E.pct(s['ci_high'])}]"
                                               for s in row] for p, row in zip(P, mat)]), "",
               "## Cross-play: average capture time [s] over captured games (Tables 7, 12)", "",
               E.md_table(head, [[p.label] + [E.num(s["capture_time"], "{:,.1f}") for s in row] for p, row in zip(P, mat)]), "",
               "## Cross-play: pursuers' delta-v [m/s] over captured games (Table 7)", "",
               E.md_table(head, [[p.label] + [E.num(s["dv_pursuers"], "{:,.2f}") for s in row] for p, row in zip(P, mat)]), "",
               "## Cross-play: all metrics", "",
               E.md_table(["pursuer", "evader"] + E.SUMMARY_HEAD,
                          [[p.label, e.label] + E.summary_row(s) for p, row in zip(P, mat) for e, s in zip(V, row)]), "",
               provenance(P + [v for v in V if v not in P]), ""]
        first_pair = first_pair or (P[0], V[0])
    # -------------------------------------------------------------- perturbation
    if args.perturbation is not None:
        P = [pol(x, "pursuer") for x in (args.pursuers or ([args.pursuer] if args.pursuer else []))]
        ev = args.evaders[0] if args.evaders else args.evader
        if not P or not ev:
            raise ValueError("--perturbation needs pursuers and an evader (--pursuer/--evader or --pursuers/--evaders)")
        e = pol(ev, "evader")
        rows = E.perturbed(cfg, P, e, sigma=args.perturbation, **kw)
        for p, r in zip(P, rows):
            log(f"{p.label} perturbed: {E.pct(r['nominal']['success_rate'])} -> {E.pct(r['perturbed']['success_rate'])}")
        out["perturbation"] = {"sigma": args.perturbation, "evader": e.label,
                               "rows": [{"pursuer": p.label, **r} for p, r in zip(P, rows)]}
        md += [f"## Nominal vs perturbed (Table 8): sigma_a = {args.perturbation:g} of the control authority, "
               f"evader `{e.label}`", "",
               f"Perturbed config hash `{rows[0]['config_hash_perturbed']}` (`--set game.perturbation={args.perturbation:g}`"
               " on the evaluation task).", "",
               E.md_table(["pursuer", "success (nominal)", "success (perturbed)", "relative drop", "CI perturbed"],
                          [[p.label, E.pct(r["nominal"]["success_rate"]), E.pct(r["perturbed"]["success_rate"]),
                            E.pct(r["relative_drop"]),
                            f"[{E.pct(r['perturbed']['ci_low'])}, {E.pct(r['perturbed']['ci_high'])}]"]
                           for p, r in zip(P, rows)]), ""]
    # -------------------------------------------------------------- team size
    if args.team:
        rows, specs = [], []
        for text in args.team:
            label, spec = split_label(text)
            ck = E.load_checkpoint_file(spec)
            c = E.eval_config(ck["cfg"], args.overrides)
            p = pol(text, "pursuer", c)
            e = pol(args.team_evader, "evader", c) if args.team_evader else pol(text, "evader", c)
            s = E.evaluate(c, p, e, **kw).summary
            log(f"team {p.label} ({c['game']['num_pursuers']}v1): success {E.pct(s['success_rate'])}")
            rows.append([f"{c['game']['num_pursuers']} vs. 1", p.label, e.label, f"`{config_hash(c)}`"] + E.summary_row(s))
            specs += [p, e]
            out.setdefault("team", []).append({"pursuer": p.label, "evader": e.label, "num_pursuers": c["game"]["num_pursuers"],
                                               "config_hash": config_hash(c), "summary": s})
        md += ["## Team size (Table 9): each run in its own task", "",
               E.md_table(["scenario", "pursuers", "evader", "config"] + E.SUMMARY_HEAD, rows), "",
               provenance(list({id(s): s for s in specs}.values())), ""]
    # -------------------------------------------------------------- ablation
    if args.ablation:
        e = pol(args.ablation_evader or "ref:flee", "evader")
        rows, specs = [], [e]
        order = {"baseline": 0, "cl": 1, "pred": 2, "full": 3}
        P = sorted((pol(x, "pursuer") for x in args.ablation), key=lambda p: order.get(p.ablation or "", 9))
        names = {"baseline": "Baseline PPO", "cl": "PPO + CL", "pred": "PPO + R prediction", "full": "Full method"}
        for p in P:
            s = E.evaluate(cfg, p, e, **kw).summary
            log(f"ablation {p.label} ({p.ablation}): success {E.pct(s['success_rate'])}")
            rows.append([names.get(p.ablation, p.ablation or "?"), p.label] + E.summary_row(s))
            specs.append(p)
            out.setdefault("ablation", []).append({"variant": p.ablation, "pursuer": p.label, "evader": e.label, "summary": s})
        md += [f"## Ablation (Table 5): pursuers against the fixed evader `{e.label}`", "",
               E.md_table(["configuration", "pursuers"] + E.SUMMARY_HEAD, rows), "", provenance(specs), ""]
    # -------------------------------------------------------------- figures
    if args.report:
        os.makedirs(args.report, exist_ok=True)
        figs = []
        if args.curves:
            f = E.plot_learning_curves(args.curves, os.path.join(args.report, "learning_curves.png"))
            figs.append(("Learning curves of both sides (TensorBoard logs of "
                         f"`{args.curves}`: Game/success_rate, Train/mean_return)", f))
        if first_pair and not args.no_trajectory:
            p, e = first_pair
            res = E.evaluate(cfg, p, e, record=True, **kw)
            g = E.representative_game(res)
            f1 = E.plot_trajectory(res, os.path.join(args.report, "trajectory.png"), g)
            f2 = E.plot_distance_angle(res, os.path.join(args.report, "distance_angle.png"), g)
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


if __name__ == "__main__":
    sys.exit(main())
