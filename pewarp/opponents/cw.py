"""CW two-impulse guidance, the orbit's scripted pursuer (the package doc)."""

from __future__ import annotations


import torch

from pewarp.dynamics import circular_orbit, get_rules
from pewarp.game.spec import GameSpec

from pewarp.opponents.common import Policy, _clip_unit, _Layout, _policy_obs, aim_points


def cw_blocks(n_motion: float, t: torch.Tensor):
    """CW STM position blocks Phi_rr, Phi_rv [K, 3, 3] for transfer times t [K] (x radial, y along, z normal)."""
    nt = n_motion * t
    s, c = torch.sin(nt), torch.cos(nt)
    K = t.shape[0]
    rr = torch.zeros(K, 3, 3, dtype=t.dtype, device=t.device)
    rv = torch.zeros_like(rr)
    rr[:, 0, 0] = 4.0 - 3.0 * c
    rr[:, 1, 0] = 6.0 * (s - nt)
    rr[:, 1, 1] = 1.0
    rr[:, 2, 2] = c
    rv[:, 0, 0] = s / n_motion
    rv[:, 0, 1] = 2.0 * (1.0 - c) / n_motion
    rv[:, 1, 0] = -2.0 * (1.0 - c) / n_motion
    rv[:, 1, 1] = (4.0 * s - 3.0 * nt) / n_motion
    rv[:, 2, 2] = s / n_motion
    return rr, rv


def cw_guidance_pursuer(cfg: dict, transfer_steps=tuple(range(2, 41)), aim_frac: float = 0.6,
                        spread: float = 0.35, aim_by: str = "index") -> Policy:
    """Orbit pursuer: CW two-impulse targeting of an aim point inside the cone (see the module doc). ``aim_by``:
    how the team's aim points are spread (``aim_points``); ``"team"`` for a teacher that a shared policy imitates."""
    rules = get_rules(cfg["domain"])
    if not circular_orbit(rules):
        raise ValueError(f"cw_guidance_pursuer needs Clohessy-Wiltshire relative motion about a circular orbit (the "
                         f"domain's mean_motion); the {cfg['domain']} domain has none")
    g = cfg["game"]
    ps, vs = g["pos_scale"], g["vel_scale"]
    spec = GameSpec.from_config(cfg)
    u_max = spec.u_max_p  # km/s
    dt = spec.decision_dt
    n_motion = rules.mean_motion(cfg[cfg["domain"]])
    T = torch.tensor([k * dt for k in transfer_steps], dtype=torch.float64)
    rr64, rv64 = cw_blocks(n_motion, T)
    rv_inv64 = torch.linalg.inv(rv64)
    cache: dict = {}

    def act(obs) -> torch.Tensor:
        o_ = _policy_obs(obs)
        dev = o_.device
        if dev not in cache:
            cache[dev] = (rr64.to(dev), rv_inv64.to(dev))
        rr, rv_inv = cache[dev]
        lay = _Layout(o_, cfg)
        rows = o_.shape[0]
        r = (lay.rel_pos[:, 0] * ps).double()  # km, own position relative to the evader
        v = (lay.rel_vel[:, 0] * vs).double()  # km/s
        aim = (aim_points(lay, rows, dev, aim_frac, spread, by=aim_by) * ps).double()
        # dv_k = Phi_rv^-1 (aim - Phi_rr r) - v for every transfer time k: [rows, K, 3]
        miss = aim[:, None, :] - torch.einsum("kij,bj->bki", rr, r)
        dv = torch.einsum("kij,bkj->bki", rv_inv, miss) - v[:, None, :]
        norm = dv.norm(dim=-1)  # [rows, K]
        feasible = norm <= u_max
        K = norm.shape[1]
        kidx = torch.arange(K, device=dev).expand_as(norm)
        first = torch.where(feasible, kidx, torch.full_like(kidx, K)).min(dim=1).values
        cheapest = norm.argmin(dim=1)
        pick = torch.where(first < K, first, cheapest)
        chosen = dv[torch.arange(rows, device=dev), pick]
        return _clip_unit((chosen / u_max).float())

    return act
