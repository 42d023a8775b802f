"""Evaluation of trained (or reference) policies: the paper's Section 4 tables and figures.

One evaluation plays ``eval.num_games`` fixed-seed scenarios (``Game(cfg, N, device, eval.seed)``,
the final cone via ``curriculum.set_final()``) in one batch, deterministic actions on both sides,
and plays **each game once**: it steps until every game has ended once (at most ``horizon_steps``
decisions, since all games start together and t_f ends any game) and keeps per game the *first*
end only. The engine resets a finished game in place at the step where ``done`` becomes 1 (its
``effort`` and ``step_count`` are zeroed there, ``pos``/``vel`` hold the new game), so per game:

* ``cause`` is read from ``game.t.cause`` at that step; ``steps`` is the number of decisions played
  (the loop counter, = the kernel's step count before the reset); capture time = steps * T_d;
* control effort is accumulated here from the engine's own applied control, ``Game.control``
  (sanitized, scaled and norm-clipped in the kernel, written before the reset and untouched by it),
  masked to games not yet ended, as delta-v in m/s by the same definition as the kernel's ``effort``
  and the logged ``Game/dv_*`` statistics (``pewarp.game.spec.delta_v_mps_per_control``): orbit
  sum |dv|, drone sum |a| T_d;
* the final state of a game is ``final_pos``/``final_vel`` at that step; trajectories (``record``)
  take ``pos`` before the end and ``final_pos`` at the end.

Results: success rate with a 95 % Wilson interval, mean capture time and pursuers' delta-v over
captured games, and the rates of every end cause (collision, keep-in, time-out, crashes).

Policies are callables ``obs TensorDict -> [rows, 3]`` normalized actions (``pewarp.opponents`` or a
frozen actor from a checkpoint, ``load_policy``). A policy spec (CLI) is a run directory or a
``.pt`` checkpoint, or ``ref:NAME`` for a reference opponent.
"""

from __future__ import annotations

import copy
import math
import os
from dataclasses import dataclass, field
from typing import Callable

import numpy as np
import torch

from pewarp.checkpoint import actor_from_checkpoint, load_actor_state, load_checkpoint  # noqa: F401  (re-exported)
from pewarp.config import config_hash, load_task, resolve
from pewarp.engine import Game, resolve_device
from pewarp import mismatch as M
from pewarp.game import kernels as K
from pewarp.rl.vecenv import observation_view

Z95 = 1.959963984540054


# ----------------------------------------------------------------------------- statistics


def wilson_interval(successes: int, n: int, z: float = Z95) -> tuple[float, float]:
    """Wilson score interval of a binomial proportion (95 % by default); (nan, nan) for n = 0."""
    if n <= 0:
        return float("nan"), float("nan")
    p = successes / n
    z2 = z * z
    denom = 1.0 + z2 / n
    centre = (p + z2 / (2 * n)) / denom
    half = z / denom * math.sqrt(p * (1 - p) / n + z2 / (4 * n * n))
    return max(0.0, centre - half), min(1.0, centre + half)


# ----------------------------------------------------------------------------- policies


@dataclass
class PolicySpec:
    """A policy with a label and provenance (for tables)."""

    label: str
    fn: Callable
    source: str  # run dir / checkpoint path, or ref:NAME
    config_hash: str | None = None
    task: str | None = None
    ablation: str | None = None
    obs_dim: int | None = None
    domain: str | None = None
    rule_changes: tuple[str, ...] = ()  # "game.KEY: trained V0, played V1" where the evaluation's game rules differ


def rule_changes(trained: dict, played: dict) -> tuple[str, ...]:
    """The ``game`` settings of config ``played`` that differ from those a run was ``trained`` on: a policy that
    meets other rules (a safety filter it relied on, another safety distance) plays another game."""
    a, b = trained.get("game", {}), played.get("game", {})
    return tuple(f"game.{k}: trained {a.get(k)!r}, played {b.get(k)!r}" for k in sorted(set(a) | set(b))
                 if a.get(k) != b.get(k))


load_checkpoint_file = load_checkpoint
"""A checkpoint file or run directory, loaded safely (``pewarp.checkpoint.load_checkpoint``)."""


def policy_fn(actor: torch.nn.Module, stochastic: bool = False) -> Callable:
    """The actor's mean action, or (``stochastic``) an action sampled from its Gaussian as in training."""

    def act(obs):
        return actor(obs, stochastic_output=stochastic)

    return act


