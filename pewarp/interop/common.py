"""What the PettingZoo and Gymnasium adapters share: the task, the spaces, the end causes, terminal observations.

* ``task_config``: a task name, a YAML path or an already resolved config (a checkpoint's ``cfg``).
* ``observation_bounds``: a side's Box bounds, read off the project's one observation-layout definition
  (``pewarp.inference.observation_layout`` of ``pewarp.export.make_contract``, which mirrors the
  kernel's ``obs_value``): columns of unit ``1`` (the time left, the cone axis) lie in [-1, 1], the
  cone half-angle (unit ``rad``) in [0, pi], a column with ``clip_max`` below it, every other column
  (scaled positions, velocities, offsets) is unbounded. The layout's columns (name, unit, scale,
  offset) are what ``observation_columns`` returns; nothing here restates them.
* ``TerminalObserver``: the observation of the *final* state of games that ended in a step. The
  engine resets a finished game in place, so the observation it returns is the first of the next
  game; the final positions, velocities and the evader's keep-in reference point survive in
  ``Game.final_pos``/``final_vel``/``final_ref_pos`` (the kernel keeps them), the obstacles and the step count
  are re-drawn. The observer keeps those two from before the step and runs the engine's own observation kernel
  on that final state.
"""

from __future__ import annotations

import math

import numpy as np
import torch
import warp as wp

from pewarp.config import load_task
from pewarp.engine import Game
from pewarp.evaluate import eval_config, load_policy
from pewarp.export import make_contract
from pewarp.game import kernels as K

CAUSES = K.CAUSES
"""End causes by ``Game.cause`` code: none, capture, timeout, keepin, collision, pursuer_crash, evader_crash."""


def task_config(task, overrides=(), preset: str | None = None) -> dict:
    """A resolved task config from a task name, a YAML path or a resolved config dict (``overrides`` applied)."""
    if isinstance(task, dict):
        return eval_config(task, list(overrides))
    return load_task(str(task), list(overrides), preset=preset)


def contract(cfg: dict, side: str) -> dict:
    """The policy contract of a side (its observation layout is the project's single definition)."""
    return make_contract(cfg, side)


def observation_columns(cfg: dict, side: str) -> list[dict]:
    """The columns of a side's observation (name, unit, scale, offset, description), in order."""
    return contract(cfg, side)["observation"]["columns"]


def observation_bounds(cfg: dict, side: str) -> tuple[np.ndarray, np.ndarray]:
    """(low, high) float32 of a side's observation, from the units and clips of its layout (module doc)."""
    cols = observation_columns(cfg, side)
    low = np.full(len(cols), -np.inf, dtype=np.float32)
    high = np.full(len(cols), np.inf, dtype=np.float32)
    for i, c in enumerate(cols):
        if c["unit"] == "1":
            low[i], high[i] = -1.0, 1.0
        elif c["unit"] == "rad":
            low[i], high[i] = 0.0, np.float32(math.pi)
        if c.get("clip_max") is not None:
            high[i] = min(high[i], np.float32(c["clip_max"]))  # obs = min((raw - offset) / scale, clip_max)
    return low, high


def resolve_policy(spec, side: str, cfg: dict, device: str, stochastic: bool = False):
    """A policy callable for ``side`` from a spec: ``ref:NAME``, a run directory or checkpoint, or a callable.

    Run directories and checkpoints are loaded as ``pewarp.evaluate.load_policy`` does (weights only) and
    refused when their domain or observation size is not the task's."""
    if callable(spec):
        return spec

    pol = load_policy(str(spec), side, cfg, device, stochastic=stochastic)
    if pol.domain is not None and pol.domain != cfg["domain"]:
        raise ValueError(f"{pol.source}: a policy of the {pol.domain} task '{pol.task}', this task "
                         f"{cfg['task']} is a {cfg['domain']} game")
    want = K.obs_dims_of(cfg)[0]
    if pol.obs_dim is not None and pol.obs_dim != want:
        raise ValueError(f"{pol.source}: the {side} policy of task '{pol.task}' observes {pol.obs_dim} values, "
                         f"task {cfg['task']} has {want} (another team size or obstacles?)")
    return pol.fn


class TerminalObserver:
    """Observations of the final state of the games that end in a step (see the module doc).

    Call ``before_step()`` right before ``game.step()`` and ``observe()`` right after; ``observe``
    returns the final-state observations ``(obs_p [G*n, D], obs_e [G, D])`` of every game (rows of
    games that did not end are meaningless: mask them with ``game.t.done``).
    """

    def __init__(self, game):
        self.game = game
        d, G = game.device, game.num_games
        nob = max(game.cfg["obstacles"]["count"], 1)
        self.obstacles0 = wp.zeros((G, nob), dtype=wp.vec4, device=d)
        self.steps = wp.zeros(G, dtype=wp.int32, device=d)
        self.obs_p = wp.zeros((G * game.num_pursuers, game.obs_dim), dtype=float, device=d)
        self.obs_e = wp.zeros((G, game.obs_dim), dtype=float, device=d)
        self.critic_p = wp.zeros((G * game.num_pursuers, game.critic_dim), dtype=float, device=d)
        self.critic_e = wp.zeros((G, game.critic_dim), dtype=float, device=d)
        self._steps_t = wp.to_torch(self.steps)
        self.t_obs_p, self.t_obs_e = wp.to_torch(self.obs_p), wp.to_torch(self.obs_e)

    def before_step(self) -> None:
        g = self.game
        wp.copy(self.obstacles0, g.obstacles)
        self._steps_t.copy_(g.t.step_count)

    def observe(self) -> tuple[torch.Tensor, torch.Tensor]:
        g = self.game
        self._steps_t.add_(1)
        inputs = [g.params, g.domain_params, g.curriculum.values, g.final_pos, g.final_vel, g.final_ref_pos, self.obstacles0,
                  self.steps, self.obs_p, self.obs_e, self.critic_p, self.critic_e]
        wp.launch(g.kernels.observe, (g.num_games, g.num_agents, g.critic_dim), inputs=inputs, device=g.device)
        return self.t_obs_p, self.t_obs_e


def prepare_game(cfg: dict, num_games: int, device: str | None, seed: int, cone: str):
    """A ``Game`` for the adapters: ``cone="final"`` freezes the task's final cone (as in evaluation),
    ``cone="curriculum"`` keeps the task's curriculum (move it with ``game.curriculum.set_progress``)."""
    if cone not in ("final", "curriculum"):
        raise ValueError(f"cone must be 'final' or 'curriculum', got {cone!r}")
    game = Game(cfg, num_games, device, seed)
    if cone == "final":
        game.curriculum.set_final()
        game.reset(seed)  # the first observations carry the final cone
    return game


def reset_seed(env, seed: int | None) -> int:
    """The seed of an adapter's next ``reset``: an explicit ``seed`` becomes ``env.seed`` and reseeds
    ``env._rng``; without one, the next draw of ``env._rng`` (seeded by the last explicit seed)."""
    if seed is not None:
        env.seed = int(seed)
        env._rng = np.random.default_rng(env.seed)
        return env.seed
    return int(env._rng.integers(0, 2**31 - 1))


def check_finite(actions: torch.Tensor, names) -> None:
    """A clear error for a NaN or inf action (``names(i)``: the name of row i)."""
    bad = ~torch.isfinite(actions).all(dim=-1)
    if bool(bad.any()):
        i = int(torch.nonzero(bad)[0, 0])
        raise ValueError(f"action of {names(i)} is not finite: {actions[i].tolist()} (every component must be a "
                         f"finite number; the engine would apply zero control)")
