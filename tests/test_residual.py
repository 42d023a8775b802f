"""The residual pursuer (policy.residual_scale): the scripted law plus a bounded learned correction, the same module
in the learner, the batched pool, the rebuilt checkpoint and the exported files."""

from __future__ import annotations

import json
import os

import pytest
import torch
from rsl_rl.models import MLPModel

from pewarp import export as E
from pewarp.checkpoint import actor_from_checkpoint, frozen, load_checkpoint
from pewarp.config import ConfigError, load_task
from pewarp.opponents import make_reference
from pewarp.rl.residual import ResidualMLPModel
from pewarp.selfplay.runner import SelfPlayRunner
from pewarp.selfplay.stacked import SlotPolicy, slot_rows

S = 0.3
TINY = ["policy.hidden_dims=[16,8]", "train.num_steps_per_env=4", "ppo.num_mini_batches=1", "ppo.num_learning_epochs=1",
        "selfplay.imitation_iterations=1", "selfplay.warmup_iterations=1", f"policy.residual_scale={S}"]
QUIET = {"print_fn": lambda *a, **k: None}


def runner(run_dir=None, games=16):
    return SelfPlayRunner(load_task("drone_2v1_obstacles", TINY), run_dir, "cpu", num_games=games, seed=2, **QUIET)


def teacher(cfg):
    """The law the task names (selfplay.imitation_teacher: guidance(mates=true)), made independently of the actor."""
    assert cfg["selfplay"]["imitation_teacher"] == "guidance(mates=true)"
    return make_reference("guidance", "pursuer", cfg, mates=True)


def played_obs(r, steps=30):
    """Pursuer observations of games played some way in (the pursuers off their starts, spheres nearby)."""
    env = r.envs["pursuer"]
    law = teacher(r.cfg)
    for _ in range(steps):
        obs, *_ = env.step(law(env.get_observations()))
    return env.get_observations()


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    run_dir = str(tmp_path_factory.mktemp("res") / "r")
    r = runner(run_dir)
    r.write_config()
    r.learn(phases=2, iterations=1)
    r.close()
    return r, run_dir


def test_only_the_pursuers_actor_is_residual_and_it_starts_as_the_law():
    r = runner()
    assert isinstance(r.algs["pursuer"].get_policy(), ResidualMLPModel)
    ev = r.algs["evader"].get_policy()
    assert type(ev) is MLPModel
    early = played_obs(r, steps=5)  # still closing in at full command
    obs = torch.cat([early, played_obs(r, steps=25)])  # and 30 steps in, spheres nearby, the law's command gentler
    with torch.inference_mode():
        got = r.algs["pursuer"].get_policy()(obs)
        want = teacher(r.cfg)(obs)
    assert want.abs().max() > 0.5  # the law commands something
    # the output layer's initial gain (0.01) leaves the correction far inside its bound
    torch.testing.assert_close(got, want, atol=0.05 * S, rtol=0)


def test_the_learned_part_moves_the_mean_at_most_the_scale_per_axis():
    r = runner()
    actor = frozen(r.algs["pursuer"].get_policy())
    with torch.no_grad():
        for p in actor.mlp.parameters():
            p.copy_(torch.randn_like(p) * 30.0)  # a correction saturated in every direction
    obs = played_obs(r)
    with torch.inference_mode():
        d = actor(obs) - teacher(r.cfg)(obs)
    assert d.abs().max() <= S + 1e-6
    assert d.abs().max() > 0.95 * S  # the bound is reached, not a smaller one


def test_pool_slots_of_residual_members_equal_each_members_own_actor():
    r = runner()
    acts = []
    for j in range(3):
        a = frozen(r.algs["pursuer"].get_policy())
        with torch.no_grad():
            for p in a.mlp.parameters():
                p.copy_(torch.randn_like(p) * 0.5)
            a.obs_normalizer._mean.normal_()
            a.obs_normalizer._std.uniform_(0.5, 2.0)
        acts.append(a)
    obs = played_obs(r, 10)
    games = torch.tensor([g for g in range(16) if g % 4 != 0])  # games 0, 4, 8, 12 are an anchor's
    owner = [1, 0, 2, 1]
    rows = slot_rows(games, len(owner), 2)
    pol = SlotPolicy(acts[0], [a.state_dict() for a in acts], owner, rows)
    with torch.inference_mode():
        got = pol(obs)
        for s, j in enumerate(owner):
            rr = rows[s][rows[s] >= 0]
            torch.testing.assert_close(got[rr], acts[j](obs[rr]), rtol=1e-5, atol=1e-6)
    held = torch.zeros(obs.batch_size[0], dtype=torch.bool)
    held[rows[rows >= 0]] = True
    assert torch.all(got[~held] == 0)


def test_checkpoint_and_export_rebuild_the_residual_actor(trained, tmp_path):
    r, run_dir = trained
    ckpt = load_checkpoint(run_dir)
    actor = actor_from_checkpoint(ckpt, "pursuer")
    assert isinstance(actor, ResidualMLPModel) and actor.residual_scale == S
    assert type(actor_from_checkpoint(ckpt, "evader")) is MLPModel
    obs = played_obs(runner(), 20)
    with torch.inference_mode():
        torch.testing.assert_close(actor(obs), r.algs["pursuer"].get_policy()(obs), rtol=0, atol=0)
    folders = E.export_run(run_dir, str(tmp_path / "x"))
    with open(os.path.join(folders["pursuer"], "policy.json")) as f:
        parity = json.load(f)["parity"]
    # the law was traced on 3 rows; the files reproduce the actor on 256 others
    assert parity["samples"] == 256 and parity["torchscript"] <= 1e-5
    assert parity["onnx"] is None or parity["onnx"] <= 1e-5
    jit = torch.jit.load(os.path.join(folders["pursuer"], "policy.pt"))
    with torch.inference_mode():
        torch.testing.assert_close(jit(obs["policy"]), actor(obs), rtol=0, atol=1e-5)


@pytest.mark.parametrize("override, message", [
    (["policy.residual_scale=-0.1"], r"key 'policy.residual_scale'"),
    (["policy.residual_scale=0.2", "train.algo=sac"], r"key 'policy.residual_scale': the residual actor is an RSL-RL PPO"),
])
def test_bad_residual_settings_name_the_key(override, message):
    with pytest.raises(ConfigError, match=message):
        load_task("drone_2v1_obstacles", override)
