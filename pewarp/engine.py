"""The batched game engine: Warp buffers for G games, one step for all of them, zero-copy torch views.

``Game`` owns every buffer (allocated once), launches the domain's kernels and exposes inputs and
outputs as torch tensors that share memory with the Warp arrays. On CUDA the whole step (curriculum
update, game step, observations) is captured once as a CUDA graph on Warp's device stream, which is
also made torch's current stream, and replayed; on CPU the same kernels are launched directly.
Nothing in ``step`` waits for the host.

NaN or inf actions are sanitized in the kernel (that agent applies zero control for that decision)
and counted in ``stats[ST_BAD_ACTIONS]``; they never reach the state.

When a game ends, ``done`` is 1, ``cause`` says why, ``hit`` is 1 where a pursuer came within d_safe_pe of the
evader (both sides at fault), ``final_pos``/``final_vel``/``final_ref_pos`` keep the last state of the old game
(the evader's unforced reference point included), and the game is reset in place: the observation returned for it is the first of
the new game.
"""

from __future__ import annotations

import math
import os
import sys

import numpy as np
import torch
import warp as wp

from pewarp.dynamics import get_domain
from pewarp.game import kernels as K
from pewarp.game.params import MAX_AGENTS, params_from_config
from pewarp.game.spec import initial_centres

wp.config.quiet = True  # no start-up banner, no module-load lines: only Warp's warnings and errors
wp.config.log_level = max(int(wp.config.log_level), wp.LOG_WARNING)


NO_DRIVER = "Warp CUDA warning: Could not find or load the NVIDIA CUDA driver"
_warp_ready = False


def init_warp() -> None:
    """Initialize Warp without its start-up report. On a machine without a CUDA driver Warp's native library also
    writes a warning that GPU execution is unavailable (to the process's stderr, from C): the normal case on a CPU
    machine, where asking for a CUDA device is refused with a clear error anyway (``resolve_device``). That one line
    is held back; anything else Warp writes while it starts is passed on."""
    global _warp_ready
    if _warp_ready:
        return
    import tempfile

    sys.stderr.flush()
    saved = os.dup(2)
    with tempfile.TemporaryFile(mode="w+b") as tmp:
        os.dup2(tmp.fileno(), 2)
        try:
            wp.init()
        finally:
            os.dup2(saved, 2)
            os.close(saved)
        tmp.seek(0)
        text = tmp.read().decode(errors="replace")
    rest = "".join(ln for ln in text.splitlines(keepends=True) if not ln.startswith(NO_DRIVER))
    if rest:
        sys.stderr.write(rest)
    _warp_ready = True


def resolve_device(device: str | None) -> str:
    """'cuda:0' when a GPU is present and no device is asked for; validate an explicit one."""
    init_warp()
    if device is None:
        return "cuda:0" if wp.is_cuda_available() else "cpu"
    if device.startswith("cuda") and not wp.is_cuda_available():
        raise ValueError(f"device '{device}' asked for, but no CUDA device is available (use --device cpu)")
    try:
        wp.get_device(device)
    except Exception as e:  # noqa: BLE001 - warp raises several types here
        raise ValueError(f"unknown device '{device}': {e}") from e
    return device


