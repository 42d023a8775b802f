"""RSL-RL PPO for one side of a game: the runner configuration of a task, the learner, its actor's initial scale."""

from __future__ import annotations

import contextlib
import copy
import io

import torch
from rsl_rl.algorithms import PPO

from pewarp.rl.residual import ResidualMLPModel
from pewarp.rl.vecenv import TeamVecEnv


def rsl_train_cfg(cfg: dict, side: str, multi_gpu: dict | None = None) -> dict:
    """The RSL-RL runner configuration (one plain dict) of a task's ``side``: PPO, actor and critic; ``multi_gpu`` is
    RSL-RL's multi-GPU configuration (``distributed.multi_gpu_cfg()``: global_rank, local_rank, world_size), None
    alone. The pursuers' actor is the residual one (``pewarp.rl.residual``) when ``policy.residual_scale`` > 0."""
    pol = cfg["policy"]
    ppo = {k: v for k, v in cfg["ppo"].items() if k != "reward_scale"}  # reward_scale is applied by the runner
    mlp = {"class_name": "MLPModel", "hidden_dims": list(pol["hidden_dims"]), "activation": pol["activation"],
           "obs_normalization": pol["obs_normalization"]}
    actor = {**mlp, "distribution_cfg": {"class_name": "GaussianDistribution", "init_std": pol["init_std"]}}
    if side == "pursuer" and pol["residual_scale"] > 0:
        actor.update(class_name=ResidualMLPModel, task_cfg=cfg, residual_scale=pol["residual_scale"])
    return {
        "num_steps_per_env": cfg["train"]["num_steps_per_env"],
        "obs_groups": {"actor": ["policy"], "critic": ["critic"]},
        "algorithm": {"class_name": "PPO", **ppo},
        "actor": actor,
        "critic": dict(mlp),
        "multi_gpu": None if multi_gpu is None else dict(multi_gpu),
    }


def build_ppo(env: TeamVecEnv, cfg: dict, device: str, multi_gpu: dict | None = None) -> PPO:
    """An RSL-RL PPO learner for one side (each gets its own deep copy of the config); with ``multi_gpu`` its
    updates average the gradients over the ranks of the process group."""
    with contextlib.redirect_stdout(io.StringIO()):  # construct_algorithm prints the models
        train_cfg = copy.deepcopy(rsl_train_cfg(cfg, env.side, multi_gpu))
        alg = PPO.construct_algorithm(env.get_observations(), env, train_cfg, device)
    scale_output_layer(alg.get_policy(), float(cfg["policy"]["output_gain"]))
    return alg


def scale_output_layer(actor: torch.nn.Module, gain: float) -> None:
    """Scale the initial weights of the actor's last linear layer by ``gain`` and zero its bias.

    With a small gain an untrained policy's mean action is almost zero whatever it observes: its
    first games are noise around standing still, instead of a fixed push in some arbitrary direction
    (which, for a self-play opponent, is an evader that flies off and is never caught). The advice
    of Andrychowicz et al. (2021), "What matters in on-policy RL", is 0.01. A gain of 1 keeps
    PyTorch's initialization as it is.
    """
    if gain == 1.0:
        return
    last = [m for m in actor.mlp.modules() if isinstance(m, torch.nn.Linear)][-1]
    with torch.no_grad():
        last.weight.mul_(gain)
        last.bias.zero_()
