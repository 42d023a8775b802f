"""The learning benchmark behind ``train/learn_bench.py``: train a recipe's variants by self-play exactly as
``train/run.py`` would, evaluate snapshots of both learners at fixed intervals against fixed opponents (and,
where asked, their exploitability by fresh best responses), and summarize time and samples to the targets
in a table and figures."""

from __future__ import annotations

import json
import time

import yaml

from pewarp import evaluate as E
from pewarp.checkpoint import frozen
from pewarp.config import ConfigError, load_task, train_sizes
from pewarp.exploit import best_response, other
from pewarp.opponents import make_reference
from pewarp.selfplay.runner import SelfPlayRunner

OPPONENTS = (("pursuer", "ref:idle"), ("pursuer", "ref:flee"), ("pursuer", "own"), ("evader", "ref:guidance"))
"""(side evaluated, its opponent): ``own`` is the run's own current evader."""
TARGETS = {"own": 0.90, "ref:flee": 0.95}
"""Headline thresholds on the pursuers' success (time to the first evaluation at or above)."""
EXPLOIT_TARGET = 0.05
"""Headline threshold on exploitability: time to the first measurement at which a best response wins at most this."""


def load_variants(path: str | None, extra: list[str]) -> list[dict]:
    """Variants from a YAML file, or the task as it is (``default``); ``extra`` --set items apply to all,
    under each variant's own."""
    if path is None:
        return [{"name": "default", "set": list(extra)}]
    try:
        with open(path) as f:
            data = yaml.safe_load(f)
    except (OSError, yaml.YAMLError) as e:
        raise ConfigError(f"{path}: cannot read the variants file: {e}") from None
    if not isinstance(data, list) or not data:
        raise ConfigError(f"{path}: expected a non-empty list of variants")
    out, names = [], set()
    for i, v in enumerate(data):
        if not isinstance(v, dict) or not isinstance(v.get("name"), str):
            raise ConfigError(f"{path}: variant {i}: expected a mapping with a 'name'")
        unknown = set(v) - {"name", "set", "phases", "iterations"}
        if unknown:
            raise ConfigError(f"{path}: variant '{v['name']}': unknown key '{sorted(unknown)[0]}'")
        if v["name"] in names:
            raise ConfigError(f"{path}: variant name '{v['name']}' appears twice")
        names.add(v["name"])
        sets = v.get("set") or []
        if not isinstance(sets, list) or not all(isinstance(x, str) for x in sets):
            raise ConfigError(f"{path}: variant '{v['name']}': 'set' must be a list of key=value strings")
        out.append({**v, "set": list(extra) + list(sets)})  # the variant's own settings win
    return out


def exploitability_now(cfg: dict, actors: dict, sides: list[str], budget: int, games: int | None, eval_games: int,
                       device: str) -> dict:
    """The exploitability of the current snapshots: for each frozen side in ``sides``, a fresh learner of the other
    side trained ``budget`` PPO iterations against it alone (``pewarp.exploit.best_response``, seed 0, under ``cfg``),
    its win rate beside the win rate of the run's own other side (the training partner) against the same snapshot."""
    out = {}
    with E.KeptTorchRNG(device):  # the best responses seed torch: the run's own random stream goes on as it was
        for side in sides:
            partner = E.policy_fn(actors[other(side)])
            partner.label = "partner"
            r = best_response(actors[side], side, budget, cfg, compare=partner, num_games=games,
                              eval_games=eval_games, seed=0, device=device, label=f"{side} snapshot")
            out[side] = {"best_response": r["best_response"]["win_rate"], "partner": r["compare"]["win_rate"],
                         "gap": r["gap"], "untrained": r["untrained"]["win_rate"], "br_train_s": r["train_wall_s"],
                         "br_iterations": r["iterations"], "br_samples": r["samples"], "br_num_games": r["num_games"],
                         "br_causes": {k[5:]: v for k, v in r["best_response"]["summary"].items()
                                       if k.startswith("rate_")}}
    return out


