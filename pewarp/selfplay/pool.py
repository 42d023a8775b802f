"""Opponent pool: frozen snapshots of each side's actor, sampled as opponents."""

from __future__ import annotations

import copy
import random

import torch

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

    def add(self, side: str, actor: torch.nn.Module, tag: str) -> None:
        state = {k: v.detach().to("cpu").clone() for k, v in actor.state_dict().items()}
        snaps = self.snapshots[side]
        snaps.append({"tag": tag, "state": state})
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

    def pfsp_weights(self, side: str) -> list[float]:
        """The PFSP weights (1 - x)^PFSP_POWER of the older snapshots (all but the latest) of ``side``."""
        return [(1.0 - self.win_rate(side, i)) ** PFSP_POWER for i in range(len(self.snapshots[side]) - 1)]

    def sample(self, side: str) -> int:
        snaps = self.snapshots[side]
        if not snaps:
            raise RuntimeError(f"the {side} pool is empty")
        if len(snaps) == 1 or self.rng.random() < self.latest_prob:
            return len(snaps) - 1
        if self.sampling == "pfsp":
            return self.rng.choices(range(len(snaps) - 1), weights=self.pfsp_weights(side))[0]
        return self.rng.randrange(len(snaps) - 1)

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
    """The learner's wins and the games ended, counted on the device over the games it plays against the pool
    snapshot (not its anchors): the outcomes ``OpponentPool.record`` takes at the phase's end. A game is won by the
    side not at fault (``pewarp.league.outcomes``; a pursuer within d_safe_pe of the evader is a win for neither)."""

    def __init__(self, game, learner: str, anchors: list[tuple]):
        from pewarp.league import EVADER_WINS, PURSUER_WINS

        self.game = game
        dev = game.t.done.device
        mask = torch.ones(game.num_games, dtype=torch.bool, device=dev)
        per = game.num_pursuers if learner == "evader" else 1  # the anchors' rows are the opponent's
        for _, rows in anchors:
            mask[(rows // per).to(dev)] = False
        self.mask = mask
        self.wins_if = torch.tensor(PURSUER_WINS if learner == "pursuer" else EVADER_WINS, device=dev,
                                    dtype=game.t.cause.dtype)
        self.learner = learner
        self.d_safe_pe = float(game.cfg["game"]["d_safe_pe"])
        self.games = torch.zeros((), dtype=torch.int64, device=dev)
        self.wins = torch.zeros((), dtype=torch.int64, device=dev)

    def update(self) -> None:
        t = self.game.t
        ended = (t.done != 0) & self.mask
        won = ended & torch.isin(t.cause, self.wins_if)
        if self.learner == "evader":  # a collision with the evader is both sides' fault
            from pewarp.game.kernels import COLLISION

            n = self.game.num_pursuers
            fp = t.final_pos
            near = (fp[:, :n] - fp[:, n:n + 1]).norm(dim=-1).min(dim=1).values < self.d_safe_pe
            won &= ~((t.cause == COLLISION) & near)
        self.games += ended.sum()
        self.wins += won.sum()

    def result(self) -> tuple[int, int]:
        """(wins, games)."""
        return int(self.wins), int(self.games)
