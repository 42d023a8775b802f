"""Ratings over a league: every pursuer against every evader in one batched evaluation, rated with openskill.

A league is a list of pursuer players and a list of evader players: run directories (the run's final
pursuers and evader), phase snapshots of a run (``RUN/phase_003.pt``) and reference opponents
(``ref:NAME``, scripted, and ``ref:NAME*K``: the reference with its actions multiplied by K in (0, 1],
a deliberately weakened one). ``play`` runs all P x E pairings as one ``pewarp.evaluate.evaluate``
of P E G games: block b = i E + j (pursuer i, evader j) is games b G .. b G + G - 1, and every block
starts from the same G fixed-seed scenarios (the state and the per-game generator of block 0 are
copied into every block), so a pairing's games are exactly those ``evaluate(cfg, p_i, e_j)`` plays.
Each policy acts once per decision on all its rows.

Outcome of one game (``outcomes``): the side at fault loses (DESIGN.md, the fault rule); so the
pursuers win a capture and an end by the evader's fault (keep-in, evader crash), the evader wins a
time-out and an end by the pursuers' fault (pursuers colliding with each other, pursuer crash). A
pursuer within d_safe_pe of the evader is both sides' fault: a draw (a tie for the ratings, a win
for neither side's win rate); the kernel tells it from the pursuers' own collision (``EvalResult.hit``).
The rule is ``pewarp.game.outcome``'s. A game still on (only with ``max_steps``) is not rated.

Ratings (``fit``): openskill's Plackett-Luce model (Weng and Lin 2011) with its defaults stated
explicitly, ``MODEL``: mu 25, sigma 25/3, beta 25/6, tau 25/300 (the dynamics noise added before
every update), kappa 1e-4; each game is a match of two one-player teams, ranked by the outcome.
Games are fed in a fixed-seed order that interleaves the pairings (game g of every pairing, in a
shuffled order, then game g + 1), so that no pairing's games all come last. The table ranks by the
ordinal mu - 3 sigma. Scripted references are fixed anchors: they are first rated among themselves
(the references' games only, from the prior), then frozen at those ratings while the learned
players are rated from the prior against them and each other, so that a snapshot's rating measures
it against a fixed yardstick, comparable between leagues with the same references, task and scenarios.
"""

from __future__ import annotations

import glob
import math
import os
import re
from dataclasses import dataclass, field

import numpy as np
import torch

from pewarp import evaluate as E
from pewarp import opponents
from pewarp.engine import resolve_device
from pewarp.evaluate import PolicySpec
from pewarp.game.outcome import DRAW, EVADER, PURSUER, UNRATED, outcomes, side_win_rate
from pewarp.mismatch import summarize as mm_summary
from pewarp.opponents import REFERENCE, reference_spec

MODEL = {"mu": 25.0, "sigma": 25.0 / 3.0, "beta": 25.0 / 6.0, "tau": 25.0 / 300.0, "kappa": 1e-4}
"""openskill PlackettLuce parameters (the library's defaults, stated)."""



# ----------------------------------------------------------------------------- players


@dataclass
class Player:
    """One side of one policy in the league."""

    name: str  # unique label (tables, ratings)
    side: str
    policy: object  # pewarp.evaluate.PolicySpec
    anchor: bool  # a scripted reference (fixed anchor)
    source: str  # the spec it came from
    run: str | None = None  # run directory of a learned player
    phase: int | None = None  # phase snapshot index (None: the run's checkpoint.pt)
    actor: torch.nn.Module | None = None  # a learned player's frozen actor


_PHASE = re.compile(r"phase_(\d+)\.pt$")


def reference_player(text: str, side: str, cfg: dict, label: str | None = None) -> Player:
    """A scripted reference of the league (``pewarp.opponents.reference_spec``: ``ref:NAME``, with parameters, scaled)."""
    fn = opponents.reference_from_spec(text, side, cfg)
    lab = label or text.replace(" ", "")
    return Player(lab, side, PolicySpec(lab, fn, text), True, text)


def reference_sides(name: str) -> tuple[str, ...]:
    if name not in REFERENCE:
        raise ValueError(f"unknown reference policy '{name}': valid are {', '.join(REFERENCE)}")
    side = REFERENCE[name][0]
    return (side,) if side else ("pursuer", "evader")


