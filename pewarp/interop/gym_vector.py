"""Gymnasium ``VectorEnv`` of one side (pursuers or evader) over G games on the engine's device.

The other side is played inside ``step`` by a frozen policy (a run directory or checkpoint, loaded
weights-only as ``pewarp.evaluate.load_policy`` does, its mean action) or a reference opponent
(``ref:idle``, ``ref:flee``, ``ref:guidance``; see ``pewarp.opponents``), or any callable
``observations TensorDict -> [rows, 3]`` actions.

* Sub-environments are the learning side's agents, as in the project's own training: the pursuer
  side has ``num_envs = G * n`` rows (row ``g * n + i`` is pursuer i of game g; the pursuers share one
  policy), the evader side ``G`` rows. All rows of a game end together.
* ``single_observation_space``: the side's ``Box`` (bounds from the observation layout's units, see
  ``pewarp.interop.common``; ``observation_columns`` lists the columns); ``single_action_space``:
  ``Box(-1, 1, (3,))``, the normalized control. A NaN or inf action raises ``ValueError``.
* Every game end is a **termination**, the horizon t_f included (part of the game); ``truncations``
  are always false. The engine resets a finished game in the same step, so the env autoresets in
  ``AutoresetMode.SAME_STEP``: the observation returned for a finished row is the first of its next
  game, and ``infos`` carries, Gymnasium's way (a value per row plus a ``_key`` mask), ``cause``
  (end cause names), ``decisions`` (decisions played) and, with ``final_obs=True``, ``final_obs`` (the
  observation of the final state, built by the engine's own observation kernel).
* ``array_type="numpy"`` (default, Gymnasium's contract: what the spaces contain) returns NumPy arrays,
  ``"torch"`` tensors on the engine's device (``metadata["torch"]``; no copy, for a learner on the same
  device); actions may be either. ``env.device`` is the engine's torch device (skrl's wrapper reads it).
* ``autoreset_mode``: ``AutoresetMode.SAME_STEP`` (default) as above, or ``AutoresetMode.NEXT_STEP``: the
  step in which a game ends returns its final observation (and ``terminated``), the next step returns the
  first observation of its next game with reward 0, not terminated, and ignores that row's action, as
  Gymnasium's own vector envs do (its ``NormalizeObservation`` and other stateful wrappers need it). The
  engine restarts a game in the step that ends it; in NEXT_STEP mode the following step of that game is
  played and then undone (``Game.save_games`` / ``restore_games``: its state, step count, effort and
  generator), so every game still starts from its reset state. Only the engine's window statistics count
  the undone step's end, where a game ends in its very first decision.
* ``infos["log"]`` (``log_key``; None: off): in every step where games end, one-element tensors with the rate
  of each end cause over those games. skrl's trainer logs such scalars to TensorBoard from the key its
  ``environment_info`` names (``"log"``, as in its Isaac Lab configurations); Gymnasium's own
  ``RecordEpisodeStatistics`` writes ``infos["episode"]``, which is left to it.
* ``render()`` returns None (no live rendering; ``train/replay.py`` writes a GIF) and ``call("render")``
  a None per row, so trainers that render every step (skrl's by default) run.
* ``cone="final"`` (default) plays at the task's final cone; ``cone="curriculum"`` keeps the task's
  curriculum, moved with ``env.game.curriculum.set_progress(p)``.

Example (the pursuers of orbit_2v1 against the fleeing reference evader, 64 games)::

    from pewarp.interop import OneSideVectorEnv

    env = OneSideVectorEnv("orbit_2v1", side="pursuer", opponent="ref:flee", num_games=64)
    obs, infos = env.reset(seed=0)                  # torch [128, 24]
    obs, rew, term, trunc, infos = env.step(env.action_space.sample())
"""

from __future__ import annotations

import numpy as np
import torch
from gymnasium import spaces
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from pewarp.interop.common import (CAUSES, TerminalObserver, check_finite, observation_bounds, observation_columns,
                                   prepare_game, reset_seed, resolve_policy, task_config)

AUTORESET_MODES = (AutoresetMode.SAME_STEP, AutoresetMode.NEXT_STEP)
from pewarp.rl.vecenv import SIDES, observation_view, other_side

ARRAY_TYPES = ("torch", "numpy")


