"""What every scripted law reads: the observation's named views (``_Layout``), unit vectors, the team's aim points."""

from __future__ import annotations

import math
from typing import Callable

import torch

from pewarp.game.layout import for_config as layout_for_config

Policy = Callable[[object], torch.Tensor]


def _policy_obs(obs) -> torch.Tensor:
    if isinstance(obs, torch.Tensor):
        return obs
    return obs["policy"]


class _Layout:
    """Named views of the columns of policy observations (the table ``pewarp.game.layout``, which the kernel's
    ``obs_value`` writes). ``rel``: [rows, n, 6] the pursuer slots, ``rel_pos`` / ``rel_vel`` their position and
    velocity parts; ``own_off``, ``obstacle_vec``, ``obstacle_dist`` ([rows, 1]): None where the task has none."""

    def __init__(self, o: torch.Tensor, cfg: dict):
        lay = layout_for_config(cfg)
        want = lay.policy_dim
        if o.shape[1] != want:
            raise ValueError(f"observations of width {o.shape[1]}, task {cfg['task']} has {want}")
        self.n = lay.num_pursuers
        self.base = lay.slots.stop
        self.rel = o[:, lay.slots].reshape(o.shape[0], self.n, lay.slot_width)  # [rows, n, 6], scaled
        self.rel_pos = self.rel[:, :, lay.slice("rel_pos", 0)]  # [rows, n, 3] (slot 0's columns: those in a slot)
        self.rel_vel = self.rel[:, :, lay.slice("rel_vel", 0)]
        self.off = o[:, lay.slice("keepin_offset")]
        self.ve = o[:, lay.slice("evader_vel")]
        self.tleft = o[:, lay.start("time_left")]
        self.L = o[:, lay.start("cone_L")]  # / pos_scale
        self.theta = o[:, lay.start("cone_theta")]
        self.axis = o[:, lay.slice("cone_axis")]

        def opt(key):
            return o[:, lay.slice(key)] if lay.has(key) else None

        self.own_off = opt("own_offset")  # this agent's own arena offset (bounded domains)
        self.obstacle_vec = opt("obstacle_vec")  # / pos_scale
        self.obstacle_dist = opt("obstacle_dist")  # [rows, 1], / pos_scale


def _unit(v: torch.Tensor, eps: float = 1e-9) -> torch.Tensor:
    return v / v.norm(dim=-1, keepdim=True).clamp(min=eps)


def _clip_unit(a: torch.Tensor) -> torch.Tensor:
    """Scale each row to norm <= 1; NaN/inf rows become zero."""
    a = torch.nan_to_num(a, nan=0.0, posinf=0.0, neginf=0.0)
    return a / a.norm(dim=-1, keepdim=True).clamp(min=1.0)


def _perpendiculars(axis: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """Two unit vectors orthogonal to each (unit) axis row."""
    helper = torch.zeros_like(axis)
    use_z = axis[:, 2].abs() < 0.9
    helper[use_z, 2] = 1.0
    helper[~use_z, 0] = 1.0
    e1 = _unit(torch.cross(axis, helper, dim=-1))
    e2 = torch.cross(axis, e1, dim=-1)
    return e1, e2


# How far from the evader an aim point may lie, as a fraction of the cone's length L: the final cones' points
# lie within it (pure pursuit's 0.73 L at 45 deg, CW guidance's 0.70 L at 60 deg), so it moves only wider ones.
AIM_REACH = 0.75


def aim_points(lay: _Layout, rows: int, device, aim_frac: float, spread: float, by: str = "index",
               reach: float = AIM_REACH) -> torch.Tensor:
    """Scaled aim point (relative to the evader) of each pursuer row: on the axis at aim_frac L,
    offset sideways by ``spread`` of the cone radius there, and no farther than ``reach`` L from the evader.

    The cap keeps the point inside the capture cone (which ends at L) at every half-angle: the cone radius
    at aim_frac L grows as tan(theta), so without it a wide cone (the drone curriculum starts at 90 deg)
    put the point several L off the axis, where the law hovered and never captured.

    ``by`` sets the sideways direction: ``"index"``, evenly round the axis by the pursuer's index (``row % n``,
    which the policy observation does not show); ``"team"``, away from the team's centroid across the axis,
    from the observed positions alone (the index's direction where the team is bunched on the axis). A
    teacher that a learner imitates must act on what the learner observes: with ``"index"`` the shared
    pursuer policy cannot tell which side its teacher meant and learns the average, the axis, where both
    pursuers meet and collide."""
    n = lay.n
    idx = torch.arange(rows, device=device) % n
    axis = _unit(lay.axis)
    d = aim_frac * lay.L  # scaled distance along the axis
    radius = d * torch.tan(lay.theta.clamp(max=1.5))
    e1, e2 = _perpendiculars(axis)
    ang = (2.0 * math.pi / max(n, 1)) * idx.float()
    side = spread * radius * float(n > 1)
    direction = torch.cos(ang)[:, None] * e1 + torch.sin(ang)[:, None] * e2
    if by == "team" and n > 1:
        rel = lay.rel_pos[:, 0] - lay.rel_pos.mean(dim=1)  # own position from the team's centroid
        across = rel - (rel * axis).sum(-1, keepdim=True) * axis
        norm = across.norm(dim=-1, keepdim=True)
        direction = torch.where(norm > 1e-4, across / norm.clamp(min=1e-9), direction)
    elif by not in ("index", "team"):
        raise ValueError(f"aim_points: by must be 'index' or 'team', got {by!r}")
    aim = axis * d[:, None] + direction * side[:, None]
    limit = reach * lay.L[:, None]
    return aim * (limit / aim.norm(dim=-1, keepdim=True).clamp(min=1e-9)).clamp(max=1.0)