def run_label(path: str) -> tuple[str, str | None, int | None]:
    """(label, run directory, phase) of a run directory or a checkpoint file."""
    p = os.path.normpath(path)
    if os.path.isdir(p):
        return os.path.basename(p), p, None
    run = os.path.dirname(p) or "."
    m = _PHASE.search(os.path.basename(p))
    base = os.path.basename(os.path.normpath(run))
    if m:
        return f"{base}/phase_{m.group(1)}", run, int(m.group(1))
    if os.path.basename(p) == "checkpoint.pt":
        return base, run, None
    return f"{base}/{os.path.basename(p)}", run, None


def expand(specs: list[str]) -> list[str]:
    """Specs with ``RUN/phase_*`` style glob patterns expanded (sorted); a pattern matching nothing is an error."""
    out = []
    for s in specs:
        label, body = split_label(s)
        if not body.startswith("ref:") and any(c in body for c in "*?[") and not os.path.exists(body):
            hits = sorted(glob.glob(body))
            if not hits:
                raise ValueError(f"{body}: no file matches this pattern")
            out += hits
        else:
            out.append(s)
    return out


def split_label(text: str) -> tuple[str | None, str]:
    """LABEL=SPEC (a ref: spec or an existing path is never split)."""
    if "=" in text and not text.startswith("ref:") and not os.path.exists(text):
        label, spec = text.split("=", 1)
        return label, spec
    return None, text


def parse(specs: list[str], cfg: dict, device: str = "cpu") -> tuple[list[Player], list[Player]]:
    """Pursuer and evader players of league specs (``SPEC`` or ``SPEC@pursuer`` / ``SPEC@evader`` for one side)."""
    pursuers: list[Player] = []
    evaders: list[Player] = []
    seen: set = set()
    for text in expand(list(specs)):
        label, body = split_label(text)
        only = None
        if "@" in body:
            body, only = body.rsplit("@", 1)
            if only not in ("pursuer", "evader"):
                raise ValueError(f"{text}: the side after @ must be pursuer or evader, got '{only}'")
        if body.startswith("ref:"):
            name = reference_spec(body)[0]
            sides = reference_sides(name)
            if only is not None:
                if only not in sides:
                    raise ValueError(f"{text}: reference policy '{name}' plays the {sides[0]}, not the {only}")
                sides = (only,)
            players = [reference_player(body, s, cfg, label) for s in sides]
        else:
            ckpt = E.load_checkpoint_file(body)
            lab, run, phase = run_label(body)
            lab = label or lab
            players = []
            for s in (only,) if only else ("pursuer", "evader"):
                actor = E.actor_from_checkpoint(ckpt, s, device)
                meta = ckpt["cfg"].get("_meta", {})
                spec = E.PolicySpec(lab, E.policy_fn(actor), body, ckpt.get("config_hash"), ckpt.get("task"),
                                    meta.get("ablation"), ckpt.get("obs_dim"), ckpt.get("domain"))
                E.check_fits(cfg, spec)
                players.append(Player(lab, s, spec, False, body, run, phase, actor))
        for p in players:
            key = (p.name, p.side)
            if key in seen:
                raise ValueError(f"{text}: the {p.side} '{p.name}' is in the league twice (label one of them: LABEL=SPEC)")
            seen.add(key)
            (pursuers if p.side == "pursuer" else evaders).append(p)
    if not pursuers or not evaders:
        raise ValueError("a league needs at least one pursuer and one evader (ref:idle plays both)")
    return pursuers, evaders


# ----------------------------------------------------------------------------- the batched evaluation


@dataclass
class LeagueResult:
    cfg: dict
    pursuers: list[Player]
    evaders: list[Player]
    num_games: int  # G per pairing
    cause: np.ndarray  # [P, E, G]
    summaries: list[list[dict]]  # [P][E] pewarp.evaluate.summarize of each pairing (+ mismatch)
    hit: np.ndarray | None = None  # [P, E, G] a pursuer hit the evader (the kernel's flag): a draw
    wall_s: float = 0.0
    ratings: dict = field(default_factory=dict)  # fit()
    mismatch: dict | None = None  # pewarp.mismatch.summarize over every game of the league

    def outcomes(self) -> np.ndarray:
        """[P, E, G] ``outcomes`` (draws only where ``hit`` is known)."""
        return outcomes(self.cause, self.hit)


def _replicate(blocks: int, G: int):
    """A ``setup`` for evaluate that copies the first G games' state into each of ``blocks`` blocks."""

    def setup(game):
        for name in game.GAME_STATE:
            arr = getattr(game, name)
            a = arr.numpy()
            first = a[:G].copy()
            arr.assign(np.concatenate([first] * blocks, axis=0))

    return setup