class Curriculum:
    """The capture cone (L, theta), the prediction horizon t_p and the obstacles' radius fraction as a device
    array read by every step (the fraction when a game starts).

    The values move linearly from the initial to the final ones with a progress in [0, 1]. With
    ``by: games`` a one-thread kernel computes the progress from the number of games ended across the
    batch (``episodes`` / N) at the start of every step; with ``by: iterations`` the trainer sets it
    between iterations (``set_progress``: the fraction of the run's iterations over
    ``curriculum.until``), so that a run reaches the final cone at the same point of its schedule at
    every batch size. Disabled, the values hold the final ones (or what ``set_fixed`` wrote). Units:
    L in kernel distance units, theta in radians, t_p in seconds, the radius fraction a number in (0, 1].
    """

    def __init__(self, cfg: dict, device: str):
        c = cfg["curriculum"]
        self.device = device
        L0, L1 = c["L"]
        th0, th1 = (math.radians(x) for x in c["theta"])
        tp0, tp1 = c["tp"]
        f0, f1 = c["obstacle_radius"]
        self.final = (L1, th1, tp1, f1)
        self.initial = (L0, th0, tp0, f0)
        self.enabled = bool(c["enabled"])
        self.by_games = c["by"] == "games"
        self.num_episodes = int(c["episodes"])
        self._progress = 0.0  # by iterations: the last value set
        on = 1.0 if self.enabled and self.by_games else 0.0
        self.sched = wp.array([on, float(self.num_episodes), L0, L1, th0, th1, tp0, tp1, f0, f1], dtype=float,
                              device=device)
        self.values = wp.array(self.initial if self.enabled else self.final, dtype=float, device=device)
        self.episodes = wp.zeros(1, dtype=wp.int64, device=device)

    def launch(self) -> None:
        wp.launch(K.curriculum_kernel, 1, inputs=[self.sched, self.episodes], outputs=[self.values], device=self.device)

    def _values_at(self, prog: float) -> np.ndarray:
        return np.array([a + (b - a) * prog for a, b in zip(self.initial, self.final)], dtype=np.float32)

    def set_progress(self, prog: float) -> None:
        """By iterations: move the values to progress ``prog`` (clipped to [0, 1]); call between steps."""
        if not self.enabled or self.by_games:
            return
        self._progress = min(1.0, max(0.0, float(prog)))
        self.values.assign(self._values_at(self._progress))

    def set_fixed(self, L: float, theta: float, tp: float, obstacle_radius: float | None = None) -> None:
        """Freeze the values (evaluation uses the final ones); the radius fraction defaults to the final one."""
        f = self.final[3] if obstacle_radius is None else obstacle_radius
        self.enabled = False
        self.sched.assign(np.array([0.0, float(self.num_episodes), L, L, theta, theta, tp, tp, f, f], dtype=np.float32))
        self.values.assign(np.array([L, theta, tp, f], dtype=np.float32))

    def set_final(self) -> None:
        self.set_fixed(*self.final)

    # checkpointing (host reads: call between iterations, never inside a step)
    def state_dict(self) -> dict:
        return {"episodes": int(self.episodes.numpy()[0]), "enabled": self.enabled, "progress": self.progress(),
                "values": self.values.numpy().tolist()}

    def load_state_dict(self, state: dict) -> None:
        self.episodes.assign(np.array([state["episodes"]], dtype=np.int64))
        if self.enabled and self.by_games:
            self.launch()
        elif self.enabled:
            self.set_progress(state.get("progress", 0.0))

    def progress(self) -> float:
        if not self.enabled:
            return 1.0
        if self.by_games:
            return min(1.0, int(self.episodes.numpy()[0]) / self.num_episodes)
        return self._progress


