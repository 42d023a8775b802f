"""PettingZoo ``ParallelEnv`` over the engine: one game (``PursuitEvasionParallelEnv``), or a small batch
of games stepped together and exposed game by game (``ParallelGameBatch``).

Agents ``pursuer_0`` .. ``pursuer_{n-1}`` and ``evader`` act at once every decision (T_d of the task).

* Observations: the engine's policy observations (float32, agent-centric, scaled to order one; the
  observing pursuer first), the same values ``TeamVecEnv`` hands RSL-RL. ``observation_space(agent)``
  is a ``Box`` whose bounds come from the layout's units (``pewarp.interop.common``);
  ``observation_columns(agent)`` lists the columns (name, unit, scale) of the project's one layout
  definition. Actions: ``Box(-1, 1, (3,))``, the normalized control (delta-v per decision in orbit,
  acceleration in drones) that the engine multiplies by u_max and norm-clips; a NaN or inf action is
  refused with a ``ValueError`` naming the agent.
* Rewards: each agent's reward of the decision (``Game.rew_p`` / ``rew_e``, Table 3 weights and the
  fault rule).
* Every game end is a **termination** of every agent, the horizon t_f included: t_f is part of the
  game (the terminal reward is paid there, the observation carries the time left). ``truncations``
  are always false. At the end ``infos[agent]`` holds ``cause`` (``capture``, ``timeout``, ``keepin``,
  ``collision``, ``pursuer_crash``, ``evader_crash``) and ``decisions`` (decisions played), and the
  returned observation is that of the final state (the engine's own observation kernel on it); the
  agents then leave (``agents == []``) until ``reset``.
* ``reset(seed=s)`` starts game g exactly as ``Game(cfg, G, seed=s)`` does (a per-game counter-based
  RNG); ``reset()`` without a seed draws the next seed from a generator seeded by the last explicit
  seed (the constructor's ``seed``, default the task's), so a sequence of resets repeats.
* ``cone="final"`` (default) plays at the task's final cone, as evaluation does;
  ``cone="curriculum"`` keeps the task's curriculum (``env.game.curriculum.set_progress(p)``).

Example::

    from pewarp.interop import PursuitEvasionParallelEnv

    env = PursuitEvasionParallelEnv("orbit_2v1")
    obs, infos = env.reset(seed=0)
    while env.agents:
        actions = {a: env.action_space(a).sample() for a in env.agents}
        obs, rewards, terminations, truncations, infos = env.step(actions)
    print(infos["evader"]["cause"])
"""

from __future__ import annotations

import numpy as np
import torch
from gymnasium import spaces
from pettingzoo import ParallelEnv

from pewarp.interop.common import (CAUSES, TerminalObserver, check_finite, observation_bounds, observation_columns,
                                   prepare_game, reset_seed, task_config)

EVADER = "evader"


def agent_names(num_pursuers: int) -> list[str]:
    """``pursuer_0`` .. ``pursuer_{n-1}``, then ``evader`` (the engine's agent order)."""
    return [f"pursuer_{i}" for i in range(num_pursuers)] + [EVADER]