def run_variant(task: str, variant: dict, device: str, num_games: int | None, eval_every: int, eval_games: int,
                seed: int, log, partial: str | None = None, exploit: dict | None = None,
                run_dir: str | None = None) -> dict:
    """Train one variant, evaluating as it goes; returns its record (see the module doc). ``exploit``: measure the
    exploitability every ``exploit["every"]`` iterations (and at the end) with ``exploitability_now``'s settings
    (``sides``, ``budget``, ``games``). ``run_dir``: keep the run's checkpoints and TensorBoard events there."""


    cfg = load_task(task, variant["set"])
    tr = cfg["train"]
    G, P, Kit = train_sizes(cfg, device, num_games, variant.get("phases"), variant.get("iterations"))
    runner = SelfPlayRunner(cfg, run_dir, device, G, seed, print_fn=lambda *a, **k: None)
    if run_dir is not None:
        runner.write_config()
    ecfg = E.eval_config(cfg)
    n = runner.game.num_pursuers
    T = tr["num_steps_per_env"]
    total = sum(k for _, k, _ in runner.schedule(P, Kit))
    rec = {"name": variant["name"], "set": variant["set"], "task": cfg["task"], "device": device, "num_games": G,
           "phases": P, "iterations": Kit, "total_iterations": total, "evals": []}
    clock = {"train_s": 0.0, "samples": 0, "last": time.perf_counter(), "it": 0}

    actors = {s: frozen(runner.algs[s].get_policy()) for s in ("pursuer", "evader")}  # copied before training
    fns = {s: E.policy_fn(actors[s]) for s in actors}

    def evaluate_now(r) -> None:
        for s in actors:
            actors[s].load_state_dict(r.algs[s].get_policy().state_dict())
        row = {"iteration": clock["it"], "train_s": clock["train_s"], "agent_samples": clock["samples"]}
        for side, opp in OPPONENTS:
            if opp == "own":
                p, e = fns["pursuer"], fns["evader"]
            elif side == "pursuer":
                p, e = fns["pursuer"], make_reference(opp[4:], "evader", ecfg)
            else:
                p, e = make_reference(opp[4:], "pursuer", ecfg), fns["evader"]
            s = E.evaluate(ecfg, p, e, num_games=eval_games, device=device).summary
            row[f"{side}_vs_{opp}"] = {"success": s["success_rate"], "keepin": s["rate_keepin"],
                                       "collision": s["rate_collision"], "timeout": s["rate_timeout"]}
        rec["evals"].append(row)
        if partial is not None:  # written after every evaluation: a run cut short keeps what it measured
            with open(partial, "w") as f:
                json.dump(rec, f, indent=1)
        log(f"[{variant['name']}] it {clock['it']}/{total} | train {clock['train_s']:.0f} s | "
            + " | ".join(f"{k.split('_vs_')[0][0]} vs {k.split('_vs_')[1]} {v['success']:.3f}"
                         for k, v in row.items() if isinstance(v, dict)))

    rec["exploit_settings"] = exploit
    # the attack is the same for every variant: the best responses train and play under the task file as it is
    attack_cfg = E.eval_config(load_task(task))

    def exploit_now(r) -> None:
        for s in actors:
            actors[s].load_state_dict(r.algs[s].get_policy().state_dict())
        t0 = time.perf_counter()
        x = exploitability_now(attack_cfg, actors, exploit["sides"], exploit["budget"], exploit["games"], eval_games,
                               device)
        rec.setdefault("exploit", []).append({"iteration": clock["it"], "train_s": clock["train_s"],
                                              "agent_samples": clock["samples"], "measure_s": time.perf_counter() - t0,
                                              **x})
        if partial is not None:
            with open(partial, "w") as f:
                json.dump(rec, f, indent=1)
        log(f"[{variant['name']}] it {clock['it']}/{total} | exploitability "
            + " | ".join(f"{s} frozen: best response {v['best_response']:.3f}, partner {v['partner']:.3f}"
                         for s, v in x.items()) + f" ({time.perf_counter() - t0:.0f} s)")

    def callback(r, row) -> None:
        now = time.perf_counter()
        clock["train_s"] += now - clock["last"]
        clock["it"] += 1
        clock["samples"] += sum(G * T * (n if s == "pursuer" else 1) for s in row["sides"])
        if clock["it"] % eval_every == 0 or clock["it"] == total:
            evaluate_now(r)
        if exploit is not None and (clock["it"] % exploit["every"] == 0 or clock["it"] == total):
            exploit_now(r)
        clock["last"] = time.perf_counter()

    evaluate_now(runner)
    if runner.imitation_due():  # the cloning of the teacher (selfplay.imitation_iterations) on the clock, then
        t0 = time.perf_counter()  # an evaluation of what it gave, still at iteration 0
        runner.imitate(print_fn=lambda *a, **k: None)
        clock["train_s"] += time.perf_counter() - t0
        clock["samples"] += int(cfg["selfplay"]["imitation_iterations"]) * G * T * n
        evaluate_now(runner)
    clock["last"] = time.perf_counter()
    runner.learn(P, Kit, callback=callback)
    runner.close()
    rec["headline"] = headline(rec)
    return rec


