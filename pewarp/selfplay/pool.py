"""Opponent pool: frozen snapshots of each side's actor, sampled as opponents.

A snapshot is of the side's main learner (``kind`` "main": the initial policy, the warm-up's and every phase's
end) or of an exploiter (``kind`` "exploiter": a learner trained against the other side's main policy alone,
``pewarp.selfplay.runner``); "the latest" is always the latest main snapshot."""

from __future__ import annotations

import copy
import random

import torch

from pewarp.game.codes import COLLISION
from pewarp.game.outcome import EVADER_WINS, PURSUER_WINS

SAMPLING = ("latest", "pfsp")

PFSP_POWER = 2.0
"""Exponent p of the prioritized fictitious self-play weighting f(x) = (1 - x)^p (AlphaStar's f_hard with p = 2):
an older snapshot the learner beats in a fraction x of its games is drawn in proportion to (1 - x)^2, so snapshots
it still loses to come back most and those it always beats almost never."""


class OpponentPool:
    """Snapshots per side (actor state dicts on the CPU), at most ``size`` each.

    ``sample`` returns the latest snapshot with probability ``latest_prob``, otherwise one of the older
    ones: uniformly (``sampling="latest"``, the default), or (``"pfsp"``, prioritized fictitious
    self-play) in proportion to ``(1 - x)^PFSP_POWER``, x the learner's win rate against that snapshot
    estimated as (wins + 1) / (games + 2) from the outcomes ``record`` collected (1/2 for a snapshot
    never played). Past ``size`` the oldest snapshot is dropped, never the newest; the first one (the
    initial policy) is kept as a fixed yardstick where the size leaves room for it (``size >= 2``), so
    with ``size`` 1 the pool is the latest snapshot alone.
    """

    def __init__(self, size: int, latest_prob: float, seed: int = 0, sampling: str = "latest"):
        if sampling not in SAMPLING:
            raise ValueError(f"opponent sampling '{sampling}': valid are {', '.join(SAMPLING)}")
        self.size, self.latest_prob, self.sampling = size, latest_prob, sampling
        self.snapshots: dict[str, list[dict]] = {"pursuer": [], "evader": []}
        self.rng = random.Random(seed)

    def add(self, side: str, actor: torch.nn.Module, tag: str, kind: str = "main") -> None:
        state = {k: v.detach().to("cpu").clone() for k, v in actor.state_dict().items()}
        snaps = self.snapshots[side]
        entry = {"tag": tag, "state": state}
        if kind != "main":  # (a main snapshot carries no kind: checkpoints written before exploiters read the same)
            entry["kind"] = kind
        snaps.append(entry)
        while len(snaps) > self.size:
            del snaps[1 if self.size >= 2 else 0]  # the oldest after the initial policy; at size 1 the initial one

    def record(self, side: str, index: int, wins: int, games: int) -> None:
        """The other side's learner won ``wins`` of ``games`` against snapshot ``index`` of ``side``."""
        snap = self.snapshots[side][index]
        snap["wins"] = int(snap.get("wins", 0)) + int(wins)
        snap["games"] = int(snap.get("games", 0)) + int(games)

    def win_rate(self, side: str, index: int) -> float:
        """The learner's estimated win rate against snapshot ``index`` of ``side``: (wins + 1) / (games + 2)."""
        snap = self.snapshots[side][index]
        return (snap.get("wins", 0) + 1.0) / (snap.get("games", 0) + 2.0)

    def latest(self, side: str) -> int:
        """The index of ``side``'s latest main snapshot (the last one if every snapshot is an exploiter's)."""
        snaps = self.snapshots[side]
        for i in range(len(snaps) - 1, -1, -1):
            if snaps[i].get("kind", "main") == "main":
                return i
        return len(snaps) - 1

    def older(self, side: str) -> list[int]:
        """The indices of every snapshot of ``side`` but the latest main one, oldest first."""
        last = self.latest(side)
        return [i for i in range(len(self.snapshots[side])) if i != last]

    def pfsp_weights(self, side: str) -> list[float]:
        """The PFSP weights (1 - x)^PFSP_POWER of the older snapshots (``older``) of ``side``."""
        return [(1.0 - self.win_rate(side, i)) ** PFSP_POWER for i in self.older(side)]

    def _draw_older(self, side: str) -> int:
        older = self.older(side)
        if self.sampling == "pfsp":
            return self.rng.choices(older, weights=self.pfsp_weights(side))[0]
        return older[self.rng.randrange(len(older))]

    def sample(self, side: str) -> int:
        snaps = self.snapshots[side]
        if not snaps:
            raise RuntimeError(f"the {side} pool is empty")
        if len(snaps) == 1 or self.rng.random() < self.latest_prob:
            return self.latest(side)
        return self._draw_older(side)

    def sample_slots(self, side: str, slots: int) -> list[int]:
        """The owners of ``slots`` equal shares of a phase's games (``selfplay.pool_slots``): the latest main snapshot
        owns ``round(latest_prob * slots)`` of them (all of them while it is alone), and each other slot goes to an
        older snapshot drawn (with replacement) as ``sample`` draws one, uniformly or by PFSP."""
        snaps = self.snapshots[side]
        if not snaps:
            raise RuntimeError(f"the {side} pool is empty")
        last = self.latest(side)
        if len(snaps) == 1:
            return [last] * slots
        k = int(round(self.latest_prob * slots))
        return [last] * k + [self._draw_older(side) for _ in range(slots - k)]

    def load_into(self, side: str, index: int, actor: torch.nn.Module) -> str:
        snap = self.snapshots[side][index]
        actor.load_state_dict(snap["state"])
        return snap["tag"]

    def state_dict(self) -> dict:
        return {"snapshots": copy.deepcopy(self.snapshots), "rng": self.rng.getstate(), "size": self.size,
                "latest_prob": self.latest_prob}

    def load_state_dict(self, state: dict) -> None:
        self.snapshots = state["snapshots"]
        self.rng.setstate(state["rng"])


