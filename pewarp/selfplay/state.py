"""What a self-play run saves and restores: ``checkpoint.pt`` (both learners, the pool, the curriculum, every
counter and the RNG, in plain types that the weights-only unpickler reads), its resume, and ``config.yaml``.
A mixin of ``SelfPlayRunner``, which owns the attributes named here."""

from __future__ import annotations

import os
import time
from typing import Self

import torch
import yaml

from pewarp.checkpoint import (
    CHECKPOINT_FORMAT, CheckpointError, atomic_save, load_checkpoint, one_line, plain, remove_stale_temporaries)
from pewarp.config import ConfigError, config_hash
from pewarp.rl.sac import algo_of
from pewarp.rl.vecenv import SIDES


class RunState:
    """``SelfPlayRunner``'s checkpoint: ``state_dict``/``save``/``load_state_dict``, ``resume``, ``write_config``."""

    def state_dict(self) -> dict:
        """Everything a resume needs, in plain types only (see ``plain``), so that ``load_checkpoint``
        reads it with the weights-only unpickler."""
        return plain({
            "format": CHECKPOINT_FORMAT,
            "task": self.cfg["task"],
            "domain": self.cfg["domain"],
            "config_hash": config_hash(self.cfg),
            "cfg": self.cfg,
            "num_games": self.num_games,  # per process under torchrun
            "world_size": self.world,
            "seed": self.seed,
            "obs_dim": self.game.obs_dim,
            "critic_dim": self.game.critic_dim,
            "phase": self.phase,
            "iter_in_phase": self.iter_in_phase,
            "iterations": dict(self.iterations),
            "plan": self.plan,
            "imitated": self.imitated,
            "opponent_index": dict(self.opponent_index),
            "opponent_slots": dict(self.opponent_slots),
            "exploiter": None if self.exploiter is None else {"side": self.exploiter["side"],
                                                              "alg": self.exploiter["alg"].save()},
            "exploiter_iterations": dict(self.exploiter_iterations),
            "algs": {s: self.algs[s].save() for s in SIDES},
            "pool": self.pool.state_dict(),
            "curriculum": self.game.curriculum.state_dict(),
            "torch_rng": torch.get_rng_state(),
            "saved_at": time.time(),
        })

    def save(self, path: str | None = None) -> str:
        path = path or os.path.join(self.run_dir, "checkpoint.pt")
        atomic_save(self.state_dict(), path)
        return path

    def load_state_dict(self, ckpt: dict) -> None:
        where = ckpt.get("_path", "checkpoint")
        if algo_of(ckpt["cfg"]) != self.algo:
            raise CheckpointError(f"{where}: a checkpoint of a {algo_of(ckpt['cfg']).upper()} run (train.algo), this "
                                  f"runner trains {self.algo.upper()}")
        if ckpt["obs_dim"] != self.game.obs_dim or ckpt["critic_dim"] != self.game.critic_dim:
            raise ConfigError(f"{where}: checkpoint observation layout ({ckpt['obs_dim']}, {ckpt['critic_dim']}) does "
                              f"not match the task's ({self.game.obs_dim}, {self.game.critic_dim})")
        try:
            for s in SIDES:
                self.algs[s].load(ckpt["algs"][s], None, strict=True)
            self.pool.load_state_dict(ckpt["pool"])
            self.opponent_index = dict(ckpt["opponent_index"])
            for s in SIDES:
                self.pool.load_into(s, self.opponent_index[s], self.opponents[s])
            self.opponent_slots = {s: None for s in SIDES}
            self.opponent_slots.update(ckpt.get("opponent_slots") or {})
            self.exploiter_iterations = {s: 0 for s in SIDES}
            self.exploiter_iterations.update(ckpt.get("exploiter_iterations") or {})
            self.phase, self.iter_in_phase = ckpt["phase"], ckpt["iter_in_phase"]
            self.iterations = dict(ckpt["iterations"])
            self.plan = ckpt.get("plan")
            self.imitated = bool(ckpt.get("imitated", True))  # (checkpoints older than the stage: never again)
            self.game.curriculum.load_state_dict(ckpt["curriculum"])
            xp = ckpt.get("exploiter")
            self.exploiter = None
            if xp is not None:  # a run stopped inside an exploiter phase: that learner goes on
                alg, term = self._exploiter_learner(xp["side"])
                alg.load(xp["alg"], None, strict=True)
                self.exploiter = {"side": xp["side"], "alg": alg, "term": term}
            torch.set_rng_state(ckpt["torch_rng"])  # (rank 0's stream under torchrun)
            if self.world > 1:
                self._rank_rng()
        except (KeyError, IndexError, TypeError, ValueError, RuntimeError) as e:
            raise CheckpointError(f"{where}: damaged checkpoint: its state does not fit its own config "
                                  f"({type(e).__name__}: {one_line(e)[:200]})") from e

    @classmethod
    def resume(cls, run_dir: str, device: str | None = None, print_fn=print, ckpt: dict | None = None,
               **kw) -> Self:
        """Continue a run from its last checkpoint (``ckpt`` if already loaded): same config, curriculum,
        pool and counters. Under torchrun every rank loads the same checkpoint, whatever number of processes
        wrote it (each rank keeps the checkpoint's games per process)."""
        ckpt = ckpt if ckpt is not None else load_checkpoint(run_dir)
        done = sum(ckpt["iterations"].values())
        # fresh games (a new seed stream), the learners, pool and schedule exactly as saved
        runner = cls(ckpt["cfg"], run_dir, device, ckpt["num_games"], seed=ckpt["seed"] + 7919 * done, print_fn=print_fn,
                     **kw)
        runner.seed = ckpt["seed"]
        runner.load_state_dict(ckpt)
        if runner.is_main:
            remove_stale_temporaries(run_dir)  # what a killed run was writing when it died
        return runner

    def write_config(self) -> None:
        if not self.is_main:  # under torchrun rank 0 writes the run directory
            return
        os.makedirs(self.run_dir, exist_ok=True)
        remove_stale_temporaries(self.run_dir)  # a run killed before its first checkpoint, started again
        with open(os.path.join(self.run_dir, "config.yaml"), "w") as f:
            yaml.safe_dump(self.cfg, f, sort_keys=False)