class OneSideVectorEnv(VectorEnv):
    """One side of G games as a Gymnasium vector env (see the module doc); the engine is ``env.game``.

    ``task``: a task name or YAML path (default: the opponent run's task), ``side``: ``"pursuer"`` or
    ``"evader"``, ``opponent``: a spec for the other side (``ref:NAME``, a run directory or checkpoint)
    or a callable. ``stochastic_opponent`` samples a trained opponent's actions instead of its mean.
    """

    metadata = {"autoreset_mode": AutoresetMode.SAME_STEP, "render_modes": []}

    def __init__(self, task=None, side: str = "pursuer", opponent="ref:idle", *, num_games: int = 64,
                 device: str | None = "cpu", seed: int | None = None, array_type: str = "numpy", overrides=(),
                 preset: str | None = None, cone: str = "final", final_obs: bool = True,
                 stochastic_opponent: bool = False, autoreset_mode=AutoresetMode.SAME_STEP,
                 log_key: str | None = "log"):
        if side not in SIDES:
            raise ValueError(f"side must be 'pursuer' or 'evader', got {side!r}")
        if array_type not in ARRAY_TYPES:
            raise ValueError(f"array_type must be 'torch' or 'numpy', got {array_type!r}")
        if autoreset_mode not in AUTORESET_MODES:
            raise ValueError(f"autoreset_mode must be AutoresetMode.SAME_STEP or NEXT_STEP, got {autoreset_mode!r}")
        if task is None:
            if callable(opponent) or str(opponent).startswith("ref:"):
                raise ValueError("give the task: a reference or callable opponent does not name one")
            from pewarp.evaluate import load_checkpoint_file

            task = load_checkpoint_file(str(opponent))["cfg"]
        self.cfg = task_config(task, overrides, preset)
        self.seed = int(self.cfg["seed"] if seed is None else seed)
        self.game = prepare_game(self.cfg, num_games, device, self.seed, cone)
        self.side, self.array_type, self.want_final_obs = side, array_type, bool(final_obs)
        self.opponent_side = other_side(side)
        self.tdevice = self.game.t.obs_p.device
        self.opponent = resolve_policy(opponent, self.opponent_side, self.cfg, str(self.tdevice), stochastic_opponent)
        self.opponent_spec = opponent if not callable(opponent) else getattr(opponent, "__name__", "callable")
        n = self.game.num_pursuers
        self.agents_per_game = n if side == "pursuer" else 1
        self.num_envs = self.game.num_games * self.agents_per_game
        low, high = observation_bounds(self.cfg, side)
        self.single_observation_space = spaces.Box(low, high, dtype=np.float32)
        self.single_action_space = spaces.Box(-1.0, 1.0, (3,), dtype=np.float32)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.metadata = dict(self.metadata, torch=array_type == "torch", autoreset_mode=autoreset_mode)
        self.autoreset_mode, self.log_key = autoreset_mode, log_key
        self.device = self.tdevice
        self.render_mode = None
        t = self.game.t
        self._obs, self._rew = (t.obs_p, t.rew_p) if side == "pursuer" else (t.obs_e, t.rew_e)
        self._terminal = TerminalObserver(self.game)
        self._rng = np.random.default_rng(self.seed)
        self._truncations = torch.zeros(self.num_envs, dtype=torch.bool, device=self.tdevice)
        self._pending = torch.zeros(self.game.num_games, dtype=torch.bool, device=self.tdevice)  # NEXT_STEP
        self._started = False

    def observation_columns(self) -> list[dict]:
        """The columns of an observation row: name, unit, scale (obs = raw / scale), description."""
        return observation_columns(self.cfg, self.side)

    # ------------------------------------------------------------------ API
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        """Start every game afresh: game g of seed s as in ``Game(cfg, G, seed=s)``; without a seed, the next
        seed of a generator seeded by the last explicit one."""
        super().reset(seed=seed)
        self.game.reset(reset_seed(self, seed))
        if callable(getattr(self.opponent, "reset", None)):  # a stateful reference (ref:flee) forgets old games
            self.opponent.reset()
        self._pending.zero_()
        self._started = True
        return self._out(self._obs.clone()), {}

    def step(self, actions):
        if not self._started:
            raise RuntimeError("call reset() before step()")
        a = self._as_tensor(actions)
        check_finite(a, lambda i: f"row {i} ({self._row_name(i)})")
        game = self.game
        with torch.inference_mode():
            opp = self.opponent(observation_view(game, self.opponent_side)).float().contiguous()
        game.set_actions(self.side, a)
        game.set_actions(self.opponent_side, opp)
        steps = game.t.step_count + 1  # decisions played once this step is done
        next_step = self.autoreset_mode == AutoresetMode.NEXT_STEP
        held = self._pending.clone() if next_step else None  # games whose reset state this step must keep
        saved = game.save_games() if next_step and bool(held.any()) else None  # (a copy only when one is held)
        if self.want_final_obs or next_step:
            self._terminal.before_step()
        game.step()
        t = game.t
        if saved is not None:
            game.restore_games(saved, held)  # the step of a game that had just ended is undone: its reset state
        obs = self._obs.clone()
        rew = self._rew.clone()
        ended = t.done != 0
        if next_step:
            ended = ended & ~held
            rew = torch.where(self._per_row(held), torch.zeros_like(rew), rew)
        done = self._per_row(ended)
        infos: dict = {}
        if bool(done.any()):
            mask = done.cpu().numpy()
            cause = self._per_row(t.cause).cpu().numpy()
            names = np.array([CAUSES[c] if m else "" for c, m in zip(cause, mask)], dtype=object)
            infos["cause"], infos["_cause"] = names, mask
            infos["decisions"] = np.where(mask, self._per_row(steps).cpu().numpy(), 0)
            infos["_decisions"] = mask
            if self.want_final_obs or next_step:
                fin_p, fin_e = self._terminal.observe()
                fin = (fin_p if self.side == "pursuer" else fin_e).clone()
                if next_step:  # the final observation is the observation of this step
                    obs = torch.where(done[:, None], fin, obs)
                if self.want_final_obs:
                    infos["final_obs"], infos["_final_obs"] = self._out(fin), mask
            if self.log_key is not None:
                infos[self.log_key] = self._end_rates(t.cause[ended])
        if next_step:
            self._pending.copy_(ended)
        return self._out(obs), self._out(rew), self._out(done), self._out(self._truncations.clone()), infos

    def _end_rates(self, causes: torch.Tensor) -> dict:
        """One-element tensors: the rate of each end cause among ``causes`` (the games that ended in this step)."""
        n = max(int(causes.numel()), 1)
        return {f"Game / {name} rate": (causes == i).sum().float().reshape(1) / n for i, name in enumerate(CAUSES) if i}

    def call(self, name: str, *args, **kwargs) -> tuple:
        """Gymnasium's per-sub-environment call: ``name`` (a method or attribute of this env) once for every row,
        as a tuple of ``num_envs`` results (``call("render")``: a None per row)."""
        attr = getattr(self, name)
        value = attr(*args, **kwargs) if callable(attr) else attr
        return (value,) * self.num_envs

    def close_extras(self, **kwargs):
        pass

    def render(self):
        """None: no live rendering (``render_mode`` is None); ``train/replay.py`` writes a replay GIF."""
        return None

    # ------------------------------------------------------------------ helpers
    def _row_name(self, i: int) -> str:
        if self.side == "evader":
            return f"evader of game {i}"
        n = self.agents_per_game
        return f"pursuer_{i % n} of game {i // n}"

    def _per_row(self, per_game: torch.Tensor) -> torch.Tensor:
        return per_game.repeat_interleave(self.agents_per_game) if self.agents_per_game > 1 else per_game

    def _as_tensor(self, actions) -> torch.Tensor:
        if isinstance(actions, torch.Tensor):
            a = actions.detach().to(device=self.tdevice, dtype=torch.float32)
        else:
            try:
                a = torch.as_tensor(np.asarray(actions, dtype=np.float32), device=self.tdevice)
            except (TypeError, ValueError) as e:
                raise ValueError(f"actions must be a numeric array of shape ({self.num_envs}, 3): {e}") from None
        if tuple(a.shape) != (self.num_envs, 3):
            raise ValueError(f"actions must have shape ({self.num_envs}, 3) ({self.game.num_games} games x "
                             f"{self.agents_per_game} {self.side} rows), got {tuple(a.shape)}")
        return a.contiguous()

    def _out(self, x: torch.Tensor):
        if self.array_type == "torch":
            return x
        return x.detach().cpu().numpy()
