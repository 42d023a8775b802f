"""The opponents of one self-play phase, mixed over the games: the scripted anchors on their shares, the pool's
snapshot (or several, ``selfplay.pool_slots``, each on its share of the free games, in one batched call), all behind
one callable that the learner's ``TeamVecEnv`` calls each decision. Pure functions of their arguments: the runner
and the imitation stage call them with their own state."""

from __future__ import annotations

import torch

from pewarp.checkpoint import frozen
from pewarp.opponents import reference_from_spec
from pewarp.rl.vecenv import other_side
from pewarp.selfplay.stacked import LoopPolicy, SlotPolicy, slot_rows, stackable


def anchor_groups(cfg: dict, learner: str, prob: float, phase: int, seed: int, num_games: int, num_pursuers: int,
                  device) -> list[tuple]:
    """The scripted opponents of ``learner`` for one phase: [(policy, opponent rows)], one per anchor.

    A fraction ``prob`` of the games, drawn afresh each phase from a generator seeded by the run's seed
    and the phase (so a resumed phase gets the same games), is split evenly among the side's anchors
    (``selfplay.pursuer_anchors``: the scripted evaders the pursuers face; ``evader_anchors``: the
    scripted pursuers the evader faces). Each anchor is a new instance (``flee`` keeps per-row memory).
    """
    names = cfg["selfplay"][f"{learner}_anchors"]
    k = int(round(prob * num_games))
    if k == 0 or not names:
        return []
    gen = torch.Generator().manual_seed(seed * 1000003 + phase)
    games = torch.randperm(num_games, generator=gen)[:k].sort().values
    other = other_side(learner)
    per = num_pursuers if other == "pursuer" else 1
    groups = []
    for j, name in enumerate(names):
        g = games[j::len(names)]
        rows = (g[:, None] * per + torch.arange(per)[None, :]).reshape(-1) if per > 1 else g
        groups.append((reference_from_spec("ref:" + name, other, cfg), rows.to(device)))
    return groups


def opponent_fn(model, cfg: dict, anchors: list | None, num_rows: int):
    """``model`` (a frozen actor, or a slot policy) acting for the opponent's ``num_rows`` rows, with ``anchors``
    playing their rows (``anchor_groups``)."""
    stochastic = cfg["selfplay"]["opponent_actions"] == "stochastic"
    anchors = anchors or []
    rows_anchored = sum(int(r.numel()) for _, r in anchors)
    everyone = rows_anchored == num_rows

    def act(obs):
        o = obs["policy"]
        a = torch.zeros(o.shape[0], 3, device=o.device) if everyone else model(obs, stochastic_output=stochastic)
        for ref, rows in anchors:
            a[rows] = ref(o[rows])
        return a

    return act


def slot_games(num_games: int, anchors: list[tuple], per: int) -> torch.Tensor:
    """The games of this phase that no anchor plays (sorted), which the pool's slots share."""
    free = torch.ones(num_games, dtype=torch.bool)
    for _, rows in anchors:
        free[(rows.cpu() // per)] = False
    return torch.nonzero(free).flatten()


def slot_policy(pool, other: str, owners: list[int] | None, anchors: list[tuple], template, num_games: int, per: int,
                device):
    """The slot owners' snapshots of ``other`` (``owners``: pool indices) on their shares of the free games
    (``pewarp.selfplay.stacked``), and per game the index of its owner in the sorted distinct owners (-1: an anchor's
    game); (None, None) when one snapshot plays or no game is free. ``template``: a frozen actor of ``other``."""
    games = slot_games(num_games, anchors, per)
    if owners is None or games.numel() == 0:
        return None, None
    S = min(len(owners), games.numel())
    owners = owners[:S]
    rows = slot_rows(games, S, per).to(device)
    distinct = sorted(set(owners))
    pos = [distinct.index(o) for o in owners]
    states = [pool.snapshots[other][i]["state"] for i in distinct]
    if stackable(template):
        policy = SlotPolicy(template, states, pos, rows)
    else:
        actors = []
        for st in states:
            a = frozen(template)
            a.load_state_dict(st)
            actors.append(a)
        policy = LoopPolicy(actors, pos, rows)
    member = torch.full((num_games,), -1, dtype=torch.long)
    gslots = slot_rows(games, S, 1)  # the same cut, by game
    for s_, p in enumerate(pos):
        g = gslots[s_]
        member[g[g >= 0]] = p
    return policy, member.to(device)
