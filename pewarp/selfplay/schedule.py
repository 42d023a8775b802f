"""A self-play run's plan: its phases in order, each a label, a number of PPO iterations and the share of games
played against the anchors (the warm-up, the alternating or simultaneous phases, the exploiter phases)."""

from __future__ import annotations

from pewarp.rl.vecenv import SIDES, other_side


def schedule(cfg: dict, phases: int, iterations: int) -> list[tuple[str, int, float]]:
    """A run's phases as (label, PPO iterations, anchor fraction): the ``warm-up`` (pursuers against the anchors
    alone; alternating mode), then ``phases`` self-play phases (``pursuer``/``evader`` alternating from
    ``selfplay.first_side``, the evader first after a warm-up; or ``both`` at once in simultaneous mode).

    With ``selfplay.exploiter_iterations`` > 0, an exploiter phase (``exploiter:SIDE``) follows every
    ``selfplay.exploiter_every``-th phase of the side that SIDE exploits (the warm-up counts as the pursuers'), where a
    later phase of that side is still to come: a fresh learner of SIDE trains against that phase's result alone,
    without anchors, and joins SIDE's pool as an exploiter (``selfplay.exploiter_sides``)."""
    sp = cfg["selfplay"]
    simultaneous = sp["mode"] == "simultaneous"
    warmup = 0 if simultaneous else int(sp["warmup_iterations"])
    out = [("warm-up", warmup, 1.0)] if warmup > 0 else []
    if simultaneous:
        return out + [("both", iterations, 0.0)] * phases
    first = sp["first_side"]
    order = (first, other_side(first))
    order = order[::-1] if out else order  # after the pursuers' warm-up the evader goes first
    main = out + [(order[k % 2], iterations, float(sp["anchor_prob"])) for k in range(phases)]
    X, every = int(sp["exploiter_iterations"]), int(sp["exploiter_every"])
    if X <= 0:
        return main
    plan, seen = [], {s: 0 for s in SIDES}
    for i, (label, k, p) in enumerate(main):
        plan.append((label, k, p))
        side = "pursuer" if label == "warm-up" else label
        x = other_side(side)
        if x not in sp["exploiter_sides"]:
            continue
        seen[side] += 1
        later = any(lb == side for lb, _, _ in main[i + 1:])
        if seen[side] % every == 0 and later:
            plan.append((f"exploiter:{x}", X, 0.0))
    return plan