class ParallelGameBatch:
    """G games stepped together, each exposed as a PettingZoo game (lists with one entry per game).

    ``reset`` returns ``(observations, infos)``, ``step(actions)`` ``(observations, rewards,
    terminations, truncations, infos)``: lists of G PettingZoo dicts, ``actions`` a list of G action
    dicts (a game whose agents have left takes ``{}`` or ``None``). Each game is played once per
    reset, as in an evaluation: a game that ended keeps ``agents[g] == []`` (its engine slot idles
    with zero control) until ``reset``. Game g of seed s is game g of ``Game(cfg, G, seed=s)``.
    """

    def __init__(self, task="orbit_2v1", num_games: int = 4, *, overrides=(), preset: str | None = None,
                 device: str | None = "cpu", seed: int | None = None, cone: str = "final"):
        self.cfg = task_config(task, overrides, preset)
        self.seed = int(self.cfg["seed"] if seed is None else seed)
        self.game = prepare_game(self.cfg, num_games, device, self.seed, cone)
        self.num_games = self.game.num_games
        self.num_pursuers = n = self.game.num_pursuers
        self.possible_agents = agent_names(n)
        self._index = {a: i for i, a in enumerate(self.possible_agents)}
        self._columns = {side: observation_columns(self.cfg, side) for side in ("pursuer", "evader")}
        self._obs_spaces = {}
        for a in self.possible_agents:
            low, high = observation_bounds(self.cfg, self.side_of(a))
            self._obs_spaces[a] = spaces.Box(low, high, dtype=np.float32)
        self._act_spaces = {a: spaces.Box(-1.0, 1.0, (3,), dtype=np.float32) for a in self.possible_agents}
        self.agents: list[list[str]] = [[] for _ in range(self.num_games)]
        self._terminal = TerminalObserver(self.game)
        self._rng = np.random.default_rng(self.seed)
        self._actions = torch.zeros(self.num_games, n + 1, 3, dtype=torch.float32)

    # ------------------------------------------------------------------ spaces
    def side_of(self, agent: str) -> str:
        self._check_agent(agent)
        return "evader" if agent == EVADER else "pursuer"

    def _check_agent(self, agent) -> None:
        if agent not in self._index:
            raise ValueError(f"unknown agent {agent!r}: the agents of task {self.cfg['task']} are "
                             f"{', '.join(self.possible_agents)}")

    def observation_space(self, agent: str) -> spaces.Box:
        self._check_agent(agent)
        return self._obs_spaces[agent]

    def action_space(self, agent: str) -> spaces.Box:
        self._check_agent(agent)
        return self._act_spaces[agent]

    def observation_columns(self, agent: str) -> list[dict]:
        """The columns of ``agent``'s observation: name, unit, scale (obs = raw / scale), description."""
        return self._columns[self.side_of(agent)]

    # ------------------------------------------------------------------ episodes
    def reset(self, seed: int | None = None, options: dict | None = None):
        self.game.reset(reset_seed(self, seed))
        self.agents = [list(self.possible_agents) for _ in range(self.num_games)]
        obs_p, obs_e = self._host(self.game.t.obs_p), self._host(self.game.t.obs_e)
        obs = [self._obs_dict(g, obs_p, obs_e) for g in range(self.num_games)]
        infos = [{a: {} for a in self.agents[g]} for g in range(self.num_games)]
        return obs, infos

    def step(self, actions: list[dict | None]):
        G, n = self.num_games, self.num_pursuers
        if not isinstance(actions, (list, tuple)) or len(actions) != G:
            raise ValueError(f"actions must be a list of {G} dicts (one per game), got {type(actions).__name__}"
                             + (f" of length {len(actions)}" if isinstance(actions, (list, tuple)) else ""))
        if not any(self.agents):
            raise RuntimeError("every game has ended: call reset()")
        self._actions.zero_()
        for g, act in enumerate(actions):
            self._write_actions(g, act or {})
        check_finite(self._actions.view(-1, 3), lambda i: self.possible_agents[i % (n + 1)]
                     + (f" of game {i // (n + 1)}" if G > 1 else ""))
        t = self.game.t
        t.actions.copy_(self._actions.to(t.actions.device))
        self._terminal.before_step()
        self.game.step()
        fin_p, fin_e = (self._host(x) for x in self._terminal.observe())
        obs_p, obs_e = self._host(t.obs_p), self._host(t.obs_e)
        rew_p, rew_e = self._host(t.rew_p), self._host(t.rew_e)
        done, cause = self._host(t.done), self._host(t.cause)
        steps = self._host(self._terminal._steps_t)
        out = ([], [], [], [], [])
        for g in range(G):
            live = self.agents[g]
            if not live:
                for o in out:
                    o.append({})
                continue
            ended = bool(done[g])
            o = self._obs_dict(g, fin_p, fin_e) if ended else self._obs_dict(g, obs_p, obs_e)
            out[0].append(o)
            out[1].append({a: float(rew_e[g] if a == EVADER else rew_p[g * n + self._index[a]]) for a in live})
            out[2].append({a: ended for a in live})
            out[3].append({a: False for a in live})
            info = {"cause": CAUSES[int(cause[g])], "decisions": int(steps[g])} if ended else {}
            out[4].append({a: dict(info) for a in live})
            if ended:
                self.agents[g] = []
        return out

    # ------------------------------------------------------------------ helpers
    @staticmethod
    def _host(x: torch.Tensor) -> np.ndarray:
        return x.detach().cpu().numpy().copy()

    def _obs_dict(self, g: int, obs_p: np.ndarray, obs_e: np.ndarray) -> dict:
        n = self.num_pursuers
        return {a: (obs_e[g] if a == EVADER else obs_p[g * n + self._index[a]]).copy() for a in self.agents[g]}

    def _write_actions(self, g: int, act) -> None:
        if not isinstance(act, dict):
            raise ValueError(f"the actions of game {g} must be a dict agent -> action, got {type(act).__name__}")
        live = self.agents[g]
        for a in act:
            self._check_agent(a)
            if a not in live:
                raise ValueError(f"agent {a!r} of game {g} has left the game (it ended): call reset()")
        missing = [a for a in live if a not in act]
        if missing:
            raise ValueError(f"no action for {', '.join(missing)}" + (f" of game {g}" if self.num_games > 1 else "")
                             + ": every live agent acts every decision")
        for a, u in act.items():
            try:
                u = torch.as_tensor(np.asarray(u, dtype=np.float32))
            except (TypeError, ValueError) as e:
                raise ValueError(f"action of {a} is not a numeric array: {e}") from None
            if tuple(u.shape) not in ((3,), (1, 3)):
                raise ValueError(f"action of {a} must have shape (3,), got {tuple(u.shape)}")
            self._actions[g, self._index[a]] = u.reshape(3)


