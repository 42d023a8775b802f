"""Animated replays of one evaluated game: the 3D trajectories, the capture cone and each pursuer's distance
and angle to the cone's axis, written as a GIF (one palette for all frames) or, where ffmpeg is installed,
an MP4. ``train/replay.py`` is the command line over ``write_animation``."""

from __future__ import annotations

import math
import os

import numpy as np

from pewarp import figures as FIG
from pewarp.dynamics import get_rules
from pewarp.game import kernels as K


def cone_lines(apex, axis, L: float, theta: float, rays: int = 8, points: int = 33):
    """Rim circle and generatrix segments of the capture cone (apex at the evader, along ``axis``)."""
    axis = axis / np.linalg.norm(axis)
    helper = np.array([0.0, 0.0, 1.0]) if abs(axis[2]) < 0.9 else np.array([1.0, 0.0, 0.0])
    e1 = np.cross(axis, helper)
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(axis, e1)
    phi = np.linspace(0.0, 2.0 * np.pi, points)
    rim = apex + L * math.cos(theta) * axis + L * math.sin(theta) * (np.cos(phi)[:, None] * e1 + np.sin(phi)[:, None] * e2)
    step = max(1, (points - 1) // rays)
    return rim, [np.stack([apex, q]) for q in rim[:-1:step]]


def write_animation(res, g: int, out: str, label: str, fps: int = 8, max_frames: int = 100, dpi: int = 72,
                    hold: float = 2.0) -> str:
    """Animate game ``g`` of an evaluation recorded with ``record=True`` (the last frame held ``hold`` s);
    returns the path written."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib import animation

    if res.traj_pos is None:
        raise ValueError("the evaluation was not recorded (evaluate(..., record=True))")
    if not 0 <= g < res.num_games:
        raise ValueError(f"game {g} is not one of the {res.num_games} games played (0..{res.num_games - 1})")
    cfg = res.cfg
    P = res.traj_pos[:, g]
    valid = np.isfinite(P[:, -1, 0])
    P = P[valid]  # [T, A, 3]: the start, then the state after each decision (the final state last)
    T, A = P.shape[0], P.shape[1]
    n = A - 1
    axes = FIG.cone_axes(res, g)[valid]
    t, dist, ang = FIG.distance_angle(res, g)
    L = cfg["curriculum"]["L"][1]
    th_deg = cfg["curriculum"]["theta"][1]
    th = math.radians(th_deg)
    unit = get_rules(cfg["domain"]).UNITS["distance"]
    frames = [int(k) for k in np.unique(np.linspace(0, T - 1, min(T, max_frames)).round().astype(int))]
    cause = K.CAUSES[res.cause[g]]
    colors = [f"C{i}" for i in range(n)] + ["tab:red"]
    names = [f"pursuer {i}" for i in range(n)] + ["evader"]

    # overview limits: every position and the cone at every frame, the same scale on the three axes
    pts = [P.reshape(-1, 3)]
    for k in frames:
        rim, _ = cone_lines(P[k, n], axes[k], L, th)
        pts.append(rim)
    pts = np.concatenate(pts)
    lo, hi = pts.min(0), pts.max(0)
    span = np.maximum((hi - lo) * 1.08, 0.15 * float((hi - lo).max()) + 1e-9)
    centre = 0.5 * (lo + hi)
    close_up = L < 0.2 * float(span.max())  # a cone too small to read in the overview gets a close-up panel

    fig = plt.figure(figsize=(14.5 if close_up else 11, 5))
    gs = fig.add_gridspec(2, 3 if close_up else 2, width_ratios=[1.25, 1.0, 1.0] if close_up else [1.25, 1],
                          hspace=0.35, wspace=0.22 if close_up else 0.12, left=0.02, right=0.98, top=0.88, bottom=0.1)
    ax3 = fig.add_subplot(gs[:, 0], projection="3d")
    axz = fig.add_subplot(gs[:, 1], projection="3d") if close_up else None
    ad = fig.add_subplot(gs[0, -1])
    aa = fig.add_subplot(gs[1, -1], sharex=ad)
    fig.suptitle(f"{cfg['task']}: {label}, game {g}: {cause} after {res.time[g]:,.0f} s", fontsize=11)
    for set_lim, c, h in zip((ax3.set_xlim, ax3.set_ylim, ax3.set_zlim), centre, span):
        set_lim(c - h / 2, c + h / 2)
    ax3.set_box_aspect(tuple(span / span.max()))
    zoom = 1.6 * L  # half width of the close-up window around the evader
    views = [ax3] + ([axz] if close_up else [])
    if close_up:
        axz.set_box_aspect((1, 1, 1))
        axz.set_title(f"close-up: \u00b1{zoom:g} {unit} around the evader", fontsize=9)
    from matplotlib.ticker import MaxNLocator

    for v, ax in enumerate(views):
        for axis, w in zip((ax.xaxis, ax.yaxis, ax.zaxis), span / span.max() if v == 0 else (1, 1, 1)):
            axis.set_major_locator(MaxNLocator(max(2, round(5 * w))))  # fewer ticks on a short axis
        ax.set_xlabel(f"x [{unit}]", labelpad=-2)
        ax.set_ylabel(f"y [{unit}]", labelpad=-2)
        ax.set_zlabel(f"z [{unit}]", labelpad=-2)
        ax.tick_params(labelsize=7, pad=0)
    if res.obstacles is not None:  # the game's spheres, in the overview only (mplot3d does not clip them to the
        FIG.draw_spheres(ax3, res.obstacles[g])  # close-up's moving window)
    artists = []
    for v, ax in enumerate(views):
        trails = [ax.plot([], [], [], color=colors[a], lw=1.4, label=names[a])[0] for a in range(A)]
        heads = [ax.plot([], [], [], "o", color=colors[a], ms=5)[0] for a in range(A)]
        starts = [ax.plot([], [], [], "x", color=colors[a], ms=5, lw=0)[0] for a in range(A)]
        rim_line = ax.plot([], [], [], color="0.35", lw=0.9, label=f"capture cone (L={L:g} {unit}, {th_deg:g} deg)")[0]
        ray_lines = [ax.plot([], [], [], color="0.35", lw=0.6)[0] for _ in range(8)]
        artists.append((trails, heads, starts, rim_line, ray_lines))
        if v == 0:
            ax.plot([], [], [], "x", color="0.3", ms=5, label="start")
            ax.plot([], [], [], "o", color="0.3", ms=5, label="now")
            ax.legend(loc="upper left", fontsize=7, frameon=False)
    clock = fig.text(0.02, 0.9, "", fontsize=9, va="top")

    dist_lines = [ad.plot([], [], color=colors[i], label=names[i])[0] for i in range(n)]
    ang_lines = [aa.plot([], [], color=colors[i])[0] for i in range(n)]
    ad.axhline(L, color="k", ls="--", lw=1, label=f"L = {L:g} {unit}")
    aa.axhline(th_deg, color="k", ls="--", lw=1, label=f"theta = {th_deg:g} deg")
    ad.set_xlim(0, max(t[-1], 1.0))
    dmax = max(float(np.nanmax(dist)), L)
    if L < 0.1 * dmax:  # a cone short against the distances: log scale, so that L and the approach stay readable
        ad.set_yscale("log")
        ad.set_ylim(min(0.5 * L, 0.8 * float(np.nanmin(dist))), dmax * 1.3)
    else:
        ad.set_ylim(0, dmax * 1.08)
    aa.set_ylim(0, 180)
    aa.set_yticks([0, 45, 90, 135, 180])
    ad.set_ylabel(f"distance to evader [{unit}]", fontsize=9)
    aa.set_ylabel("angle to cone axis [deg]", fontsize=9)
    aa.set_xlabel("time [s]", fontsize=9)
    for a_ in (ad, aa):
        a_.grid(alpha=0.3)
        a_.tick_params(labelsize=8)
        a_.legend(fontsize=7, loc="upper right")
    cursors = [a_.axvline(0.0, color="0.5", lw=0.8) for a_ in (ad, aa)]
    dt = cfg["game"]["decision_interval"]

    def inside(Q, c, h):
        """Q with the points outside the cube c +- h set to NaN (mplot3d does not clip lines to the axes)."""
        Q = Q.copy()
        Q[(np.abs(Q - c) > h).any(axis=-1)] = np.nan
        return Q

    def draw(k: int):
        rim, rays = cone_lines(P[k, n], axes[k], L, th)
        for v, (trails, heads, starts, rim_line, ray_lines) in enumerate(artists):
            Q = P[:k + 1]
            if v == 1:  # the close-up follows the evader
                c = P[k, n]
                for set_lim, x in zip((axz.set_xlim, axz.set_ylim, axz.set_zlim), c):
                    set_lim(x - zoom, x + zoom)
                Q = inside(Q, c, zoom)
            for a in range(A):
                trails[a].set_data_3d(Q[:, a, 0], Q[:, a, 1], Q[:, a, 2])
                heads[a].set_data_3d(Q[k:k + 1, a, 0], Q[k:k + 1, a, 1], Q[k:k + 1, a, 2])
                starts[a].set_data_3d(Q[:1, a, 0], Q[:1, a, 1], Q[:1, a, 2])
            rim_line.set_data_3d(rim[:, 0], rim[:, 1], rim[:, 2])
            for line, seg in zip(ray_lines, rays):
                line.set_data_3d(seg[:, 0], seg[:, 1], seg[:, 2])
        for i in range(n):
            dist_lines[i].set_data(t[:k + 1], dist[:k + 1, i])
            ang_lines[i].set_data(t[:k + 1], ang[:k + 1, i])
        for c in cursors:
            c.set_xdata([t[k], t[k]])
        end = f", {cause}" if k == T - 1 else ""
        clock.set_text(f"t = {k * dt:,.0f} s (decision {k}/{T - 1}){end}")
        return []

    os.makedirs(os.path.dirname(os.path.abspath(out)), exist_ok=True)
    if out.lower().endswith(".gif"):
        save_gif(fig, draw, frames, out, fps, dpi, hold, colors)
    else:
        writer = animation.FFMpegWriter(fps=fps)
        with writer.saving(fig, out, dpi):
            for k in frames + [frames[-1]] * max(1, round(hold * fps)):
                draw(k)
                writer.grab_frame()
    plt.close(fig)
    return out


def ramp_palette(base_colors, levels: int = 40, grey_levels: int = 96):
    """A GIF palette of each colour blended with white in ``levels`` steps, plus the greys (``grey_levels``): the
    antialiased lines on the white figure, and no two plot colours merged as an adaptive palette can do."""
    from matplotlib.colors import to_rgb
    from PIL import Image

    entries: list[tuple[int, int, int]] = []
    for c, m in [(to_rgb(c), levels) for c in base_colors] + [((0.0, 0.0, 0.0), grey_levels)]:
        for i in range(m):
            f = i / (m - 1)
            e = tuple(int(round(255 * (f * ch + (1.0 - f)))) for ch in c)
            if e not in entries:
                entries.append(e)
    entries = entries[:256]
    flat = [v for e in entries for v in e] + [255, 255, 255] * (256 - len(entries))
    pal = Image.new("P", (1, 1))
    pal.putpalette(flat)
    return pal, np.array(entries, dtype=np.int32)


def to_palette(rgb, pal, entries):
    """An RGB frame as a P image of ``pal``: every colour mapped to its nearest palette entry (exactly; PIL's own
    mapping is approximate and tints the white background)."""
    from PIL import Image

    packed = (rgb[..., 0].astype(np.int32) << 16) | (rgb[..., 1].astype(np.int32) << 8) | rgb[..., 2]
    colours, inverse = np.unique(packed.ravel(), return_inverse=True)
    c = np.stack([colours >> 16, (colours >> 8) & 255, colours & 255], axis=1)
    nearest = ((c[:, None, :] - entries[None, :, :]) ** 2).sum(-1).argmin(1).astype(np.uint8)
    im = Image.fromarray(nearest[inverse].reshape(packed.shape), mode="P")
    im.putpalette(pal.getpalette())
    return im


def save_gif(fig, draw, frames, out: str, fps: int, dpi: int, hold: float, base_colors) -> None:
    """Render the frames and write one GIF with a palette shared by all frames (``ramp_palette``, no
    dithering: flat areas stay flat and compress well); the last frame is shown ``hold`` seconds."""
    fig.set_dpi(dpi)
    levels = max(8, min(48, 160 // len(base_colors)))
    pal, entries = ramp_palette(base_colors, levels, 96)
    quant = []
    for k in frames:
        draw(k)
        fig.canvas.draw()
        quant.append(to_palette(np.asarray(fig.canvas.buffer_rgba())[..., :3], pal, entries))
    durations = [round(1000 / fps)] * len(quant)
    durations[-1] = round(1000 * max(hold, 1 / fps))
    quant[0].save(out, save_all=True, append_images=quant[1:], duration=durations, loop=0, optimize=False)
