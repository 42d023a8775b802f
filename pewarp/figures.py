"""The evaluation's figures (matplotlib, written as PNGs): learning curves from a run's TensorBoard logs, a game's
trajectory and its distance and angle to the cone over time, and the helpers the replays share (the cone axis per
step, the representative game, obstacle spheres)."""

from __future__ import annotations

import math
import os
from typing import TYPE_CHECKING

import numpy as np

from pewarp.dynamics import get_rules, unit_axis
from pewarp.game import codes as K

if TYPE_CHECKING:  # for the annotations only: the figures need no engine
    from pewarp.evaluate import EvalResult
    from pewarp.league import LeagueResult


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def read_scalars(run_dir: str, tags=("Game/success_rate", "Train/mean_return")) -> dict:
    """{side: {tag: (steps, values)}} from the TensorBoard events of a run (EventAccumulator)."""
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    out: dict = {}
    for side in ("pursuer", "evader"):
        d = os.path.join(run_dir, side)
        out[side] = {}
        if not os.path.isdir(d):
            continue
        acc = EventAccumulator(d, size_guidance={"scalars": 0})
        acc.Reload()
        have = set(acc.Tags().get("scalars", []))
        for tag in tags:
            if tag in have:
                ev = acc.Scalars(tag)
                out[side][tag] = (np.array([e.step for e in ev]), np.array([e.value for e in ev]))
    return out


def plot_learning_curves(run_dir: str, path: str, tags=("Game/success_rate", "Train/mean_return")) -> str:
    plt = _plt()
    data = read_scalars(run_dir, tags)
    fig, axes = plt.subplots(1, len(tags), figsize=(5 * len(tags), 3.6), squeeze=False)
    for ax, tag in zip(axes[0], tags):
        for side, col in (("pursuer", "tab:blue"), ("evader", "tab:red")):
            if tag in data.get(side, {}):
                s, v = data[side][tag]
                ax.plot(s, v, "-o", ms=3, color=col, label=side)
        ax.set_title(tag)
        ax.set_xlabel("PPO iteration of the side")
        ax.grid(alpha=0.3)
        ax.legend()
    fig.suptitle(f"learning curves: {os.path.basename(os.path.normpath(run_dir))}")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def cone_axes(res: EvalResult, g: int) -> np.ndarray:
    """Cone axis per recorded step [T+1, 3] of game g (the domain's rule, ``pewarp.dynamics.NAME.cone_axis``; the
    fixed axis after the game's end)."""
    cfg = res.cfg
    ax = np.asarray(unit_axis(cfg["game"]["cone_axis"]))
    ve = res.traj_vel[:, g, -1].astype(float)
    ended = ~np.isfinite(ve).all(-1)
    rules = get_rules(cfg["domain"])
    game = {"cone_axis": ax, **rules.contract(cfg)}  # what the rule reads, as an exported contract carries it
    out = rules.cone_axis(np.where(ended[:, None], 0.0, ve), game)
    out[ended] = ax
    return out


def representative_game(res: EvalResult) -> int:
    """The captured game nearest the median capture time, else the longest game."""
    cap = np.flatnonzero(res.cause == K.CAPTURE)
    if cap.size:
        med = np.median(res.time[cap])
        return int(cap[np.argmin(np.abs(res.time[cap] - med))])
    return int(np.argmax(res.steps))


