"""Model mismatch of the prediction reward: the agents' model over t_p against the truth after t_p.

R_pred (DESIGN.md, "Rewards") scores where a pursuer will be relative to the evader t_p seconds
ahead if nobody thrusts, as the agents' model predicts it: the domain's ``predict`` (orbit: the CW
state transition matrix; drone: a straight line). The engine's truth is another model (orbit: the
nonlinear relative two-body motion, RK4). The mismatch of one sample is

    | predict(r_i - r_e, v_i - v_e, t_p)  -  (r_i(t_p) - r_e(t_p)) |     [m]

where r_i(t_p), r_e(t_p) are pursuer i and the evader propagated by the truth (the domain's own
``substep``, zero control, the game's substep length) for t_p from the same state: the position the
truth actually reaches where the prediction's assumption (no control) holds, so that the difference
is the model's error alone. (The position the played game reaches t_p later also carries both
sides' later impulses, up to dv_max t_p = 2.4 km at orbit_2v1's final t_p, which is not a model
error.) With ``game.perturbation`` > 0 the truth includes the perturbation acceleration, Gaussian
per axis with the engine's sigma_a and drawn afresh at every decision interval, from a generator of
its own (seeded per sample; not the engine's draws).

Samples are the states R_pred is computed from during each game's first episode: after every
decision of a game still on, the state after the step (``final_pos``/``final_vel`` at the decision
that ends it). Both functions come from the domain module (``dyn.predict``, ``dyn.substep``), the
same ``@wp.func``s the step kernel calls: nothing of CW is restated here.

In orbit, the CW model drops terms of second order in the offset from the reference point (the
differential gravity's quadratic part, of relative size |rho| / a), so scaling a whole state by s
scales the error by s^2 (``pewarp.evaluate.mismatch_scaling``); the drone's straight line is exact for zero control
(the error is float32 rounding, unless the speed limit binds, which zero control never makes it do).
"""

from __future__ import annotations

import functools
import math

import numpy as np
import torch
import warp as wp

from pewarp.game.params import GameParams


def metres_per_unit(dyn) -> float:
    """The kernel length unit in metres: orbit km, drone m. The kernels' control is a velocity (orbit, km/s)
    or an acceleration (drone, m/s^2) in kernel length units per second, so ``dyn.CONTROL_TO_SI`` is this factor."""
    return float(dyn.CONTROL_TO_SI)


@functools.cache
def build(dyn):
    """The mismatch kernel of a domain (one thread per game and pursuer)."""
    module = wp.get_module(f"pewarp_mismatch_{dyn.NAME}")

    @wp.kernel(enable_backward=False, module=module)
    def mismatch_kernel(
        p: GameParams,
        dom: dyn.Params,
        tp: float,
        substeps: int,
        per_decision: int,
        seed: int,
        step: int,
        unit_m: float,
        pos: wp.array2d(dtype=wp.vec3),
        vel: wp.array2d(dtype=wp.vec3),
        err: wp.array2d(dtype=float),
    ):
        g, i = wp.tid()
        n = p.num_pursuers
        ri = pos[g, i]
        vi = vel[g, i]
        re = pos[g, n]
        ve = vel[g, n]
        pred = dyn.predict(ri - re, vi - ve, tp, dom)
        h = tp / float(substeps)
        zero = wp.vec3(0.0)
        wi = wp.vec3(0.0)
        we = wp.vec3(0.0)
        state = wp.rand_init(seed, (step * err.shape[0] + g) * n + i)
        for k in range(substeps):
            if p.sigma_a > 0.0 and k % per_decision == 0:
                wi = p.sigma_a * wp.vec3(wp.randn(state), wp.randn(state), wp.randn(state))
                we = p.sigma_a * wp.vec3(wp.randn(state), wp.randn(state), wp.randn(state))
            ri, vi = dyn.substep(ri, vi, zero, wi, h, 0, dom)
            re, ve = dyn.substep(re, ve, zero, we, h, 1, dom)
        err[g, i] = wp.length(pred - (ri - re)) * unit_m

    return mismatch_kernel