def load_policy(spec: str, side: str, cfg: dict | None = None, device: str = "cpu", label: str | None = None,
                stochastic: bool = False) -> PolicySpec:
    """A policy from a spec: ``ref:NAME`` (needs ``cfg``) or a run directory / checkpoint file (its mean
    action, or with ``stochastic`` actions sampled as in training; ``evaluate`` seeds torch's sampling)."""
    from pewarp import opponents

    if spec.startswith("ref:"):
        if cfg is None:
            raise ValueError(f"{spec}: a reference policy needs the evaluation config")
        return PolicySpec(label or spec[4:].replace(" ", ""), opponents.reference_from_spec(spec, side, cfg), spec)
    ckpt = load_checkpoint_file(spec)
    actor = actor_from_checkpoint(ckpt, side, device)
    base = os.path.basename(os.path.normpath(spec if os.path.isdir(spec) else os.path.dirname(spec)))
    if not os.path.isdir(spec) and os.path.basename(spec) != "checkpoint.pt":
        base = f"{base}/{os.path.basename(spec)}"
    meta = ckpt["cfg"].get("_meta", {})
    changes = rule_changes(ckpt["cfg"], cfg) if cfg is not None else ()
    return PolicySpec(label or base, policy_fn(actor, stochastic), spec, ckpt.get("config_hash"), ckpt.get("task"),
                      meta.get("ablation"), ckpt.get("obs_dim"), ckpt.get("domain"), changes)


def eval_config(base: dict, overrides=()) -> dict:
    """A resolved config with ``--set`` overrides applied (``base``: a resolved task or a checkpoint's cfg)."""
    raw = {k: copy.deepcopy(v) for k, v in base.items() if not k.startswith("_")}
    meta = base.get("_meta", {})
    cfg = resolve(raw, meta.get("source", base.get("task", "config")), list(overrides))
    cfg["_meta"]["ablation"] = meta.get("ablation")
    cfg["_meta"]["overrides"] = list(meta.get("overrides", [])) + list(overrides)
    return cfg


def match_config(task: str | None, preset: str | None, overrides, specs) -> dict:
    """The evaluation config of a match-up (``eval_config`` with the ``--set`` ``overrides``) of
    ``--task`` (with ``--preset``) or, without one, of the first run or checkpoint among the policy ``specs``
    (``ref:NAME`` specs are references and carry no task)."""
    runs = [s for s in specs if not s.startswith("ref:")]
    if task:
        base = load_task(task, preset=preset)
    elif runs:
        base = load_checkpoint_file(runs[0])["cfg"]
    else:
        raise ValueError("only reference policies: give --task")
    return eval_config(base, overrides)


# ----------------------------------------------------------------------------- one evaluation


@dataclass
class EvalResult:
    """Per-game first-end records and their summary."""

    cfg: dict
    cause: np.ndarray  # [G] int, K.CAUSES index of the first end
    steps: np.ndarray  # [G] decisions played
    time: np.ndarray  # [G] s
    dv_p: np.ndarray  # [G] pursuer team delta-v [m/s]
    dv_e: np.ndarray  # [G] evader delta-v [m/s]
    final_dist: np.ndarray  # [G] best pursuer's final distance [kernel units]
    hit: np.ndarray | None = None  # [G] int, 1 where a pursuer hit the evader (the kernel's flag: both at fault)
    summary: dict = field(default_factory=dict)
    traj_pos: np.ndarray | None = None  # [T+1, G, A, 3] kernel units (nan after the end)
    traj_vel: np.ndarray | None = None
    obstacles: np.ndarray | None = None  # [G, K, 4] each game's spheres (centre, radius; kernel units) when recorded
    engine_stats: dict = field(default_factory=dict)  # game.read_stats() at the end (includes later episodes)
    mismatch: dict | None = None  # evaluate(mismatch=True): pewarp.mismatch.MismatchMeter.result()

    @property
    def num_games(self) -> int:
        return int(self.cause.shape[0])


