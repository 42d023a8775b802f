"""The evaluation report behind ``train/eval.py``: the match-ups a command asks for (one match, cross-play,
the held-out gauntlet, perturbation, team size, ablation, league ratings, exploitability, the ablation by
strength, the mismatch against the offset), played and written as a Markdown report, a JSON record and
figures. ``run(args, command)`` takes the script's parsed options (``train/eval.py``'s ``parser()``)."""

from __future__ import annotations

import json
import os
import platform
import re
import time

from pewarp import evaluate as E
from pewarp import exploit as X
from pewarp import figures as FIG
from pewarp import gauntlet as GT
from pewarp import league as LG
from pewarp import tables as T
from pewarp.config import config_hash
from pewarp.dynamics import circular_orbit, get_rules
from pewarp.engine import resolve_device
from pewarp.outputs import ensure_writable
from pewarp.selfplay import distributed as D


def run(args, command: str) -> int:

    main_rank = D.is_main()  # under torchrun every rank plays its share of the match-ups; rank 0 reports

    t0 = time.time()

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
        X.exploit_target(text, args.side, args.budget_iterations)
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
    args.device = resolve_device(args.device)  # (under torchrun: the rank's device, checked again)
    device_text = (f"{args.device}" + (f" ({os.cpu_count()}-core CPU, {platform.machine()})"
                                        if args.device == "cpu" else ""))
    cfg = E.match_config(args.task, args.preset, args.overrides, all_specs)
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
            if cache[key].rule_changes:
                log(f"note: {cache[key].label} plays under other game rules than it was trained on "
                    f"({'; '.join(cache[key].rule_changes)})")
        return cache[key]

    def provenance(specs) -> str:
        lines, seen = [], set()
        for s in specs:
            if (s.label, s.source) in seen:
                continue
            seen.add((s.label, s.source))
            h = f", trained config `{s.config_hash}`" if s.config_hash else ""
            ab = f", ablation `{s.ablation}`" if s.ablation else ""
            ch = f"; under other game rules than its own: {'; '.join(s.rule_changes)}" if s.rule_changes else ""
            lines.append(f"- `{s.label}`: `{s.source}`{h}{ab}{ch}")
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


def exploit_section(args, cfg, out, device_text, log) -> list[str]:
    """Exploitability by trained best responses (pewarp/exploit.py)."""
    def progress(line: str, **_) -> None:
        """The runner's progress line every 10 iterations and at the end, and every note."""
        m = re.search(r"\((\d+)/(\d+)\)", line)
        if line.startswith("note:") or (m and (int(m.group(1)) % 10 == 0 or m.group(1) == m.group(2))):
            log(f"  {line}")

    results = []
    for k, text in enumerate(args.exploit):
        spec, side, budget = X.exploit_target(text, args.side, args.budget_iterations)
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
        f = FIG.plot_mismatch_scaling(rows, cfg, os.path.join(args.report, "mismatch_scaling.png"))
        figs.append(("Model mismatch against the offset (log-log), with a slope-2 line", f))
    return md
