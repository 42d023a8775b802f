"""One side of the batched game as an RSL-RL ``VecEnv``, over an engine shared with the other side.

The pursuer side has G*n rows (row g*n + i is pursuer i of game g; the pursuers share one policy),
the evader side G rows. Observations are a TensorDict with the groups "policy" (agent-centric, the
observing agent first) and "critic" (the policy's view plus the full-state extras). The other side's
actions come from ``opponent`` (a frozen policy) or are passed to ``step`` (simultaneous training).

Every game end is part of the game, the t_f time-out included (the terminal reward is paid there and
the observations carry the time left), so ``extras["time_outs"]`` is all false: RSL-RL must not
bootstrap across any of them.
"""

from __future__ import annotations

from typing import Callable

import torch
from rsl_rl.env import VecEnv
from tensordict import TensorDict

from pewarp.engine import Game
from pewarp.game import kernels as K
from pewarp.game.layout import SIDES  # noqa: F401  (re-exported: the two sides, defined once there)


def other_side(side: str) -> str:
    return "evader" if side == "pursuer" else "pursuer"


def observation_view(game: Game, side: str) -> TensorDict:
    """A side's observation groups as views of the engine's buffers (no copy)."""
    t = game.t
    obs, critic = (t.obs_p, t.critic_p) if side == "pursuer" else (t.obs_e, t.critic_e)
    return TensorDict({"policy": obs, "critic": critic}, batch_size=[obs.shape[0]], device=obs.device)


class TeamVecEnv(VecEnv):
    """One side (``"pursuer"`` or ``"evader"``) of a shared ``Game``."""

    num_envs: int
    """Rows: games x agents of this side."""
    num_actions: int
    """Normalized control per agent: 3 (delta-v or acceleration, scaled by u_max and norm-clipped)."""
    max_episode_length: int
    """Decisions per game (t_f / T_d)."""
    device: torch.device
    """Device of every tensor going in or out."""
    cfg: dict
    """The resolved task configuration."""

    def __init__(self, game: Game, side: str, opponent: Callable[[TensorDict], torch.Tensor] | None = None):
        if side not in SIDES:
            raise ValueError(f"side must be one of {SIDES}, got {side!r}")
        self.game, self.side, self.opponent = game, side, opponent
        self.agents = game.num_pursuers if side == "pursuer" else 1
        self.num_envs = game.num_games * self.agents
        self.num_actions = 3
        self.max_episode_length = game.horizon_steps
        self.device = game.t.obs_p.device
        self.cfg = game.cfg
        t = game.t
        self._obs, self._critic, self._rew = (
            (t.obs_p, t.critic_p, t.rew_p) if side == "pursuer" else (t.obs_e, t.critic_e, t.rew_e)
        )
        self._time_outs = torch.zeros(self.num_envs, dtype=torch.bool, device=self.device)

    # ---------------------------------------------------------------- VecEnv
    @property
    def episode_length_buf(self) -> torch.Tensor:
        """Decisions played in the current game of each row."""
        return self._per_row(self.game.t.step_count).long()

    @episode_length_buf.setter
    def episode_length_buf(self, value: torch.Tensor) -> None:
        raise NotImplementedError("games start together; random initial episode lengths are not supported")

    def get_observations(self) -> TensorDict:
        """Fresh copies of this side's observation groups (RSL-RL keeps references)."""
        return TensorDict(
            {"policy": self._obs.clone(), "critic": self._critic.clone()}, batch_size=[self.num_envs], device=self.device
        )

    def opponent_observations(self) -> TensorDict:
        """The other side's observations (views, read at once by the opponent policy)."""
        return observation_view(self.game, other_side(self.side))

    def step(self, actions: torch.Tensor, opponent_actions: torch.Tensor | None = None):
        """Apply this side's actions (and the opponent's), step every game, return this side's view."""
        game = self.game
        game.set_actions(self.side, actions)
        if opponent_actions is None:
            if self.opponent is None:
                raise RuntimeError(f"the {self.side} env has no opponent: set env.opponent or pass opponent_actions")
            with torch.inference_mode():
                opponent_actions = self.opponent(self.opponent_observations())
        game.set_actions(other_side(self.side), opponent_actions)
        game.step()
        return self.collect()

    def collect(self):
        """(observations, rewards, dones, extras) of this side after the last step."""
        t = self.game.t
        dones = self._per_row(t.done).clone()
        extras = {"time_outs": self._time_outs.clone(), "log": self.log_values()}
        return self.get_observations(), self._rew.clone(), dones, extras

    # ---------------------------------------------------------------- helpers
    def _per_row(self, per_game: torch.Tensor) -> torch.Tensor:
        return per_game.repeat_interleave(self.agents) if self.agents > 1 else per_game

    def log_values(self) -> dict[str, torch.Tensor]:
        """On-device values for ``extras["log"]``: this step's reward terms and the window's game-end rates."""
        t, n = self.game.t, self.game.num_pursuers
        terms = t.terms[:, :n].reshape(-1, K.NUM_TERMS) if self.side == "pursuer" else t.terms[:, n]
        means = terms.mean(0)
        out = {f"/reward/{name}": means[i] for i, name in enumerate(K.TERMS)}
        s = t.stats
        games = s[K.ST_GAMES].clamp(min=1.0)
        for i, name in enumerate(K.CAUSES):
            if i:
                out[f"/game/rate_{name}"] = (s[i] / games).float()
        caps = s[K.CAPTURE].clamp(min=1.0)
        out["/game/success_rate"] = (s[K.CAPTURE] / games).float()
        out["/game/capture_time"] = (s[K.ST_CAPTURE_TIME] / caps).float()
        out["/game/dv_pursuers"] = (s[K.ST_DV_P] / games).float()
        out["/game/dv_evader"] = (s[K.ST_DV_E] / games).float()
        out["/curriculum/L"] = t.curriculum[0]
        out["/curriculum/theta_deg"] = torch.rad2deg(t.curriculum[1])
        out["/curriculum/tp"] = t.curriculum[2]
        return out
