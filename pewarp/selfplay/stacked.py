"""Several frozen actors of one architecture, each acting on its own rows, evaluated in one batched call.

A phase of league self-play puts the learner against several members of the opponent pool at once, each in its
own share of the games. ``SlotPolicy`` plays them: the opponent rows are cut into ``S`` equal slots, each slot
owned by one member (a member with a larger share owns several), and every layer of the MLP runs as one batched
matrix product over the slots (``torch.baddbmm`` with the members' weights stacked per slot), so a pool of 16
costs about what one actor over the same rows costs. The row indices and stacked weights are built once per
phase; a call gathers, multiplies and scatters on the device without a host synchronization.

It reads RSL-RL ``MLPModel`` actors (observation normalizer, ``mlp`` of Linear layers and one activation, a
Gaussian with a state-independent std), residual ones too (``pewarp.rl.residual``: the template's teacher, the same
for every member of a run's pool, acts once on all the rows, and each slot adds its bounded MLP output). Other actors
(SAC's) are played member by member (``LoopPolicy``).
"""

from __future__ import annotations

import torch
from torch import nn

from pewarp.rl.residual import residual_mean


def _linear_keys(state: dict) -> list[str]:
    """The ``mlp.K`` prefixes of the Linear layers in an MLPModel state dict, in order."""
    ks = sorted({k.rsplit(".", 1)[0] for k in state if k.startswith("mlp.") and k.endswith(".weight")},
                key=lambda k: int(k.split(".")[1]))
    return ks


def stackable(template: nn.Module) -> bool:
    """Whether ``template`` is an actor ``SlotPolicy`` can batch (an RSL-RL MLPModel with a scalar-std Gaussian)."""
    dist = getattr(template, "distribution", None)
    return (hasattr(template, "mlp") and hasattr(template, "obs_normalizer") and dist is not None
            and getattr(dist, "std_type", None) == "scalar")


def slot_rows(games: torch.Tensor, slots: int, per_game: int) -> torch.Tensor:
    """The opponent rows of ``games`` (sorted game indices) cut into ``slots`` equal slots: ``[slots, m]``, a slot
    padded with -1 where the games do not divide evenly. A game's ``per_game`` rows (its pursuers) stay in one slot."""
    g = games.numel()
    m_games = -(-g // slots)
    pad = torch.full((slots * m_games,), -1, dtype=torch.long, device=games.device)
    pad[:g] = games
    per = pad.view(slots, m_games)
    if per_game == 1:
        return per
    rows = per[:, :, None] * per_game + torch.arange(per_game, device=games.device)
    rows = torch.where(per[:, :, None] < 0, torch.full_like(rows, -1), rows)
    return rows.reshape(slots, m_games * per_game)


class SlotPolicy(nn.Module):
    """Members' actors on their slots of rows (see the module doc).

    ``template``: an actor of the architecture (its activation and normalizer epsilon are read); ``states``: the
    members' actor state dicts; ``owner[s]``: the member of slot s; ``rows``: ``[S, m]`` row indices per slot,
    -1 padding. ``forward(obs, stochastic_output)`` returns ``[R, 3]`` actions for the R rows of ``obs`` (rows in no slot
    get 0), the members' means or samples of their Gaussians."""

    def __init__(self, template: nn.Module, states: list[dict], owner: list[int], rows: torch.Tensor):
        super().__init__()
        if not stackable(template):
            raise TypeError("SlotPolicy batches RSL-RL MLPModel actors with a scalar-std Gaussian only")
        if len(owner) != rows.shape[0]:
            raise ValueError(f"{len(owner)} slot owners for {rows.shape[0]} slots")
        dev = rows.device
        acts = [m for m in template.mlp if not isinstance(m, nn.Linear)]
        self.act = acts[0] if acts else nn.Identity()
        norm = template.obs_normalizer
        self.eps = float(getattr(norm, "eps", 0.0))
        self.normalized = hasattr(norm, "_mean")
        keys = _linear_keys(states[0])
        sel = [states[i] for i in owner]

        def stack(key, f=lambda t: t):
            return torch.stack([f(s[key]).to(dev, torch.float32) for s in sel])

        self.weights = [stack(f"{k}.weight", lambda t: t.t()).contiguous() for k in keys]  # [S, in, out]
        self.biases = [stack(f"{k}.bias")[:, None, :] for k in keys]  # [S, 1, out]
        if self.normalized:
            self.mean = stack("obs_normalizer._mean")  # [S, 1, D]
            self.scale = stack("obs_normalizer._std") + self.eps
        self.std = stack("distribution.std_param").clamp(1e-6, 1e6)[:, None, :]  # [S, 1, 3]
        valid = rows >= 0
        self.rows = torch.where(valid, rows, torch.zeros_like(rows))
        self.valid = valid[..., None].to(torch.float32)
        self.dump = torch.where(valid, rows, torch.full_like(rows, -1))  # where each output goes (-1: nowhere)
        self.teacher = getattr(template, "teacher", None)  # residual actors (pewarp.rl.residual)
        self.residual_scale = float(getattr(template, "residual_scale", 1.0))

    def forward(self, obs, stochastic_output: bool = False) -> torch.Tensor:
        o = obs["policy"] if not isinstance(obs, torch.Tensor) else obs
        R = o.shape[0]
        x = o[self.rows]  # [S, m, D]
        if self.normalized:
            x = (x - self.mean) / self.scale
        last = len(self.weights) - 1
        for i, (w, b) in enumerate(zip(self.weights, self.biases)):
            x = torch.baddbmm(b, x, w)
            if i < last:
                x = self.act(x)
        if self.teacher is not None:  # the residual actor's mean: teacher(o) + s * tanh(mlp)
            x = residual_mean(self.teacher(o)[self.rows], x, self.residual_scale)
        if stochastic_output:
            x = x + self.std * torch.randn_like(x)
        out = torch.zeros(R + 1, x.shape[-1], device=o.device, dtype=x.dtype)
        idx = torch.where(self.dump >= 0, self.dump, torch.full_like(self.dump, R)).reshape(-1)
        out.index_copy_(0, idx, (x * self.valid).reshape(-1, x.shape[-1]))  # padding lands in the spare row R
        return out[:R]


class LoopPolicy(nn.Module):
    """The same contract as ``SlotPolicy`` for actors it cannot batch: each member's actor on its own rows in turn.
    ``actors``: one frozen actor per member."""

    def __init__(self, actors: list[nn.Module], owner: list[int], rows: torch.Tensor):
        super().__init__()
        self.actors = nn.ModuleList(actors)
        self.groups = []
        for j in range(len(actors)):
            r = rows[[s for s, o in enumerate(owner) if o == j]].reshape(-1)
            r = r[r >= 0]
            if r.numel():
                self.groups.append((j, r))

    def forward(self, obs, stochastic_output: bool = False) -> torch.Tensor:
        o = obs["policy"] if not isinstance(obs, torch.Tensor) else obs
        out = None
        for j, r in self.groups:
            sub = obs[r] if not isinstance(obs, torch.Tensor) else o[r]
            a = self.actors[j](sub, stochastic_output=stochastic_output)
            if out is None:
                out = torch.zeros(o.shape[0], a.shape[-1], device=o.device, dtype=a.dtype)
            out[r] = a
        return out if out is not None else torch.zeros(o.shape[0], 3, device=o.device)