def _combined(players: list[Player], rows_of) -> object:
    """One callable over the whole batch: each player's policy on its rows (``rows_of(k)``: a slice or an index)."""
    fns = [p.policy.fn for p in players]

    def act(obs):
        o = obs["policy"]
        out = torch.empty(o.shape[0], 3, dtype=torch.float32, device=o.device)
        for k, fn in enumerate(fns):
            r = rows_of(k)
            out[r] = fn(obs[r]).float()
        return out

    def reset():
        for fn in fns:
            if callable(getattr(fn, "reset", None)):
                fn.reset()

    act.reset = reset
    return act


def play(cfg: dict, pursuers: list[Player], evaders: list[Player], num_games: int | None = None,
         seed: int | None = None, device: str = "cpu", mismatch: bool = True) -> LeagueResult:
    """Every pursuer against every evader on the same G scenarios, in one batched evaluation."""
    import time

    P, Ev = len(pursuers), len(evaders)
    G = int(num_games or cfg["eval"]["num_games"])
    n = cfg["game"]["num_pursuers"]
    for p in pursuers + evaders:
        E.check_fits(cfg, p.policy)
    dev = torch.device(resolve_device(device))
    per_p = Ev * G * n  # pursuer rows of one pursuer player: its E blocks, contiguous
    ev_idx = [torch.tensor([(i * Ev + j) * G + g for i in range(P) for g in range(G)], device=dev)
              for j in range(Ev)]
    fp = _combined(pursuers, lambda k: slice(k * per_p, (k + 1) * per_p))
    fe = _combined(evaders, lambda k: ev_idx[k])
    t0 = time.perf_counter()
    res = E.evaluate(cfg, fp, fe, num_games=P * Ev * G, seed=seed, device=device, setup=_replicate(P * Ev, G),
                     mismatch=mismatch)
    wall = time.perf_counter() - t0
    cause = res.cause.reshape(P, Ev, G)
    summaries = []
    for i in range(P):
        row = []
        for j in range(Ev):
            b = slice((i * Ev + j) * G, (i * Ev + j + 1) * G)
            s = E.summarize(res.cause[b], res.time[b], res.dv_p[b], res.dv_e[b], res.steps[b], res.final_dist[b])
            o = outcomes(res.cause[b], res.hit[b])
            s["pursuer_win_rate"] = side_win_rate(o, "pursuer")
            s["evader_win_rate"] = side_win_rate(o, "evader")
            s["draw_rate"] = float((o == DRAW).mean())
            if res.mismatch is not None:
                mm = mm_summary(res.mismatch["samples"][:, b])
                s["mismatch_mean_m"], s["mismatch_p95_m"] = mm["mean_m"], mm["p95_m"]
            row.append(s)
        summaries.append(row)
    out = LeagueResult(cfg, pursuers, evaders, G, cause, summaries, hit=res.hit.reshape(P, Ev, G), wall_s=wall)
    if res.mismatch is not None:
        out.mismatch = {k: v for k, v in res.mismatch.items() if k not in ("samples", "offsets", "per_game")}
    return out


# ----------------------------------------------------------------------------- ratings


def model(params: dict | None = None):
    try:
        from openskill.models import PlackettLuce
    except ImportError as e:
        raise ValueError("ratings need openskill: pip install -e '.[league]' (it is in the test extra too)") from e

    return PlackettLuce(**(params or MODEL))


def _feed(mdl, ratings: dict, pairs: list[tuple], outcomes: np.ndarray, frozen: set, rng: np.random.Generator):
    """Rate the games of ``pairs`` [(pursuer key, evader key, [G] outcomes)] interleaved; ``frozen`` keys keep their
    rating."""
    G = outcomes.shape[-1] if len(pairs) else 0
    for g in range(G):
        for k in rng.permutation(len(pairs)):
            a, b, out = pairs[k]
            o = out[g]
            if o == UNRATED:
                continue
            ra, rb = ratings[a], ratings[b]
            ranks = {PURSUER: [0, 1], EVADER: [1, 0], DRAW: [0, 0]}[int(o)]
            [[na], [nb]] = mdl.rate([[ra], [rb]], ranks=ranks)
            if a not in frozen:
                ratings[a] = na
            if b not in frozen:
                ratings[b] = nb