class Game:
    """G games of n pursuers vs one evader, stepped together on one Warp device."""

    def __init__(self, cfg: dict, num_games: int, device: str | None = None, seed: int | None = None,
                 use_graph: bool = True):
        self.cfg = cfg
        self.device = resolve_device(device)
        self.dyn = get_domain(cfg["domain"])
        self.kernels = K.build(self.dyn)
        self.params = params_from_config(cfg, self.dyn)
        self.domain_params = self.dyn.make_params(cfg)  # the domain's own (its dynamics module's Params)
        G = int(num_games)
        n = cfg["game"]["num_pursuers"]
        if G < 1:
            raise ValueError(f"num_games must be >= 1, got {num_games}")
        if n + 1 > MAX_AGENTS:
            raise ValueError(f"game.num_pursuers={n}: at most {MAX_AGENTS - 1} pursuers are supported")
        self.num_games, self.num_pursuers, self.num_agents = G, n, n + 1
        self.horizon_steps = self.params.horizon_steps
        self.seed = int(cfg["seed"] if seed is None else seed)
        nob = cfg["obstacles"]["count"]
        self.obs_dim, _, self.critic_dim = K.obs_dims(n, nob, self.dyn.BOUNDED)
        d, A = self.device, n + 1

        def z(shape, dtype=float):
            return wp.zeros(shape, dtype=dtype, device=d)

        self.init_center = wp.array(initial_centres(cfg), dtype=wp.vec3, device=d)
        self.curriculum = Curriculum(cfg, d)
        # state
        self.rng = z(G, wp.uint32)
        self.pos, self.vel = z((G, A), wp.vec3), z((G, A), wp.vec3)
        self.ref_pos, self.ref_vel = z(G, wp.vec3), z(G, wp.vec3)
        self.obstacles = z((G, max(nob, 1)), wp.vec4)
        self.step_count = z(G, wp.int32)
        self.effort = z((G, A))
        self.forgone = z((G, A))  # the pursuers' forgone efficiency cost (terms.failure_charge); the evader's stays 0
        self.credit = z((G, A))  # the evader's |u| each pursuer has not yet matched (terms.fuel_credit); the evader's 0
        self.control, self.perturb = z((G, A), wp.vec3), z((G, A), wp.vec3)
        # inputs / outputs
        self.actions = z((G, A), wp.vec3)
        self.rew_p, self.rew_e = z(G * n), z(G)
        self.terms = z((G, A, K.NUM_TERMS))
        self.done, self.cause, self.hit = z(G, wp.int32), z(G, wp.int32), z(G, wp.int32)
        self.final_pos, self.final_vel = z((G, A), wp.vec3), z((G, A), wp.vec3)
        self.final_ref_pos = z(G, wp.vec3)
        self.stats = z(K.NUM_STATS, wp.float64)
        self.obs_p, self.obs_e = z((G * n, self.obs_dim)), z((G, self.obs_dim))
        self.critic_p, self.critic_e = z((G * n, self.critic_dim)), z((G, self.critic_dim))

        # zero-copy torch views (made once)
        tt = wp.to_torch
        self.t = type("TorchViews", (), {})()
        for name in ("actions", "rew_p", "rew_e", "terms", "done", "cause", "hit", "stats", "obs_p", "obs_e",
                     "critic_p", "critic_e", "step_count", "effort", "forgone", "credit", "pos", "vel", "final_pos",
                     "final_vel", "final_ref_pos", "ref_pos", "ref_vel", "obstacles", "control"):  # control: the applied (clipped) control
            setattr(self.t, name, tt(getattr(self, name)))
        self.t.curriculum = tt(self.curriculum.values)

        self.is_cuda = wp.get_device(d).is_cuda
        self.use_graph = use_graph and self.is_cuda
        self.graph = None
        self.stream = None
        if self.is_cuda:
            self.stream = shared_stream(d)
        self.reset(self.seed)

    # ------------------------------------------------------------------ stepping
    def _step_inputs(self):
        return [self.params, self.domain_params, self.init_center, self.curriculum.values, self.actions, self.rng, self.pos, self.vel,
                self.ref_pos, self.ref_vel, self.obstacles, self.step_count, self.effort, self.forgone, self.credit, self.control,
                self.perturb]

    def _step_outputs(self):
        return [self.rew_p, self.rew_e, self.terms, self.done, self.cause, self.hit, self.final_pos, self.final_vel,
                self.final_ref_pos, self.stats, self.curriculum.episodes]

    def _launch_step(self) -> None:
        self.curriculum.launch()
        wp.launch(self.kernels.step, self.num_games, inputs=self._step_inputs(), outputs=self._step_outputs(),
                  device=self.device)
        self.refresh_observations()

    def step(self) -> None:
        """Advance every game by one decision with the actions in ``t.actions`` (normalized, [G, A, 3])."""
        if not self.use_graph:
            self._launch_step()
            return
        if self.graph is None:
            for k in (self.kernels.step, K.curriculum_kernel):
                k.module.load(wp.get_device(self.device))
            with wp.ScopedCapture(device=self.device, stream=self.stream) as cap:
                self._launch_step()
            self.graph = cap.graph
        wp.capture_launch(self.graph, stream=self.stream)

    def reset(self, seed: int | None = None) -> None:
        """Start every game afresh: game g's first episode depends only on (seed, g)."""
        if seed is not None:
            self.seed = int(seed)
        inputs = [self.params, self.domain_params, self.seed, self.init_center, self.rng, self.pos, self.vel,
                  self.ref_pos, self.ref_vel, self.obstacles, self.step_count, self.effort, self.forgone,
                  self.credit, self.curriculum.values]
        wp.launch(self.kernels.reset, self.num_games, inputs=inputs, device=self.device)
        self.refresh_observations()
        self.done.zero_()
        self.cause.zero_()
        self.hit.zero_()

    GAME_STATE = ("rng", "pos", "vel", "ref_pos", "ref_vel", "obstacles", "step_count", "effort", "forgone", "credit")
    """The per-game buffers that a game's future depends on (with the actions): ``save_games`` copies them."""

    def save_games(self) -> dict:
        """A copy of every game's state (``GAME_STATE``), for ``restore_games``."""
        return {k: wp.to_torch(getattr(self, k)).clone() for k in self.GAME_STATE}

    def restore_games(self, saved: dict, games: torch.Tensor) -> None:
        """Put the games where ``games`` (bool [G], on the device) is true back to the state ``saved`` held (their
        generator included), mark them not ended, and rewrite the observations; the others are untouched. The
        engine's window statistics keep whatever those games' undone step counted."""
        for k in self.GAME_STATE:
            view = wp.to_torch(getattr(self, k))
            m = games.view(-1, *([1] * (view.dim() - 1)))
            view.copy_(torch.where(m, saved[k], view))
        keep = ~games
        self.t.done.mul_(keep.to(self.t.done.dtype))
        self.t.cause.mul_(keep.to(self.t.cause.dtype))
        self.refresh_observations()

    def refresh_observations(self) -> None:
        """Rewrite the observations from the current state (after a state was assigned from outside)."""
        inputs = [self.params, self.domain_params, self.curriculum.values, self.pos, self.vel, self.ref_pos, self.obstacles,
                  self.step_count, self.obs_p, self.obs_e, self.critic_p, self.critic_e]
        wp.launch(self.kernels.observe, (self.num_games, self.num_agents, self.critic_dim), inputs=inputs,
                  device=self.device)

    # ------------------------------------------------------------------ actions
    def set_actions(self, side: str, actions: torch.Tensor) -> None:
        """Write one side's normalized actions: pursuers [G*n, 3] (row g*n+i), evader [G, 3]."""
        G, n = self.num_games, self.num_pursuers
        rows = G * n if side == "pursuer" else G
        check_actions(actions, rows, self.t.actions.device, side)
        if side == "pursuer":
            self.t.actions[:, :n].copy_(actions.view(G, n, 3))
        else:
            self.t.actions[:, n].copy_(actions)

    # ------------------------------------------------------------------ statistics
    def read_stats(self, reset: bool = True, combine=None) -> dict[str, float]:
        """Host copy of the statistics accumulated since the last reset (one synchronization). ``combine`` maps a
        copy of the raw counters (a float64 torch tensor on the device) to the counters to summarize, e.g. their
        sum over the ranks of a process group (``pewarp.selfplay.distributed.all_reduce_sum``)."""
        if combine is None:
            s = self.stats.numpy().astype(np.float64)
        else:
            s = combine(wp.to_torch(self.stats).clone()).cpu().double().numpy()
        if reset:
            self.stats.zero_()
        return summarize_stats(s, self.cfg)