def summarize(cause: np.ndarray, time: np.ndarray, dv_p: np.ndarray, dv_e: np.ndarray, steps: np.ndarray,
              final_dist: np.ndarray) -> dict:
    n = int(cause.shape[0])
    cap = cause == K.CAPTURE
    k = int(cap.sum())
    lo, hi = wilson_interval(k, n)
    out = {"games": n, "captures": k, "success_rate": k / n if n else float("nan"), "ci_low": lo, "ci_high": hi,
           "capture_time": float(time[cap].mean()) if k else float("nan"),
           "dv_pursuers": float(dv_p[cap].mean()) if k else float("nan"),
           "dv_pursuers_all": float(dv_p.mean()) if n else float("nan"),
           "dv_evader": float(dv_e.mean()) if n else float("nan"),
           "game_length": float(steps.mean()) if n else float("nan"),
           "final_distance": float(final_dist.mean()) if n else float("nan"),
           "unfinished": int((cause == K.NONE).sum())}
    for i, name in enumerate(K.CAUSES):
        if i:
            out[f"rate_{name}"] = float((cause == i).sum() / n) if n else float("nan")
    return out


def check_fits(cfg: dict, spec) -> None:
    """ValueError where a ``PolicySpec`` was trained in another domain or observes another layout than ``cfg``'s."""
    if isinstance(spec, PolicySpec) and spec.domain is not None and spec.domain != cfg["domain"]:
        raise ValueError(f"{spec.source}: a policy of the {spec.domain} task '{spec.task}', the evaluation task "
                         f"{cfg['task']} is a {cfg['domain']} game")
    if isinstance(spec, PolicySpec) and spec.obs_dim is not None:
        want = K.obs_dims_of(cfg)[0]
        if spec.obs_dim != want:
            raise ValueError(f"{spec.source}: policy {spec.label} of task '{spec.task}' observes {spec.obs_dim} "
                             f"values, the evaluation task {cfg['task']} has {want} (another team size or "
                             f"obstacles?)")


class KeptTorchRNG:
    """Context manager: torch's global RNG is the caller's again on exit, whatever the block drew or seeded.

    Kept are the CPU generator and, where CUDA is in use (initialized) or asked for (``device`` None or
    ``cuda...``), every CUDA device's generator. ``seed(s)`` seeds exactly the generators kept, as
    ``torch.manual_seed(s)`` seeds them (a CPU-only block leaves CUDA's lazy seeding alone)."""

    def __init__(self, device: str | None):
        self.cuda = torch.cuda.is_available() and (torch.cuda.is_initialized() or device is None
                                                   or str(device).startswith("cuda"))

    def __enter__(self) -> "KeptTorchRNG":
        self.cpu_state = torch.random.get_rng_state()
        self.cuda_states = torch.cuda.get_rng_state_all() if self.cuda else None
        return self

    def seed(self, seed: int) -> None:
        torch.random.default_generator.manual_seed(int(seed))
        if self.cuda:
            torch.cuda.manual_seed_all(int(seed))

    def __exit__(self, *exc) -> bool:
        torch.random.set_rng_state(self.cpu_state)
        if self.cuda_states is not None:
            torch.cuda.set_rng_state_all(self.cuda_states)
        return False


def evaluate(cfg: dict, pursuer, evader, num_games: int | None = None, seed: int | None = None,
             device: str | None = "cpu", record: bool = False, setup: Callable[[Game], None] | None = None,
             mismatch: bool = False, max_steps: int | None = None) -> EvalResult:
    """Play ``num_games`` (default ``eval.num_games``) scenarios of seed ``eval.seed`` once each.

    ``pursuer``/``evader``: callables or ``PolicySpec``. ``setup(game)`` runs after the reset and
    ``set_final`` and may assign ``game.t.pos``/``vel``/``ref_pos`` (scripted tests); the observations
    are then rewritten from the assigned state. ``mismatch``: also measure the model mismatch of the
    prediction at every decision (``pewarp.mismatch``; ``res.mismatch``, summary keys ``mismatch_mean_m`` and
    ``mismatch_p95_m``). ``max_steps``: stop after that many decisions (unended games stay ``none``).

    Sampled (stochastic) actions draw from torch's global RNG seeded with the scenario seed, so they repeat
    for the same seed; the caller's RNG state is given back afterwards (``KeptTorchRNG``), so that an
    evaluation inside a training callback leaves the training's random stream as it was.
    """
    with KeptTorchRNG(device) as rng:
        return _evaluate(cfg, pursuer, evader, num_games, seed, device, record, setup, mismatch, max_steps, rng)


