"""A long run of many games with hostile actions: nothing non-finite reaches a state, an observation or a reward."""

from __future__ import annotations

import numpy as np
import warp as wp

from pewarp.config import load_task
from pewarp.engine import Game
from pewarp.game import kernels as K

WATCHED = ("pos", "vel", "ref_pos", "ref_vel", "control", "obs_p", "obs_e", "critic_p", "critic_e", "rew_p", "rew_e",
           "terms")


def test_stress_hostile_actions(device):
    cfg = load_task("orbit_3v1")
    G, steps = 1024, 1000  # 1M agent-decisions; every game ended and was reset about ten times
    game = Game(cfg, G, device=device, seed=123)
    A = game.num_agents
    rng = np.random.default_rng(99)
    scales = np.array([1.0, 10.0, 1e3, -1e3], np.float32)  # x the cap
    caps = np.array([game.params.u_max_p] * game.num_pursuers + [game.params.u_max_e])  # [km/s]
    bad_expected = 0
    for k in range(steps):
        a = rng.standard_normal((G, A, 3), dtype=np.float32)
        a *= scales[rng.integers(0, len(scales), (G, A))][..., None]  # per action row: 1x, 10x, +-1e3x
        u = rng.random((G, A, 3), dtype=np.float32)
        a[u < 0.003] = np.nan  # and a few NaN / +-inf components
        a[(u >= 0.003) & (u < 0.005)] = np.inf
        a[(u >= 0.005) & (u < 0.006)] = -np.inf
        bad_expected += int((~np.isfinite(a).all(axis=-1)).sum())
        game.actions.assign(a)
        wp.synchronize_device(game.device)
        game.step()
        wp.synchronize_device(game.device)
        for name in WATCHED:
            assert np.isfinite(getattr(game, name).numpy()).all(), f"step {k}: non-finite values in {name}"
        dv = np.linalg.norm(game.control.numpy(), axis=-1)
        assert np.all(dv <= caps * (1 + 1e-6)), f"step {k}: impulse over the cap"
    stats = game.stats.numpy()
    assert np.all(np.isfinite(stats))
    assert bad_expected > 1000
    assert stats[K.ST_BAD_ACTIONS] == bad_expected  # every NaN / inf action counted, once
    assert stats[K.ST_GAMES] > G  # games ended and were reset in place many times
    # the states stay physical (no blow-up)
    assert np.abs(game.pos.numpy()).max() < 1e5  # [km]