def shared_stream(device: str) -> "wp.Stream":
    """Warp's current stream of the device, made the current torch stream too.

    Warp's own device stream is not the legacy default stream, so it can be captured into a CUDA
    graph; making it torch's current stream keeps every torch op, every Warp launch and every Warp
    copy (``.numpy()``, ``assign``, ``zero_``) in one order, also with several games on one device.
    """
    ws = wp.get_stream(device)
    ts = wp.stream_to_torch(ws)
    if torch.cuda.current_stream(torch.device(device)).cuda_stream != ts.cuda_stream:
        torch.cuda.set_stream(ts)
    return ws


def summarize_stats(s: np.ndarray, cfg: dict) -> dict[str, float]:
    """Rates and means from the raw statistics counters (``pewarp.game.kernels`` ST_* slots)."""
    games = s[K.ST_GAMES]
    caps = s[K.CAPTURE]
    g = max(games, 1.0)
    out = {"games": games}
    for i, name in enumerate(K.CAUSES):
        if i:
            out[f"rate_{name}"] = s[i] / g
    out["success_rate"] = caps / g
    out["capture_time"] = s[K.ST_CAPTURE_TIME] / caps if caps else float("nan")
    out["dv_pursuers_captured"] = s[K.ST_DV_P_CAPTURED] / caps if caps else float("nan")
    out["dv_pursuers"] = s[K.ST_DV_P] / g
    out["dv_evader"] = s[K.ST_DV_E] / g
    out["game_length"] = s[K.ST_STEPS] / g
    out["final_distance"] = s[K.ST_FINAL_DIST] / g
    out["bad_actions"] = s[K.ST_BAD_ACTIONS]
    return out


def check_actions(actions, rows: int, device, side: str) -> None:
    """Clear errors for actions of the wrong type, shape, dtype or device."""
    if not isinstance(actions, torch.Tensor):
        raise TypeError(f"{side} actions must be a torch.Tensor, got {type(actions).__name__}")
    if tuple(actions.shape) != (rows, 3):
        raise ValueError(f"{side} actions must have shape ({rows}, 3), got {tuple(actions.shape)}")
    if actions.dtype != torch.float32:
        raise TypeError(f"{side} actions must be float32, got {actions.dtype}")
    if actions.device != device:
        raise ValueError(f"{side} actions are on {actions.device}, the game is on {device}")