def _evaluate(cfg: dict, pursuer, evader, num_games, seed, device, record, setup, mismatch, max_steps,
              rng: KeptTorchRNG) -> EvalResult:
    """``evaluate`` on the torch RNG that ``rng`` keeps."""
    fp = pursuer.fn if isinstance(pursuer, PolicySpec) else pursuer
    fe = evader.fn if isinstance(evader, PolicySpec) else evader
    for fn in (fp, fe):  # a stateful reference (ref:flee) forgets the games of an earlier evaluation
        if callable(getattr(fn, "reset", None)):
            fn.reset()
    for spec in (pursuer, evader):
        check_fits(cfg, spec)
    G = int(num_games or cfg["eval"]["num_games"])
    seed = int(cfg["eval"]["seed"] if seed is None else seed)
    device = resolve_device(device)
    game = Game(cfg, G, device, seed)
    game.curriculum.set_final()
    game.reset(seed)  # the first observations carry the final cone
    if setup is not None:
        setup(game)
        game.refresh_observations()
    control = game.t.control  # [G, A, 3] applied (clipped) control of the last step
    n, H = game.num_pursuers, game.horizon_steps
    if max_steps is not None:
        H = min(H, int(max_steps))
    meter = None
    if mismatch:

        meter = M.MismatchMeter(game, seed)
    dvf = game.params.u_to_dv_mps  # delta-v [m/s] per unit of |control|, as the kernel's effort
    tdev = game.t.obs_p.device
    ended = torch.zeros(G, dtype=torch.bool, device=tdev)
    cause = torch.zeros(G, dtype=torch.int32, device=tdev)
    steps = torch.zeros(G, dtype=torch.int32, device=tdev)
    dv_p = torch.zeros(G, dtype=torch.float64, device=tdev)
    dv_e = torch.zeros(G, dtype=torch.float64, device=tdev)
    fdist = torch.zeros(G, dtype=torch.float64, device=tdev)
    hit = torch.zeros(G, dtype=torch.int32, device=tdev)
    traj_p, traj_v = [], []
    rng.seed(seed)  # sampled (stochastic) policy actions repeat for the same seed
    if record:
        traj_p.append(game.t.pos.clone())
        traj_v.append(game.t.vel.clone())
        spheres = game.t.obstacles.clone() if cfg["obstacles"]["count"] > 0 else None  # (a game's, at its start)
    with torch.inference_mode():
        for k in range(H):
            a_p = fp(observation_view(game, "pursuer")).float()
            a_e = fe(observation_view(game, "evader")).float()
            game.set_actions("pursuer", a_p.contiguous())
            game.set_actions("evader", a_e.contiguous())
            game.step()
            active = ~ended
            m = control.norm(dim=-1).double() * dvf  # [G, A]
            dv_p += torch.where(active, m[:, :n].sum(1), torch.zeros_like(dv_p))
            dv_e += torch.where(active, m[:, n], torch.zeros_like(dv_e))
            first = active & (game.t.done != 0)
            cause = torch.where(first, game.t.cause, cause)
            hit = torch.where(first, game.t.hit, hit)
            steps = torch.where(first, torch.full_like(steps, k + 1), steps)
            fpos = game.t.final_pos
            d = (fpos[:, :n] - fpos[:, n:n + 1]).norm(dim=-1).min(dim=1).values.double()
            fdist = torch.where(first, d, fdist)
            if meter is not None:
                meter.update(active, first)
            if record:
                nan = torch.full_like(game.t.pos, float("nan"))
                here = torch.where(first[:, None, None], game.t.final_pos, game.t.pos)
                traj_p.append(torch.where(active[:, None, None], here, nan))
                herev = torch.where(first[:, None, None], game.t.final_vel, game.t.vel)
                traj_v.append(torch.where(active[:, None, None], herev, nan))
            ended |= first
            if bool(ended.all()):
                break
    c = cause.cpu().numpy().astype(np.int64)
    st = steps.cpu().numpy().astype(np.int64)
    t = st * game.params.decision_dt
    res = EvalResult(cfg, c, st, t, dv_p.cpu().numpy(), dv_e.cpu().numpy(), fdist.cpu().numpy(),
                     hit=hit.cpu().numpy().astype(np.int64))
    res.summary = summarize(res.cause, res.time, res.dv_p, res.dv_e, res.steps, res.final_dist)
    res.summary["config_hash"] = config_hash(cfg)
    res.engine_stats = game.read_stats(reset=False)
    if meter is not None:
        res.mismatch = meter.result()
        res.summary["mismatch_mean_m"] = res.mismatch["mean_m"]
        res.summary["mismatch_p95_m"] = res.mismatch["p95_m"]
    if record:
        res.traj_pos = torch.stack(traj_p).cpu().numpy()
        res.traj_vel = torch.stack(traj_v).cpu().numpy()
        res.obstacles = None if spheres is None else spheres.cpu().numpy()
    return res


