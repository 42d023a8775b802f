"""The orbital game step as a plain batched PyTorch implementation (a speed comparison for the Warp engine).

This is what a user of a torch-vectorized simulator would write: state tensors of shape (G, A, 3),
every operation batched over games and agents, a Python loop only over the RK4 substeps. It follows
``pewarp/game/kernels.py`` with the orbit domain (``pewarp/dynamics/orbit/funcs.py``) term by term:
action sanitize/scale/norm-clip, impulsive delta-v, RK4 of the nonlinear relative motion for every
agent and the ghost (unforced reference) evader, safety, keep-in and capture-cone checks after every
substep (a game that ended stops propagating), reward terms, statistics, in-place reset of ended games
with fresh initial states (torch RNG, so not the same draws as Warp's counter-based RNG), observations
in the kernel's layout.

Not covered (the comparison is the orbit game): obstacles, the drone domain. ``TorchOrbitGame.from_game``
copies the state of a Warp ``Game`` so that one step of both can be compared (tests/test_torch_step.py).
"""

from __future__ import annotations

import math

import torch
import warp as wp

from pewarp.dynamics import circular_orbit, get_rules
from pewarp.game import kernels as K
from pewarp.game import layout
from pewarp.game.spec import GameSpec, initial_centres

NONE, CAPTURE, TIMEOUT, KEEPIN, COLLISION = K.NONE, K.CAPTURE, K.TIMEOUT, K.KEEPIN, K.COLLISION