def fit(result: LeagueResult, seed: int = 0, params: dict | None = None) -> dict:
    """openskill ratings of every player (the module doc): {(name, side): {"mu", "sigma", "ordinal", "anchor",
    "games", "win_rate"}}; also stored in ``result.ratings``."""
    mdl = model(params)
    out_all = result.outcomes()
    P, Ev = len(result.pursuers), len(result.evaders)
    keys_p = [(p.name, "pursuer") for p in result.pursuers]
    keys_e = [(e.name, "evader") for e in result.evaders]
    anchors = {k for k, p in zip(keys_p, result.pursuers) if p.anchor} | {k for k, e in zip(keys_e, result.evaders)
                                                                          if e.anchor}
    ratings = {k: mdl.rating(name=f"{k[0]}:{k[1]}") for k in keys_p + keys_e}
    rng = np.random.default_rng(seed)
    pairs_ref = [(keys_p[i], keys_e[j], out_all[i, j]) for i in range(P) for j in range(Ev)
                 if keys_p[i] in anchors and keys_e[j] in anchors]
    if pairs_ref:  # stage 1: the references among themselves, from the prior
        _feed(mdl, ratings, pairs_ref, out_all, set(), rng)
    rest = [(keys_p[i], keys_e[j], out_all[i, j]) for i in range(P) for j in range(Ev)
            if not (keys_p[i] in anchors and keys_e[j] in anchors)]
    if rest:  # stage 2: the learned players against the frozen references and each other
        _feed(mdl, ratings, rest, out_all, anchors if pairs_ref else set(), rng)
    table = {}
    for idx, k in enumerate(keys_p):
        o = out_all[idx]
        rated = o != UNRATED
        table[k] = {"games": int(rated.sum()), "win_rate": side_win_rate(o, "pursuer")}
    for idx, k in enumerate(keys_e):
        o = out_all[:, idx]
        rated = o != UNRATED
        table[k] = {"games": int(rated.sum()), "win_rate": side_win_rate(o, "evader")}
    for k in table:
        r = ratings[k]
        table[k].update({"mu": float(r.mu), "sigma": float(r.sigma), "ordinal": float(r.mu - 3.0 * r.sigma),
                         "anchor": k in anchors})
    result.ratings = table
    return table


def predicted_win(ratings: dict, pursuer: tuple, evader: tuple, params: dict | None = None) -> float:
    """The model's probability that ``pursuer`` beats ``evader`` (keys of ``fit``)."""
    mdl = model(params)
    a = mdl.create_rating([ratings[pursuer]["mu"], ratings[pursuer]["sigma"]])
    b = mdl.create_rating([ratings[evader]["mu"], ratings[evader]["sigma"]])
    return float(mdl.predict_win([[a], [b]])[0])


# ----------------------------------------------------------------------------- snapshots over training


def trained_sides(players_by_phase: dict[int, dict[str, Player]]) -> dict[int, str]:
    """The side each phase trained, read from the snapshots themselves: the side whose actor weights differ from the
    previous snapshot's ("both" in simultaneous mode); the first snapshot has no label."""
    out = {}
    phases = sorted(players_by_phase)
    for a, b in zip(phases, phases[1:]):
        changed = []
        for side in ("pursuer", "evader"):
            pa, pb = players_by_phase[a].get(side), players_by_phase[b].get(side)
            if pa is None or pb is None:
                continue
            if not _same_weights(pa, pb):
                changed.append(side)
        out[b] = "both" if len(changed) == 2 else (changed[0] if changed else "none")
    return out


def _same_weights(a: Player, b: Player) -> bool:
    if a.actor is None or b.actor is None:
        return False
    sa, sb = a.actor.state_dict(), b.actor.state_dict()
    return sa.keys() == sb.keys() and all(torch.equal(sa[k], sb[k]) for k in sa)


def snapshot_series(result: LeagueResult) -> dict[str, dict]:
    """Per run: {"phases": [phase or None (final)], side: [(mu, sigma, ordinal)], "trained": {phase: side}}."""
    runs: dict[str, dict] = {}
    for p in result.pursuers + result.evaders:
        if p.anchor or p.run is None:
            continue
        d = runs.setdefault(os.path.normpath(p.run), {"players": {}})
        d["players"].setdefault(p.phase if p.phase is not None else math.inf, {})[p.side] = p
    out = {}
    for run, d in runs.items():
        phases = sorted(d["players"])
        if len(phases) < 2:
            continue
        series = {"phases": [None if ph == math.inf else int(ph) for ph in phases]}
        for side in ("pursuer", "evader"):
            vals = []
            for ph in phases:
                pl = d["players"][ph].get(side)
                r = result.ratings.get((pl.name, side)) if pl else None
                vals.append((r["mu"], r["sigma"], r["ordinal"]) if r else (math.nan, math.nan, math.nan))
            series[side] = vals
        series["trained"] = trained_sides(d["players"])
        out[run] = series
    return out