# ----------------------------------------------------------------------------- tables


def evaluate_many(jobs: list[tuple]) -> list[dict]:
    """The summaries of several evaluations, in the order of ``jobs``: each job is ``(cfg, pursuer, evader, kw)``,
    ``evaluate(cfg, pursuer, evader, **kw).summary``.

    Under torchrun (``pewarp.selfplay.distributed``) the jobs are split over the ranks (rank r plays jobs r, r + K,
    ...) and every rank gets every summary back; each job is a whole evaluation played on one rank, the same games
    as in one process, so the summaries are those of a one-process evaluation of the same jobs. Alone (one rank)
    every job runs here, in order. Every rank must call it with the same jobs."""
    from pewarp.selfplay import distributed as D

    mine = {i: evaluate(jobs[i][0], jobs[i][1], jobs[i][2], **jobs[i][3]).summary for i in D.my_share(len(jobs))}
    done: dict = {}
    for part in D.all_gather_objects(mine):
        done.update(part)
    return [done[i] for i in range(len(jobs))]


def cross_play(cfg: dict, pursuers: list, evaders: list, **kw) -> list[list[dict]]:
    """Summaries [i][j] of pursuer i against evader j, all on the same scenarios (Tables 6, 11, 12); split over the
    ranks under torchrun (``evaluate_many``)."""
    flat = evaluate_many([(cfg, p, e, kw) for p in pursuers for e in evaders])
    return [flat[i * len(evaders):(i + 1) * len(evaders)] for i in range(len(pursuers))]


def perturbed(cfg: dict, pursuers: list, evader, sigma: float = 0.05, **kw) -> list[dict]:
    """Table 8: each pursuer against ``evader``, nominal and with game.perturbation=sigma (split over the ranks under
    torchrun, ``evaluate_many``)."""
    cfg_p = eval_config(cfg, [f"game.perturbation={sigma}"])
    flat = evaluate_many([(c, p, evader, kw) for p in pursuers for c in (cfg, cfg_p)])
    rows = []
    for k in range(len(pursuers)):
        nom, per = flat[2 * k], flat[2 * k + 1]
        change = (per["success_rate"] - nom["success_rate"]) / nom["success_rate"] if nom["success_rate"] > 0 else float("nan")
        rows.append({"nominal": nom, "perturbed": per, "relative_change": change, "config_hash_perturbed": config_hash(cfg_p)})
    return rows


def mismatch_scaling(cfg: dict, scales=(0.25, 0.5, 1.0, 2.0, 4.0), num_games: int = 200, seed: int | None = None,
                  device: str = "cpu") -> list[dict]:
    """The mismatch at the first decision of ``num_games`` scenarios with every position and velocity (the
    reference point's too) multiplied by s: both sides hold still (``ref:idle``), so the sample is the model error
    of the task's own initial states, scaled. Rows: scale, mean offset of the evader from the reference point [km or
    m], mean and 95th percentile of the mismatch [m], the mean over s^2 and the log-log slope from the previous row
    (2 for quadratic growth)."""
    from pewarp.opponents import idle

    rows = []
    for s in scales:
        def setup(game, s=s):
            for name in ("pos", "vel", "ref_pos", "ref_vel"):
                getattr(game.t, name).mul_(s)

        res = evaluate(cfg, idle(cfg), idle(cfg), num_games=num_games, seed=seed, device=device, setup=setup,
                         mismatch=True, max_steps=1)
        first = res.mismatch["samples"][:1]
        summ = M.summarize(first)
        rows.append({"scale": float(s), "offset": float(np.nanmean(res.mismatch["offsets"][0])),
                     "mean_m": summ["mean_m"], "p95_m": summ["p95_m"], "per_s2": summ["mean_m"] / s ** 2})
    for a, b in zip(rows, rows[1:]):
        b["slope"] = math.log(b["mean_m"] / a["mean_m"]) / math.log(b["offset"] / a["offset"])
    return rows