class OutcomeTally:
    """The learner's wins and the games ended, counted on the device over the games it plays against pool snapshots
    (not its anchors): the outcomes ``OpponentPool.record`` takes at the phase's end. A game is won by the side not
    at fault (``pewarp.game.outcome``; a pursuer hitting the evader, the kernel's ``hit``, is a win for neither).

    ``member``: per game, which of ``members`` counters it counts for (-1: none, an anchor's game); by default every
    game not in ``anchors`` counts for counter 0. ``result()`` gives counter 0, ``results()`` every counter."""

    def __init__(self, game, learner: str, anchors: list[tuple], member: torch.Tensor | None = None, members: int = 1):
        self.game = game
        dev = game.t.done.device
        if member is None:
            member = torch.zeros(game.num_games, dtype=torch.long, device=dev)
            per = game.num_pursuers if learner == "evader" else 1  # the anchors' rows are the opponent's
            for _, rows in anchors:
                member[(rows // per).to(dev)] = -1
        member = member.to(dev)
        self.mask = member >= 0
        self.member = member.clamp(min=0)
        self.members = int(members)
        self.wins_if = torch.tensor(PURSUER_WINS if learner == "pursuer" else EVADER_WINS, device=dev,
                                    dtype=game.t.cause.dtype)
        self.learner = learner
        self.games = torch.zeros(self.members, dtype=torch.int64, device=dev)
        self.wins = torch.zeros(self.members, dtype=torch.int64, device=dev)

    def update(self) -> None:
        t = self.game.t
        ended = (t.done != 0) & self.mask
        won = ended & torch.isin(t.cause, self.wins_if)
        if self.learner == "evader":  # a collision with the evader is both sides' fault
            won &= ~((t.cause == COLLISION) & (t.hit != 0))
        self.games.scatter_add_(0, self.member, ended.long())  # no host synchronization
        self.wins.scatter_add_(0, self.member, won.long())

    def result(self) -> tuple[int, int]:
        """(wins, games) of counter 0."""
        return int(self.wins[0]), int(self.games[0])

    def results(self) -> list[tuple[int, int]]:
        """(wins, games) of every counter."""
        return list(zip(self.wins.tolist(), self.games.tolist()))