def headline(rec: dict) -> dict:
    """Final success per opponent and the time/samples to each target (None: not reached)."""
    last = rec["evals"][-1]
    out = {f"final_{k}": v["success"] for k, v in last.items() if isinstance(v, dict)}
    for opp, thr in TARGETS.items():
        hit = next((e for e in rec["evals"] if e[f"pursuer_vs_{opp}"]["success"] >= thr), None)
        out[f"s_to_{opp}_{thr:.2f}"] = None if hit is None else hit["train_s"]
        out[f"samples_to_{opp}_{thr:.2f}"] = None if hit is None else hit["agent_samples"]
    xs = rec.get("exploit") or []
    if xs:
        for side in xs[-1]:
            if side in ("iteration", "train_s", "agent_samples", "measure_s"):
                continue
            out[f"final_exploit_{side}"] = xs[-1][side]["best_response"]
            hit = next((x for x in xs if x[side]["best_response"] <= EXPLOIT_TARGET), None)
            out[f"s_to_exploit_{side}_{EXPLOIT_TARGET:.2f}"] = None if hit is None else hit["train_s"]
    return out


def exploit_sides(rec: dict) -> list[str]:
    """The frozen sides whose exploitability a record measured."""
    xs = rec.get("exploit") or []
    return [k for k in (xs[0] if xs else {}) if k in ("pursuer", "evader")]