class PursuitEvasionParallelEnv(ParallelEnv):
    """One game as a PettingZoo ``ParallelEnv`` (see the module doc); the engine is ``env.game``."""

    metadata = {"name": "pewarp_pursuit_evasion_v0", "render_modes": [], "is_parallelizable": True}

    def __init__(self, task="orbit_2v1", *, overrides=(), preset: str | None = None, device: str | None = "cpu",
                 seed: int | None = None, cone: str = "final"):
        self.batch = ParallelGameBatch(task, 1, overrides=overrides, preset=preset, device=device, seed=seed,
                                       cone=cone)
        self.cfg, self.game = self.batch.cfg, self.batch.game
        self.possible_agents = list(self.batch.possible_agents)
        self.agents = []
        self.render_mode = None

    def observation_space(self, agent: str) -> spaces.Box:
        return self.batch.observation_space(agent)

    def action_space(self, agent: str) -> spaces.Box:
        return self.batch.action_space(agent)

    def observation_columns(self, agent: str) -> list[dict]:
        return self.batch.observation_columns(agent)

    def reset(self, seed: int | None = None, options: dict | None = None):
        obs, infos = self.batch.reset(seed, options)
        self.agents = list(self.batch.agents[0])
        return obs[0], infos[0]

    def step(self, actions: dict):
        if not self.agents:
            raise RuntimeError("the game has ended (or was never started): call reset()")
        out = self.batch.step([actions])
        self.agents = list(self.batch.agents[0])
        return tuple(o[0] for o in out)

    def render(self):
        raise NotImplementedError("no live rendering: write a replay GIF with train/replay.py")

    def close(self):
        pass


def parallel_env(task="orbit_2v1", **kw) -> PursuitEvasionParallelEnv:
    """``PursuitEvasionParallelEnv(task, **kw)`` under PettingZoo's customary constructor name."""
    return PursuitEvasionParallelEnv(task, **kw)