def truth_substeps(cfg: dict, tp: float) -> tuple[int, int]:
    """(substeps over t_p, substeps per decision interval): the game's substep length T_d / substeps where t_p is a
    whole number of them, else the next shorter one that divides t_p."""
    g = cfg["game"]
    h = g["decision_interval"] / g["substeps"]
    m = max(1, int(math.ceil(tp / h - 1e-9)))
    return m, max(1, int(round(g["decision_interval"] / (tp / m))))


class MismatchMeter:
    """Collects the mismatch samples of an evaluation (``pewarp.evaluate.evaluate(..., mismatch=True)``).

    ``update`` after every step: ``active`` games not ended before it, ``first`` those ending at it (their state is
    ``final_pos``/``final_vel``)."""

    def __init__(self, game, seed: int = 0):
        from pewarp.game import kernels as K  # noqa: F401  (the game's module is built first)

        self.game = game
        self.kernel = build(game.dyn)
        self.tp = float(game.curriculum.values.numpy()[2])
        self.m, self.per = truth_substeps(game.cfg, self.tp) if self.tp > 0 else (0, 1)
        self.unit = metres_per_unit(game.dyn)
        self.seed = int(seed)
        G, n = game.num_games, game.num_pursuers
        dev = game.t.pos.device
        self.err = torch.zeros(G, n, dtype=torch.float32, device=dev)
        self._err_wp = wp.from_torch(self.err)
        self.samples: list[torch.Tensor] = []  # [G, n] per step, NaN where the game was over
        self.offsets: list[torch.Tensor] = []  # [G] the evader's distance from the reference point [m]
        self.k = 0

    def update(self, active: torch.Tensor, first: torch.Tensor) -> None:
        t = self.game.t
        sel = first[:, None, None]
        pos = torch.where(sel, t.final_pos, t.pos).contiguous()
        vel = torch.where(sel, t.final_vel, t.vel).contiguous()
        if self.m > 0:
            wp.launch(self.kernel, (self.game.num_games, self.game.num_pursuers),
                      inputs=[self.game.params, self.game.domain_params, self.tp, self.m, self.per, self.seed, self.k, self.unit,
                              wp.from_torch(pos, dtype=wp.vec3), wp.from_torch(vel, dtype=wp.vec3)],
                      outputs=[self._err_wp], device=self.game.device)
            e = self.err.clone()
        else:  # t_p = 0 (ablations baseline, cl): the prediction is the state itself
            e = torch.zeros_like(self.err)
        nan = torch.full_like(e, float("nan"))
        self.samples.append(torch.where(active[:, None], e, nan))
        off = pos[:, -1].norm(dim=-1) * self.unit
        self.offsets.append(torch.where(active, off, torch.full_like(off, float("nan"))))
        self.k += 1

    def result(self) -> dict:
        """``samples`` [T, G, n] m (NaN after a game's end), ``offsets`` [T, G] m, per-game mean, the evaluation's mean
        and 95th percentile over all samples, and t_p."""
        s = torch.stack(self.samples).cpu().numpy() if self.samples else np.zeros((0, self.game.num_games,
                                                                                   self.game.num_pursuers))
        off = torch.stack(self.offsets).cpu().numpy() if self.offsets else np.zeros((0, self.game.num_games))
        return {"samples": s, "offsets": off, "tp": self.tp, **summarize(s)}


def summarize(samples: np.ndarray) -> dict:
    """Per-game mean [G] and the mean and 95th percentile over every finite sample (m) of ``samples`` [T, G, n]."""
    G = samples.shape[1]
    flat = samples.reshape(samples.shape[0], G, -1).transpose(1, 0, 2).reshape(G, -1)
    ok = np.isfinite(flat)
    cnt = ok.sum(1)
    per_game = np.where(cnt > 0, np.where(ok, flat, 0.0).sum(1) / np.maximum(cnt, 1), np.nan)
    v = flat[ok]
    return {"per_game": per_game, "mean_m": float(v.mean()) if v.size else float("nan"),
            "p95_m": float(np.percentile(v, 95)) if v.size else float("nan"), "count": int(v.size)}


def block_summary(samples: np.ndarray, games: slice | np.ndarray) -> dict:
    """``summarize`` of the games ``games`` of a batched evaluation's samples."""
    return summarize(samples[:, games])