def table(records: list[dict]) -> str:
    cols = [f"pursuer_vs_{o}" for o in ("ref:idle", "ref:flee", "own")] + ["evader_vs_ref:guidance"]
    head = ["variant", "games", "iterations", "train time [s]"] + [c.replace("_vs_", " vs ") for c in cols] + [
        f"time to {thr:.0%} vs {o} [s]" for o, thr in TARGETS.items()]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in records:
        h, last = r.get("headline") or headline(r), r["evals"][-1]
        cells = [r["name"], str(r["num_games"]), str(r["total_iterations"]), f"{last['train_s']:.0f}"]
        cells += [f"{last[c]['success']:.1%}" for c in cols]
        for o, thr in TARGETS.items():
            v = h[f"s_to_{o}_{thr:.2f}"]
            cells.append("not reached" if v is None else f"{v:.0f}")
        lines.append("| " + " | ".join(cells) + " |")
    sides = sorted({s for r in records for s in exploit_sides(r)})
    if not sides:
        return "\n".join(lines) + "\n"
    head = ["variant"] + [f"{s}s frozen: best response's win rate (partner's), final" for s in sides] + [
        f"time to <= {EXPLOIT_TARGET:.0%} ({s}s frozen) [s]" for s in sides] + ["budget"]
    lines += ["", "Exploitability: a fresh learner of the other side trained against each snapshot alone.", "",
              "| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in records:
        xs = r.get("exploit") or []
        if not xs:
            continue
        h = r.get("headline") or headline(r)
        last = xs[-1]
        cells = [r["name"]] + [f"{last[s]['best_response']:.1%} ({last[s]['partner']:.1%})" if s in last else "-"
                               for s in sides]
        for s in sides:
            v = h.get(f"s_to_exploit_{s}_{EXPLOIT_TARGET:.2f}")
            cells.append("not reached" if v is None else f"{v:.0f}")
        st = r["exploit_settings"]
        one = last[sides[0]] if sides[0] in last else next(iter(v for k, v in last.items() if k in sides))
        cells.append(f"{st['budget']} it x {one['br_num_games']} games ({one['br_samples']:,} decisions)")
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def plot(records: list[dict], path: str) -> str:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    opps = [("pursuer", "ref:idle"), ("pursuer", "ref:flee"), ("pursuer", "own"), ("evader", "ref:guidance")]
    fig, axes = plt.subplots(2, len(opps), figsize=(4.2 * len(opps), 7), sharey=True)
    for j, (side, opp) in enumerate(opps):
        key = f"{side}_vs_{opp}"
        for r in records:
            ev = r["evals"]
            y = [e[key]["success"] for e in ev]
            axes[0, j].plot([e["train_s"] for e in ev], y, marker=".", label=r["name"])
            axes[1, j].plot([e["agent_samples"] for e in ev], y, marker=".", label=r["name"])
        what = "pursuers' captures" if side == "pursuer" else "captures by ref:guidance"
        axes[0, j].set_title(f"{side} vs {opp}\n({what})", fontsize=10)
        axes[0, j].set_xlabel("training time [s]")
        axes[1, j].set_xlabel("agent-samples")
        for ax in axes[:, j]:
            ax.grid(alpha=0.3)
            ax.set_ylim(-0.02, 1.02)
        if side == "pursuer" and opp in TARGETS:
            for ax in axes[:, j]:
                ax.axhline(TARGETS[opp], color="grey", ls="--", lw=0.8)
    axes[0, 0].set_ylabel("success (final cone)")
    axes[1, 0].set_ylabel("success (final cone)")
    axes[0, 0].legend(fontsize=8)
    dev = records[0]["device"]
    fig.suptitle(f"learning benchmark: {records[0]['task']} on {dev}")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_exploit(records: list[dict], path: str) -> str | None:
    """Exploitability (the best response's win rate, solid; the partner's, dotted) against training seconds and
    agent-samples, one column per frozen side; None when no record measured it."""
    sides = sorted({s for r in records for s in exploit_sides(r)})
    if not sides:
        return None
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, len(sides), figsize=(5.5 * len(sides), 7), sharey=True, squeeze=False)
    for j, side in enumerate(sides):
        for i, xkey in enumerate(("train_s", "agent_samples")):
            ax = axes[i, j]
            for r in records:
                xs = [x for x in (r.get("exploit") or []) if side in x]
                if not xs:
                    continue
                line, = ax.plot([x[xkey] for x in xs], [x[side]["best_response"] for x in xs], marker="o",
                                label=f"{r['name']}: best response")
                ax.plot([x[xkey] for x in xs], [x[side]["partner"] for x in xs], ls=":", color=line.get_color(),
                        label=f"{r['name']}: training partner")
            ax.axhline(EXPLOIT_TARGET, color="grey", ls="--", lw=0.8)
            ax.set_xlabel("training time [s]" if xkey == "train_s" else "agent-samples")
            ax.set_ylim(-0.02, 1.02)
            ax.grid(alpha=0.3)
        learner = "evader" if side == "pursuer" else "pursuers"
        axes[0, j].set_title(f"{side}s frozen: a fresh {learner}'s win rate", fontsize=10)
    axes[0, 0].set_ylabel("win rate against the snapshot")
    axes[1, 0].set_ylabel("win rate against the snapshot")
    axes[0, 0].legend(fontsize=7)
    st = next(r["exploit_settings"] for r in records if r.get("exploit"))
    fig.suptitle(f"exploitability: {records[0]['task']} on {records[0]['device']} (best response: {st['budget']} "
                 f"PPO iterations)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
