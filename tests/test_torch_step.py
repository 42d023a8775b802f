"""The plain-PyTorch orbital step (``pewarp.torch_step``) agrees with the Warp step kernel.

Both start from the same state (the Warp game's positions, velocities, ghost evader, counters and
curriculum values copied into the torch game); one step with the same actions must give the same
positions, velocities, rewards, reward terms and observations, within float32 tolerance, for every
game that does not end in that step (ended games are reset from different random streams).
"""

from __future__ import annotations

import pytest
import torch
import warp as wp

from pewarp.config import load_task
from pewarp.engine import Game
from pewarp.game import kernels as K
from pewarp.torch_step import TorchOrbitGame

G = 256


def _pair(device, overrides=(), steps_before=0):
    cfg = load_task("orbit_3v1", overrides=list(overrides))
    game = Game(cfg, G, device, seed=3, use_graph=False)
    gen = torch.Generator().manual_seed(7)
    for _ in range(steps_before):  # move the games away from their initial state
        game.t.actions.copy_((torch.rand(G, game.num_agents, 3, generator=gen) * 2 - 1).to(game.t.actions.device))
        game.step()
    wp.synchronize_device(device)
    tg = TorchOrbitGame.from_game(game)
    acts = (torch.rand(G, game.num_agents, 3, generator=gen) * 3 - 1.5).to(game.t.actions.device)  # some clip
    return game, tg, acts


def _step_both(game, tg, acts, device):
    """One step of the Warp game and of its torch twin with the same actions; the Warp views."""
    game.t.actions.copy_(acts)
    tg.actions.copy_(acts)
    game.step()
    tg.step()
    wp.synchronize_device(device)
    return game.t


SEPARATION = ["rewards.separation_c=0.8", "rewards.separation_range=150.0"]  # most pursuer pairs within 150 km
FUEL = ["rewards.beta_fuel=0.05", "rewards.fuel_beyond_evader=false"]  # the linear price of R_efficiency
# the price beyond the evader's burn and the failure charge's forgone cost, accumulated over the steps before
CHARGE = ["rewards.beta_fuel=3.0", "rewards.fuel_beyond_evader=true", "rewards.failure_charge=true"]
CREDIT = ["rewards.beta_fuel=3.0", "rewards.fuel_beyond_evader=true", "rewards.fuel_match=game"]  # and its credit
CAP = ["rewards.beta_fuel=3.0", "rewards.fuel_cap=4.0"]  # the price of each pursuer's first 4 m/s of the game


@pytest.mark.parametrize("steps_before, overrides", [(0, ()), (5, ()), (0, SEPARATION), (0, FUEL),
                                                        (5, CHARGE), (5, CREDIT), (5, CAP)])
def test_one_step_matches_warp(device, steps_before, overrides):
    game, tg, acts = _pair(device, overrides, steps_before=steps_before)
    # the observations of the copied state already agree (except the cone columns L, theta and the
    # critic's t_p: from_game takes the curriculum values the next step will use, not the last step's)
    cols = [c for c in range(tg.critic_dim) if c not in (6 * tg.n + 7, 6 * tg.n + 8, tg.critic_dim - 1)]
    torch.testing.assert_close(tg.critic_p[:, cols], game.t.critic_p[:, cols], rtol=1e-5, atol=1e-5)
    torch.testing.assert_close(tg.critic_e[:, cols], game.t.critic_e[:, cols], rtol=1e-5, atol=1e-5)
    t = _step_both(game, tg, acts, device)
    live = (t.done == 0) & (tg.done == 0)
    assert live.sum() > G // 2, "most games should go on after one step"
    torch.testing.assert_close(tg.done, t.done)
    torch.testing.assert_close(tg.cause, t.cause)
    # positions are O(100 km), velocities O(10 m/s): float32 rounding after 10 RK4 substeps
    torch.testing.assert_close(tg.pos[live], t.pos[live], rtol=2e-6, atol=1e-4)
    torch.testing.assert_close(tg.vel[live], t.vel[live], rtol=1e-5, atol=1e-8)
    torch.testing.assert_close(tg.ref_pos[live], t.ref_pos[live], rtol=2e-6, atol=1e-4)
    torch.testing.assert_close(tg.terms[live], t.terms[live], rtol=1e-4, atol=1e-5)
    if overrides == SEPARATION:
        assert (t.terms[live][:, :-1, K.R_SEP] < -1e-3).any()
    else:
        assert (t.terms[..., K.R_SEP] == 0).all()
    torch.testing.assert_close(tg.rew_e[live], t.rew_e[live], rtol=1e-4, atol=1e-5)
    live_p = live.repeat_interleave(game.num_pursuers)
    torch.testing.assert_close(tg.rew_p[live_p], t.rew_p[live_p], rtol=1e-4, atol=1e-5)
    torch.testing.assert_close(tg.obs_p[live_p], t.obs_p[live_p], rtol=1e-4, atol=1e-5)
    torch.testing.assert_close(tg.critic_e[live], t.critic_e[live], rtol=1e-4, atol=1e-5)
    torch.testing.assert_close(tg.effort[live], t.effort[live], rtol=1e-5, atol=1e-6)
    torch.testing.assert_close(tg.forgone[live], t.forgone[live], rtol=1e-5, atol=1e-4)
    torch.testing.assert_close(tg.credit[live], t.credit[live], rtol=1e-5, atol=1e-4)
    if overrides == CHARGE:
        assert (t.forgone[live][:, :-1] > 1.0).all()
    if overrides == CREDIT:  # some pursuers carry an unmatched evader burn, some have matched it all
        assert (t.credit[live][:, :-1] > 0.1).any() and (t.credit[live][:, :-1] == 0.0).any()
    else:
        assert (t.credit == 0.0).all()
    if overrides == CAP:  # pursuers below the cap and beyond it
        spent = t.effort[live][:, :-1]
        assert (spent < 3.0).any() and (spent > 5.0).any()


def test_ended_games_reset_and_terminal_reward(device):
    """Games that end are reset in place (step count 0, fresh closed orbits) with the same cause and reward."""
    game, tg, acts = _pair(device, overrides=["curriculum.enabled=false", "game.horizon=1200.0"], steps_before=1)
    t = _step_both(game, tg, acts, device)
    assert bool((t.done == 1).all()) and bool((tg.done == 1).all())  # time-out after 2 decisions
    torch.testing.assert_close(tg.cause, t.cause)
    torch.testing.assert_close(tg.rew_e, t.rew_e, rtol=1e-4, atol=1e-4)
    torch.testing.assert_close(tg.final_pos, t.final_pos, rtol=2e-6, atol=1e-4)
    assert bool((tg.step_count == 0).all())
    torch.testing.assert_close(tg.vel[..., 1], -2.0 * tg.nm * tg.pos[..., 0])
    s_w, s_t = t.stats.cpu(), tg.stats.cpu()
    torch.testing.assert_close(s_t[:7], s_w[:7])