def distance_angle(res: EvalResult, g: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(time [T], distance [T, n], angle [T, n] in degrees) of each pursuer to the evader in game g."""
    P = res.traj_pos[:, g]
    valid = np.isfinite(P[:, -1, 0])
    P = P[valid]
    axes = cone_axes(res, g)[valid]
    r = P[:, :-1] - P[:, -1:]
    d = np.linalg.norm(r, axis=-1)
    cosang = np.einsum("tnc,tc->tn", r, axes) / np.maximum(d, 1e-12)
    ang = np.degrees(np.arccos(np.clip(cosang, -1, 1)))
    t = np.arange(P.shape[0]) * res.cfg["game"]["decision_interval"]
    return t, d, ang


def draw_spheres(ax, spheres: np.ndarray) -> None:
    """Wireframes of one game's obstacle spheres ``[K, 4]`` (centre, radius; radius 0: none placed) on a 3D axes."""
    u, v = np.meshgrid(np.linspace(0, 2 * np.pi, 17), np.linspace(0, np.pi, 9))
    for cx, cy, cz, r in spheres:
        if r > 0:
            ax.plot_wireframe(cx + r * np.cos(u) * np.sin(v), cy + r * np.sin(u) * np.sin(v), cz + r * np.cos(v),
                              color="tab:gray", lw=0.4, alpha=0.6)


def plot_trajectory(res: EvalResult, path: str, g: int | None = None) -> str:
    """3D trajectories of game g (default: representative) with the capture cone at the final evader state."""
    plt = _plt()
    g = representative_game(res) if g is None else g
    P = res.traj_pos[:, g]
    valid = np.isfinite(P[:, -1, 0])
    P = P[valid]
    n = P.shape[1] - 1
    fig = plt.figure(figsize=(7, 6))
    ax = fig.add_subplot(111, projection="3d")
    for a in range(n + 1):
        lab = f"pursuer {a}" if a < n else "evader"
        col = "tab:red" if a == n else f"C{a}"
        ax.plot(P[:, a, 0], P[:, a, 1], P[:, a, 2], color=col, label=lab)
        ax.scatter(*P[0, a], color=col, marker="x", s=30)  # start x, end o: the replay GIFs' markers
        ax.scatter(*P[-1, a], color=col, marker="o", s=25)
    ax.scatter([], [], [], color="0.3", marker="x", label="start")
    ax.scatter([], [], [], color="0.3", marker="o", label="end")
    L = res.cfg["curriculum"]["L"][1]
    th = math.radians(res.cfg["curriculum"]["theta"][1])
    axis = cone_axes(res, g)[valid][-1]
    apex = P[-1, n]
    helper = np.array([0.0, 0.0, 1.0]) if abs(axis[2]) < 0.9 else np.array([1.0, 0.0, 0.0])
    e1 = np.cross(axis, helper)
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(axis, e1)
    phi = np.linspace(0, 2 * np.pi, 33)
    h = L * math.cos(th)
    rad = L * math.sin(th)
    rim = apex + h * axis + rad * (np.cos(phi)[:, None] * e1 + np.sin(phi)[:, None] * e2)
    ax.plot(rim[:, 0], rim[:, 1], rim[:, 2], color="gray", lw=1)
    for q in rim[::4]:
        ax.plot([apex[0], q[0]], [apex[1], q[1]], [apex[2], q[2]], color="gray", lw=0.7)
    if res.obstacles is not None:  # the game's spheres (radius 0: none placed)
        draw_spheres(ax, res.obstacles[g])
        ax.set_box_aspect([max(float(np.ptp(lim)), 1e-9) for lim in (ax.get_xlim(), ax.get_ylim(), ax.get_zlim())])
    unit = get_rules(res.cfg["domain"]).UNITS["distance"]
    ax.set_xlabel(f"x [{unit}]")
    ax.set_ylabel(f"y [{unit}]")
    ax.set_zlabel(f"z [{unit}]")
    ax.set_title(f"game {g}: {K.CAUSES[res.cause[g]]} after {res.time[g]:.0f} s (cone L={L:g}, theta={math.degrees(th):g} deg)")
    ax.legend(loc="upper left", fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_distance_angle(res: EvalResult, path: str, g: int | None = None) -> str:
    """Distance and angle of each pursuer to the evader over time, L and theta marked."""
    plt = _plt()
    g = representative_game(res) if g is None else g
    t, d, ang = distance_angle(res, g)
    L = res.cfg["curriculum"]["L"][1]
    th = res.cfg["curriculum"]["theta"][1]
    unit = get_rules(res.cfg["domain"]).UNITS["distance"]
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(7, 5.5), sharex=True)
    for i in range(d.shape[1]):
        a1.plot(t, d[:, i], label=f"pursuer {i}")
        a2.plot(t, ang[:, i], label=f"pursuer {i}")
    a1.axhline(L, color="k", ls="--", lw=1, label=f"L = {L:g} {unit}")
    a2.axhline(th, color="k", ls="--", lw=1, label=f"theta = {th:g} deg")
    a1.set_ylabel(f"distance to evader [{unit}]")
    a2.set_ylabel("angle to cone axis [deg]")
    a2.set_xlabel("time [s]")
    for a in (a1, a2):
        a.grid(alpha=0.3)
        a.legend(fontsize=8)
    a1.set_title(f"game {g}: {K.CAUSES[res.cause[g]]}")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_league_snapshots(result: LeagueResult, path: str, title: str = "") -> str | None:
    """Ratings (mu with +-3 sigma, ordinal dashed) of each run's snapshots over its phases, the anchors as lines."""
    from pewarp.league import snapshot_series

    series = snapshot_series(result)
    if not series:
        return None
    plt = _plt()
    fig, axes = plt.subplots(1, len(series), figsize=(7.5 * len(series), 5.2), squeeze=False)
    for ax, (run, s) in zip(axes[0], series.items()):
        xs = [ph if ph is not None else (max(p for p in s["phases"] if p is not None) + 1) for ph in s["phases"]]
        labels = [str(ph) if ph is not None else "final" for ph in s["phases"]]
        for side, col in (("pursuer", "tab:blue"), ("evader", "tab:red")):
            mu = np.array([v[0] for v in s[side]])
            sg = np.array([v[1] for v in s[side]])
            od = np.array([v[2] for v in s[side]])
            ax.errorbar(xs, mu, yerr=3 * sg, fmt="-o", ms=4, color=col, capsize=3, label=f"{side}s: mu +- 3 sigma")
            ax.plot(xs, od, ":", color=col, lw=1, label=f"{side}s: mu - 3 sigma")
        for (name, side), r in sorted(result.ratings.items()):
            if r["anchor"]:  # pursuer anchors labelled on the left, evader anchors on the right
                col = "tab:blue" if side == "pursuer" else "tab:red"
                ax.axhline(r["mu"], color=col, ls="--", lw=0.8, alpha=0.6)
                left = side == "pursuer"
                ax.annotate(f"{name} ({side})", (xs[0] if left else xs[-1], r["mu"]), fontsize=7, color=col,
                            alpha=0.9, xytext=(2 if left else -2, 2), textcoords="offset points",
                            ha="left" if left else "right")
        for ph, side in s["trained"].items():
            if ph is not None and side in ("pursuer", "evader"):
                ax.axvspan(ph - 0.5, ph + 0.5, color="tab:blue" if side == "pursuer" else "tab:red", alpha=0.06)
        ax.set_xticks(xs, labels)
        ax.set_xlabel("phase snapshot (shaded: the side that trained in that phase)")
        ax.set_ylabel("openskill rating")
        ax.set_title(title or f"{os.path.basename(run)}: ratings over training")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.16), ncol=2, frameon=False)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path


def plot_mismatch_scaling(rows: list[dict], cfg: dict, path: str) -> str:
    """The mismatch against the offset from the reference orbit (``evaluate.mismatch_scaling``'s rows), log-log,
    with a slope-2 line through the first mean (the CW model's second-order error)."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(5.5, 3.8))
    x = [r["offset"] / 1000 for r in rows]
    ax.loglog(x, [rows[0]["mean_m"] * (xi / x[0]) ** 2 for xi in x], "-", color="0.6", lw=4, alpha=0.5,
              label="slope 2 through the first mean")
    ax.loglog(x, [r["mean_m"] for r in rows], "o-", label="mean")
    ax.loglog(x, [r["p95_m"] for r in rows], "s--", label="95th percentile")
    ax.minorticks_off()
    ax.set_xticks(x, [f"{v:,.0f}" for v in x])
    ax.set_xlabel("evader's offset from the reference point [km]")
    ax.set_ylabel("CW prediction error after t_p [m]")
    ax.set_title(f"{cfg['task']}: model mismatch over t_p = {cfg['curriculum']['tp'][1]:g} s")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path