def _dot(a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    return (a * b).sum(-1)


def _norm(a: torch.Tensor) -> torch.Tensor:
    return torch.sqrt(_dot(a, a))


def angle_between(r: torch.Tensor, u: torch.Tensor) -> torch.Tensor:
    """atan2(|r x u|, r.u), finite for r = 0 (u broadcast to r)."""
    u = u.expand_as(r)
    return torch.atan2(_norm(torch.linalg.cross(r, u, dim=-1)), _dot(r, u))


def nonlinear_accel(r: torch.Tensor, v: torch.Tensor, n: float, mu: float, a: float) -> torch.Tensor:
    """Exact relative two-body acceleration of a circular chief (Battin's form, as in orbit.py)."""
    x, y, z = r.unbind(-1)
    q = (2.0 * x + _dot(r, r) / a) / a
    opq = 1.0 + q
    sq = torch.sqrt(opq)
    f = q * (3.0 + 3.0 * q + q * q) / (1.0 + opq * sq)
    rd3 = (a * a * a) * opq * sq
    k = -mu / rd3
    vx, vy, _ = v.unbind(-1)
    return torch.stack((2.0 * n * vy + n * n * x + k * (x - f * a),
                        -2.0 * n * vx + n * n * y + k * y,
                        k * z), -1)


def rk4_step(r, v, w, h: float, n: float, mu: float, a: float):
    """One classical RK4 step with a constant extra acceleration w."""
    a1 = nonlinear_accel(r, v, n, mu, a) + w
    r2 = r + (0.5 * h) * v
    v2 = v + (0.5 * h) * a1
    a2 = nonlinear_accel(r2, v2, n, mu, a) + w
    r3 = r + (0.5 * h) * v2
    v3 = v + (0.5 * h) * a2
    a3 = nonlinear_accel(r3, v3, n, mu, a) + w
    r4 = r + h * v3
    v4 = v + h * a3
    a4 = nonlinear_accel(r4, v4, n, mu, a) + w
    rn = r + (h / 6.0) * (v + 2.0 * v2 + 2.0 * v3 + v4)
    vn = v + (h / 6.0) * (a1 + 2.0 * a2 + 2.0 * a3 + a4)
    return rn, vn


def separation(p: torch.Tensor, rw: dict, d_safe_pp: float) -> torch.Tensor:
    """R_separation of every pursuer (pewarp.game.terms.separation_term) from the pursuers' positions (G, n, 3)."""
    c, rng = rw["separation_c"], rw["separation_range"]
    if c <= 0.0:
        return torch.zeros(p.shape[:2], dtype=p.dtype, device=p.device)
    d = _norm(p[:, :, None] - p[:, None, :])  # (G, n, n), zero on the diagonal
    x = torch.clamp((rng - d) / (rng - d_safe_pp), min=0.0, max=1.0)
    x = x * (1.0 - torch.eye(p.shape[1], dtype=p.dtype, device=p.device))
    return -c * (x * x).sum(-1)


def cw_predict(r: torch.Tensor, v: torch.Tensor, t: torch.Tensor, n: float) -> torch.Tensor:
    """Zero-control CW position after t seconds (Phi_rr r + Phi_rv v, cancellation-free as in orbit.py)."""
    nt = n * t
    c, s = torch.cos(nt), torch.sin(nt)
    sh = torch.sin(0.5 * nt)
    omc = 2.0 * sh * sh
    x2 = nt * nt
    smx_series = -nt * x2 / 6.0 * (1.0 - x2 / 20.0 * (1.0 - x2 / 42.0 * (1.0 - x2 / 72.0)))
    smx = torch.where(nt.abs() < 0.5, smx_series, s - nt)
    inv_n = 1.0 / n
    x, y, z = r.unbind(-1)
    vx, vy, vz = v.unbind(-1)
    rx = (1.0 + 3.0 * omc) * x + (s * inv_n) * vx + (2.0 * omc * inv_n) * vy
    ry = 6.0 * smx * x + y - (2.0 * omc * inv_n) * vx + ((4.0 * smx + nt) * inv_n) * vy
    rz = c * z + (s * inv_n) * vz
    return torch.stack((rx, ry, rz), -1)


class TorchOrbitGame:
    """G orbital games of n pursuers vs one evader as torch tensors; ``step()`` mirrors the Warp step kernel.

    Buffers (same meaning and layout as ``Game.t``): ``actions`` (G, A, 3) normalized, ``pos``/``vel``
    (G, A, 3), ``ref_pos``/``ref_vel`` (G, 3), ``step_count`` (G,), ``effort``/``forgone``/``credit`` (G, A), ``rew_p`` (G*n,),
    ``rew_e`` (G,), ``terms`` (G, A, K.NUM_TERMS), ``done``/``cause`` (G,), ``final_pos``/``final_vel``,
    ``stats`` (16,) float64, ``obs_p``/``obs_e``/``critic_p``/``critic_e``, ``cur`` = (L, theta, t_p).
    The curriculum is held fixed at ``cur`` (the Warp engine's schedule kernel is not reproduced).
    """

    @staticmethod
    def unsupported(cfg: dict) -> str | None:
        """Why this step cannot play ``cfg`` (None: it can): it models impulsive control in CW-frame relative motion
        about a circular orbit (a domain with ``mean_motion``), without obstacles."""
        rules = get_rules(cfg["domain"])
        if not (circular_orbit(rules) and rules.IMPULSIVE):
            return f"TorchOrbitGame models impulsive control about a circular orbit; the {cfg['domain']} domain is not one"
        if cfg["obstacles"]["count"]:
            return "TorchOrbitGame does not implement obstacles"
        return None

    def __init__(self, cfg: dict, num_games: int, device: str = "cpu", seed: int = 0):
        why = self.unsupported(cfg)
        if why:
            raise ValueError(why)
        g, o, r, init = cfg["game"], cfg[cfg["domain"]], cfg["rewards"], cfg["init"]
        self.cfg = cfg
        self.device = torch.device("cuda" if str(device).startswith("cuda") and ":" not in str(device) else device)
        dev = self.device
        G, n = int(num_games), int(g["num_pursuers"])
        A = n + 1
        self.G, self.n, self.A = G, n, A
        # parameters (kernel units: km, s, km/s), as params_from_config
        spec = GameSpec.from_config(cfg)
        self.mu, self.a_ref = float(o["mu"]), float(o["a_ref"])
        self.nm = get_rules(cfg["domain"]).mean_motion(o)
        self.dt = float(spec.decision_dt)
        self.substeps = spec.substeps
        self.horizon_steps = spec.horizon_steps
        self.fault_step_p, self.fault_step_e = spec.fault_step_p, spec.fault_step_e
        self.capture_charge_e = spec.capture_charge_e
        self.eff_max_p, self.failure_interest = spec.eff_max_p, spec.failure_interest
        self.u_to_si = spec.u_to_si
        u_max = torch.full((A,), spec.u_max_p)
        u_max[n] = spec.u_max_e
        self.u_max = u_max.to(dev)
        fuel = torch.full((A,), float(cfg["rewards"]["beta_fuel"]))
        fuel[n] = 0.0  # the pursuers' fuel price only
        self.fuel = fuel.to(dev)
        self.sigma_a = float(g["perturbation"]) * spec.u_max_p / self.dt
        ax = torch.tensor(g["cone_axis"], dtype=torch.float32)
        self.axis = (ax / ax.norm()).to(dev)
        self.capture_all = g["capture_rule"] == "all"
        self.d_pp, self.d_pe = float(g["d_safe_pp"]), float(g["d_safe_pe"])
        self.keepin = float(o["keepin_radius"])
        self.r = dict(r)
        self.ps, self.vs = 1.0 / g["pos_scale"], 1.0 / g["vel_scale"]
        self.shell_p = tuple(init["pursuer_shell"])
        self.shell_e = tuple(init["evader_jitter"])
        self.relative_p = bool(init["pursuers_relative_to_evader"])
        self.centres = torch.tensor(initial_centres(cfg), dtype=torch.float32, device=dev)  # (A, 3)
        c = cfg["curriculum"]
        if c["enabled"]:
            self.cur = torch.tensor([c["L"][0], math.radians(c["theta"][0]), c["tp"][0], c["obstacle_radius"][0]],
                                    device=dev)
        else:
            self.cur = torch.tensor([c["L"][1], math.radians(c["theta"][1]), c["tp"][1], c["obstacle_radius"][1]],
                                    device=dev)
        self.obs_dim, _, self.critic_dim = K.obs_dims(n, 0)
        self.gen = torch.Generator(device=dev)
        self.gen.manual_seed(int(seed))
        # pursuer-pursuer pairs (i < j) and the cyclic order of the pursuers' observations
        iu = torch.triu_indices(n, n, 1)
        self.pair_i, self.pair_j = iu[0].to(dev), iu[1].to(dev)
        self.layout = layout.for_sizes(n)  # the observations' blocks (no obstacles, no arena)
        self.cyc = torch.tensor(self.layout.slot_agents("pursuer"), device=dev)  # (n, n): row i, slot k -> j
        self.slots_e = torch.tensor(self.layout.slot_agents("evader"), device=dev)  # (1, n): slot k -> k
        f32 = dict(dtype=torch.float32, device=dev)
        self.actions = torch.zeros(G, A, 3, **f32)
        self.pos, self.vel = torch.zeros(G, A, 3, **f32), torch.zeros(G, A, 3, **f32)
        self.ref_pos, self.ref_vel = torch.zeros(G, 3, **f32), torch.zeros(G, 3, **f32)
        self.step_count = torch.zeros(G, dtype=torch.int32, device=dev)
        self.effort = torch.zeros(G, A, **f32)
        self.forgone = torch.zeros(G, A, **f32)
        self.credit = torch.zeros(G, A, **f32)
        self.terms = torch.zeros(G, A, K.NUM_TERMS, **f32)
        self.rew_p, self.rew_e = torch.zeros(G * n, **f32), torch.zeros(G, **f32)
        self.done = torch.zeros(G, dtype=torch.int32, device=dev)
        self.cause = torch.zeros(G, dtype=torch.int32, device=dev)
        self.final_pos, self.final_vel = torch.zeros(G, A, 3, **f32), torch.zeros(G, A, 3, **f32)
        self.stats = torch.zeros(K.NUM_STATS, dtype=torch.float64, device=dev)
        self.obs_p, self.obs_e = torch.zeros(G * n, self.obs_dim, **f32), torch.zeros(G, self.obs_dim, **f32)
        self.critic_p = torch.zeros(G * n, self.critic_dim, **f32)
        self.critic_e = torch.zeros(G, self.critic_dim, **f32)
        self.reset()

    # ------------------------------------------------------------------ state
    @classmethod
    def from_game(cls, game) -> "TorchOrbitGame":
        """A torch game on the Warp game's device holding a copy of its state and curriculum values."""
        tg = cls(game.cfg, game.num_games, str(game.t.pos.device), game.seed)
        tg.load_state(game)
        return tg

    def load_state(self, game) -> None:
        """Copy the Warp game's state; the curriculum values are those its next step will use."""
        game.curriculum.launch()  # the step recomputes them from the games ended so far; do it now
        wp.synchronize_device(game.device)
        t = game.t
        self.pos.copy_(t.pos)
        self.vel.copy_(t.vel)
        self.ref_pos.copy_(t.ref_pos)
        self.ref_vel.copy_(t.ref_vel)
        self.step_count.copy_(t.step_count)
        self.effort.copy_(t.effort)
        self.forgone.copy_(t.forgone)
        self.credit.copy_(t.credit)
        self.cur.copy_(t.curriculum)
        self._write_obs()

    def _shell(self, G: int, k: int, r_min: float, r_max: float) -> torch.Tensor:
        """(G, k, 3) points uniform in the volume of the shell r_min <= |x| <= r_max."""
        u = torch.rand(G, k, 3, generator=self.gen, device=self.device)
        cz = 2.0 * u[..., 0] - 1.0
        ph = 2.0 * math.pi * u[..., 1]
        rad = (r_min ** 3 + u[..., 2] * (r_max ** 3 - r_min ** 3)).pow(1.0 / 3.0)
        sz = torch.sqrt(torch.clamp(1.0 - cz * cz, min=0.0))
        return torch.stack((rad * sz * torch.cos(ph), rad * sz * torch.sin(ph), rad * cz), -1)

    def _initial_states(self):
        """Fresh initial (pos, vel) of every game, (G, A, 3) each: closed CW relative orbits."""
        G, n = self.G, self.n
        re = self.centres[n] + self._shell(G, 1, *self.shell_e)[:, 0]
        rp = self.centres[:n] + self._shell(G, n, *self.shell_p)
        if self.relative_p:
            rp = rp + re[:, None]
        pos = torch.cat((rp, re[:, None]), 1)
        vel = torch.zeros_like(pos)
        vel[..., 1] = -2.0 * self.nm * pos[..., 0]
        return pos, vel

    def reset(self) -> None:
        self.pos[:], self.vel[:] = self._initial_states()
        self.ref_pos.copy_(self.pos[:, self.n])
        self.ref_vel.copy_(self.vel[:, self.n])
        self.effort.zero_()
        self.forgone.zero_()
        self.credit.zero_()
        self.step_count.zero_()
        self.done.zero_()
        self.cause.zero_()
        self._write_obs()

    # ------------------------------------------------------------------ step
    def step(self) -> None:
        """Advance every game by one decision with the normalized actions in ``self.actions``."""
        n, G, A = self.n, self.G, self.A
        rw = self.r
        L, th, tp = self.cur[0], self.cur[1], self.cur[2]
        # 1. actions: sanitize (NaN/inf -> 0, counted), scale, clip the norm, impulse
        u = self.actions
        bad = ~torch.isfinite(u).all(-1)
        self.stats[K.ST_BAD_ACTIONS] += bad.sum()
        u = torch.where(bad[..., None], 0.0, u) * self.u_max[:, None]
        m = _norm(u)
        scale = torch.where(m > self.u_max, self.u_max / m, 1.0)
        u = u * scale[..., None]
        self.vel += u
        m_si = _norm(u) * self.u_to_si
        self.effort += m_si
        fuel = self.fuel
        if rw["fuel_cap"] > 0.0:  # the price of the share of the burn below the cap of the game's delta-v
            share = torch.clamp((rw["fuel_cap"] - (self.effort - m_si)) / m_si, 0.0, 1.0)
            fuel = fuel * torch.where(m_si > 0.0, share, 1.0)
        if rw["fuel_beyond_evader"]:  # the price spares as much as the evader burns (and what it burned unmatched)
            free = m_si[:, n:].expand(G, A)
            if rw["fuel_match"] == "game":
                free = free + self.credit
                self.credit[:, :n] = torch.clamp(free - m_si, min=0.0)[:, :n]
            eff = -(rw["beta"] * m_si * m_si + fuel * torch.clamp(m_si - free, min=0.0))
        else:
            eff = -(rw["beta"] * m_si + fuel) * m_si
        w = torch.zeros_like(u)
        if self.sigma_a > 0.0:
            w = self.sigma_a * torch.randn(G, A, 3, generator=self.gen, device=self.device)
        # agents and the ghost evader integrated together as A+1 bodies (the ghost has no control)
        r = torch.cat((self.pos, self.ref_pos[:, None]), 1)
        v = torch.cat((self.vel, self.ref_vel[:, None]), 1)
        w = torch.cat((w, torch.zeros_like(w[:, :1])), 1)
        # 2. RK4 substeps; a game stops propagating after the substep where a constraint broke
        h = self.dt / self.substeps
        cause = torch.zeros(G, dtype=torch.int32, device=self.device)
        pe_hit = torch.zeros(G, dtype=torch.bool, device=self.device)
        for _ in range(self.substeps):
            rn, vn = rk4_step(r, v, w, h, self.nm, self.mu, self.a_ref)
            alive = (cause == NONE)[:, None, None]
            r = torch.where(alive, rn, r)
            v = torch.where(alive, vn, v)
            re = r[:, n]
            coll = (_norm(r[:, :n] - re[:, None]) < self.d_pe).any(1)
            pe_hit |= coll & (cause == NONE)
            if n > 1:
                coll |= (_norm(r[:, self.pair_i] - r[:, self.pair_j]) < self.d_pp).any(1)
            keep = _dot(re - r[:, A], re - r[:, A]) / (self.keepin * self.keepin) > 1.0
            new = torch.where(coll, COLLISION, torch.where(keep, KEEPIN, NONE)).to(torch.int32)
            rt = r[:, :n] - re[:, None]
            d_sub = _norm(rt)
            inside = (d_sub >= self.d_pe) & (d_sub <= L) & (angle_between(rt, self.axis) <= th)
            captured = inside.all(1) if self.capture_all else inside.any(1)
            new = torch.where((new == NONE) & captured, CAPTURE, new).to(torch.int32)
            cause = torch.where(cause == NONE, new, cause)
        self.pos.copy_(r[:, :A])
        self.vel.copy_(v[:, :A])
        self.ref_pos.copy_(r[:, A])
        self.ref_vel.copy_(v[:, A])
        steps = self.step_count + 1
        self.step_count.copy_(steps)
        # 3. capture cone, game end
        re, ve = self.pos[:, n], self.vel[:, n]
        r_tp = self.pos[:, :n] - re[:, None]
        v_tp = self.vel[:, :n] - ve[:, None]
        d = _norm(r_tp)
        ang = angle_between(r_tp, self.axis)
        cause = torch.where((cause == NONE) & (steps >= self.horizon_steps), TIMEOUT, cause).to(torch.int32)
        # 4. rewards
        rpred = cw_predict(r_tp, v_tp, tp, self.nm)
        ed = torch.clamp(_norm(rpred) - L, min=0.0) / L
        ea = torch.clamp(angle_between(rpred, self.axis) - th, min=0.0) / th
        rp = rw["wd_pred"] * torch.exp(-rw["k_L"] * ed * ed) + rw["wa_pred"] * torch.exp(-rw["k_theta"] * ea * ea)
        best_pred = torch.clamp(rp.max(1).values, min=0.0)
        err = rw["wd_term"] * torch.clamp(d - L, min=0.0) / L + rw["wa_term"] * torch.clamp(ang - th, min=0.0) / th
        best_err = err.min(1).values
        best_dist = d.min(1).values
        # the fault rule (see the kernel): the side at fault pays more than continuing could cost it
        err_max = rw["terminal_error_max"]
        r_term = torch.where(cause == CAPTURE, rw["phi"],
                             torch.where(cause != NONE, -rw["psi"] * best_err.clamp(max=err_max), 0.0))
        left = (self.horizon_steps - steps + 1).float()
        penalty = torch.where(pe_hit, rw["pe_collision_penalty"], rw["crash_penalty"])
        p_fault = (cause == COLLISION) | (cause == K.P_CRASH)
        e_fault = pe_hit | (cause == KEEPIN) | (cause == K.E_CRASH)
        term_p = torch.where(p_fault, -(rw["lambda_term"] * rw["psi"] * err_max + left * self.fault_step_p) - penalty,
                             rw["lambda_term"] * r_term)
        charge = (left - 1.0) * self.capture_charge_e
        term_e = torch.where(e_fault, -(rw["mu_term"] * rw["phi"] + left * self.fault_step_e) - rw["evader_fault_penalty"],
                             -rw["mu_term"] * r_term - torch.where(cause == CAPTURE, charge, 0.0))
        t = self.terms
        t[:, :n, K.R_PRED] = rw["lambda_pred"] * rp
        t[:, n, K.R_PRED] = -rw["mu_pred"] * best_pred
        t[:, :n, K.R_TERM] = term_p[:, None]
        t[:, n, K.R_TERM] = term_e
        t[:, :n, K.R_EFF] = rw["lambda_eff"] * eff[:, :n]
        if self.failure_interest > 0.0:  # the forgone cost, charged at every end but a capture (see the kernel)
            self.forgone[:, :n] = self.forgone[:, :n] * self.failure_interest + (self.eff_max_p + t[:, :n, K.R_EFF])
            lost = (cause != NONE) & (cause != CAPTURE)
            t[:, :n, K.R_EFF] -= torch.where(lost[:, None], self.forgone[:, :n], 0.0)
        t[:, n, K.R_EFF] = rw["mu_eff"] * eff[:, n]
        t[..., K.R_OBS] = 0.0
        t[:, :n, K.R_SEP] = separation(self.pos[:, :n], rw, self.d_pp)
        t[:, n, K.R_SEP] = 0.0
        t[..., K.R_CLR] = 0.0  # no walls in orbit
        tot = t.sum(-1)
        self.rew_p.copy_(tot[:, :n].reshape(-1))
        self.rew_e.copy_(tot[:, n])
        # 5. game end: statistics, final state, in-place reset with fresh initial states
        self.cause.copy_(cause)
        ended = cause != NONE
        self.done.copy_(ended.to(torch.int32))
        e64 = ended.double()
        dv_p = self.effort[:, :n].sum(1).double()
        cap64 = (cause == CAPTURE).double()
        self.stats[K.ST_GAMES] += e64.sum()
        self.stats.index_add_(0, cause.long(), e64)  # slot 0 gets 0 for the running games
        self.stats[K.ST_DV_P] += (dv_p * e64).sum()
        self.stats[K.ST_DV_E] += (self.effort[:, n].double() * e64).sum()
        self.stats[K.ST_STEPS] += (steps.double() * e64).sum()
        self.stats[K.ST_FINAL_DIST] += (best_dist.double() * e64).sum()
        self.stats[K.ST_CAPTURE_TIME] += (steps.double() * self.dt * cap64).sum()
        self.stats[K.ST_DV_P_CAPTURED] += (dv_p * cap64).sum()
        em = ended[:, None, None]
        self.final_pos.copy_(torch.where(em, self.pos, self.final_pos))
        self.final_vel.copy_(torch.where(em, self.vel, self.final_vel))
        p0, v0 = self._initial_states()  # drawn for every game, used where one ended (no host sync)
        self.pos.copy_(torch.where(em, p0, self.pos))
        self.vel.copy_(torch.where(em, v0, self.vel))
        self.ref_pos.copy_(torch.where(ended[:, None], p0[:, n], self.ref_pos))
        self.ref_vel.copy_(torch.where(ended[:, None], v0[:, n], self.ref_vel))
        self.effort.masked_fill_(ended[:, None], 0.0)
        self.forgone.masked_fill_(ended[:, None], 0.0)
        self.credit.masked_fill_(ended[:, None], 0.0)
        self.step_count.masked_fill_(ended, 0)
        # 6. observations
        self._write_obs()

    # ------------------------------------------------------------------ observations
    def _write_obs(self) -> None:
        """The observations, every block's values computed here, in the table's order (``pewarp.game.layout``)."""
        n, G, lay = self.n, self.G, self.layout
        ps, vs = self.ps, self.vs
        re, ve = self.pos[:, n], self.vel[:, n]
        agent = {"rel_pos": (self.pos[:, :n] - re[:, None]) * ps, "rel_vel": (self.vel[:, :n] - ve[:, None]) * vs}
        per_game = {
            "keepin_offset": (re - self.ref_pos) / self.keepin,
            "evader_vel": ve * vs,
            "time_left": ((self.horizon_steps - self.step_count).float() / self.horizon_steps)[:, None],
            "cone_L": (self.cur[0] * ps).expand(G, 1),
            "cone_theta": self.cur[1].expand(G, 1),
            "cone_axis": self.axis.expand(G, 3),
            "evader_pos": re * ps,
            "prediction_horizon": (self.cur[2] / (10.0 * self.dt)).expand(G, 1),
        }
        rel = torch.cat([agent[b.key] for b in lay.per_pursuer], -1)  # (G, n, 6): pursuer j's slot columns
        tail = torch.cat([per_game[b.key] for b in lay.shared], -1)  # (G, 12)
        extra = torch.cat([per_game[b.key] for b in lay.critic_blocks], -1)  # (G, 4)
        dp = self.obs_dim
        for obs, critic, slots in ((self.obs_e, self.critic_e, self.slots_e), (self.obs_p, self.critic_p, self.cyc)):
            R = slots.shape[0]  # rows per game; slots[r, k]: the pursuer in slot k of row r
            rows = rel[:, slots].reshape(G, R, lay.slots.stop)
            obs.copy_(torch.cat((rows, tail[:, None].expand(G, R, tail.shape[1])), -1).reshape(G * R, dp))
            critic[:, :dp] = obs
            critic[:, dp:] = extra.repeat_interleave(R, 0)
