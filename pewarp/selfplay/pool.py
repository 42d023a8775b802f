"""Opponent pool: frozen snapshots of each side's actor, sampled as opponents."""

from __future__ import annotations

import copy
import random

import torch


class OpponentPool:
    """Snapshots per side (actor state dicts on the CPU), at most ``size`` each.

    ``sample`` returns the latest snapshot with probability ``latest_prob``, otherwise one of the older
    ones uniformly. Past ``size`` the oldest snapshot is dropped, never the newest; the first one (the
    initial policy) is kept as a fixed yardstick where the size leaves room for it (``size >= 2``), so
    with ``size`` 1 the pool is the latest snapshot alone.
    """

    def __init__(self, size: int, latest_prob: float, seed: int = 0):
        self.size, self.latest_prob = size, latest_prob
        self.snapshots: dict[str, list[dict]] = {"pursuer": [], "evader": []}
        self.rng = random.Random(seed)

    def add(self, side: str, actor: torch.nn.Module, tag: str) -> None:
        state = {k: v.detach().to("cpu").clone() for k, v in actor.state_dict().items()}
        snaps = self.snapshots[side]
        snaps.append({"tag": tag, "state": state})
        while len(snaps) > self.size:
            del snaps[1 if self.size >= 2 else 0]  # the oldest after the initial policy; at size 1 the initial one

    def sample(self, side: str) -> int:
        snaps = self.snapshots[side]
        if not snaps:
            raise RuntimeError(f"the {side} pool is empty")
        if len(snaps) == 1 or self.rng.random() < self.latest_prob:
            return len(snaps) - 1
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
