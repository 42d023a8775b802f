"""skrl's PPO, written as skrl's own example, learns the orbit_2v1 pursuers through skrl's gymnasium wrapper.

The example is skrl 2.x's ``examples/gymnasium/torch_gymnasium_pendulum_ppo.py`` (PPO on a continuous-control
Gymnasium vector env), as written: its Gaussian policy (64-64 ReLU, tanh mean, a state-independent log std starting
at 0) and deterministic value model, ``RandomMemory`` of 1024 rollouts, its ``PPO_CFG`` settings (10 epochs of 32
mini-batches, gamma 0.9, lr 1e-3 with ``KLAdaptiveLR``, ``RunningStandardScaler`` for the observations and the
values, the example's clips and loss scales) and a ``SequentialTrainer`` with default settings but the timesteps,
headless (as the example runs it) and no closing at exit (skrl's atexit hook would log to pytest's closed capture
streams; the test closes the env). The rest is the example's but for the environment (``OneSideVectorEnv`` of the
pursuers against ref:idle a quarter of the way through the curriculum, ``wrap_env(env, wrapper="gymnasium")``), the
mean's range (``tanh`` for our ``Box(-1, 1)``, where Pendulum's ``2 * tanh`` is for its ``Box(-2, 2)``), the number of
timesteps and the experiment directory. (skrl 2.x names the observations' scaler ``observation_preprocessor``; its
``state_preprocessor`` scales the env's ``state()``, None here.)
"""

from __future__ import annotations

import pytest
import torch
import torch.nn as nn

pytest.importorskip("skrl")
pytest.importorskip("gymnasium")

from _helpers import still_evader_capture_rate  # noqa: E402
from skrl.agents.torch.ppo import PPO, PPO_CFG  # noqa: E402
from skrl.envs.wrappers.torch import wrap_env  # noqa: E402
from skrl.memories.torch import RandomMemory  # noqa: E402
from skrl.models.torch import DeterministicMixin, GaussianMixin, Model  # noqa: E402
from skrl.resources.preprocessors.torch import RunningStandardScaler  # noqa: E402
from skrl.resources.schedulers.torch import KLAdaptiveLR  # noqa: E402
from skrl.trainers.torch import SequentialTrainer  # noqa: E402
from skrl.utils import set_seed  # noqa: E402

from pewarp.interop import OneSideVectorEnv  # noqa: E402

SEED = 0
TIMESTEPS = 6144  # 6 PPO updates of 1024 rollouts x 128 pursuer rows


class Policy(GaussianMixin, Model):
    def __init__(self, observation_space, state_space, action_space, device, clip_actions=False, clip_log_std=True,
                 min_log_std=-20, max_log_std=2, reduction="sum"):
        Model.__init__(self, observation_space=observation_space, state_space=state_space, action_space=action_space,
                       device=device)
        GaussianMixin.__init__(self, clip_actions=clip_actions, clip_log_std=clip_log_std, min_log_std=min_log_std,
                               max_log_std=max_log_std, reduction=reduction)
        self.net = nn.Sequential(nn.Linear(self.num_observations, 64), nn.ReLU(), nn.Linear(64, 64), nn.ReLU(),
                                 nn.Linear(64, self.num_actions), nn.Tanh())
        self.log_std_parameter = nn.Parameter(torch.zeros(self.num_actions))

    def compute(self, inputs, role):
        # the pursuers' action_space is -1 to 1 (Pendulum-v1's is -2 to 2: the example's 2 * tanh)
        return self.net(inputs["observations"]), {"log_std": self.log_std_parameter}


class Value(DeterministicMixin, Model):
    def __init__(self, observation_space, state_space, action_space, device):
        Model.__init__(self, observation_space=observation_space, state_space=state_space, action_space=action_space,
                       device=device)
        DeterministicMixin.__init__(self)
        self.net = nn.Sequential(nn.Linear(self.num_observations, 64), nn.ReLU(), nn.Linear(64, 64), nn.ReLU(),
                                 nn.Linear(64, 1))

    def compute(self, inputs, role):
        return self.net(inputs["observations"]), {}


def test_skrl_ppo_example_learns_to_capture_a_still_evader(tmp_path):
    """skrl's PPO example (module doc), 64 games (128 pursuer rows sharing one policy), skrl's ``set_seed(0)``,
    trained for 6144 timesteps (6 updates): it learns. The agent's deterministic action (skrl's evaluation action:
    the policy's mean on the scaled observation), scored over the first 256 pursuer rows whose game ended against
    ref:idle at progress 0.25, captures at least 90% of them, more than pursuers that do not thrust (under 60%) and
    the same agent before training. Measured on the 2-core CPU (OMP_NUM_THREADS=1, beside another job): zero thrust
    40%, before 13% (seed 1: 62%), after 100% for seeds 0 and 1; seeds 0 to 3 were already at 100% after 4096
    timesteps (about 32 s of training), seed 0 at 56% after 3072. The test about 75 s (48 s of it training)."""
    set_seed(SEED)
    env = OneSideVectorEnv("orbit_2v1", side="pursuer", opponent="ref:idle", num_games=64, cone="curriculum")
    env.game.curriculum.set_progress(0.25)
    env = wrap_env(env, wrapper="gymnasium")
    device = env.device

    memory = RandomMemory(memory_size=1024, num_envs=env.num_envs, device=device)
    models = {"policy": Policy(env.observation_space, env.state_space, env.action_space, device),
              "value": Value(env.observation_space, env.state_space, env.action_space, device)}

    cfg = PPO_CFG()
    cfg.rollouts = 1024  # memory_size
    cfg.learning_epochs = 10
    cfg.mini_batches = 32
    cfg.discount_factor = 0.9
    cfg.gae_lambda = 0.95
    cfg.learning_rate = 1e-3
    cfg.learning_rate_scheduler = KLAdaptiveLR
    cfg.learning_rate_scheduler_kwargs = {"kl_threshold": 0.008}
    cfg.grad_norm_clip = 0.5
    cfg.ratio_clip = 0.2
    cfg.value_clip = 0.2
    cfg.entropy_loss_scale = 0.0
    cfg.value_loss_scale = 0.5
    cfg.kl_threshold = 0
    cfg.observation_preprocessor = RunningStandardScaler
    cfg.observation_preprocessor_kwargs = {"size": env.observation_space, "device": device}
    cfg.value_preprocessor = RunningStandardScaler
    cfg.value_preprocessor_kwargs = {"size": 1, "device": device}
    cfg.experiment.write_interval = "auto"
    cfg.experiment.checkpoint_interval = "auto"
    cfg.experiment.directory = str(tmp_path)

    agent = PPO(models=models, memory=memory, cfg=cfg, observation_space=env.observation_space,
                state_space=env.state_space, action_space=env.action_space, device=device)
    # close_environment_at_exit=False: skrl's atexit hook would log to pytest's closed capture streams; closed below
    trainer = SequentialTrainer(cfg={"timesteps": TIMESTEPS, "headless": True, "close_environment_at_exit": False},
                                env=env, agents=agent)

    def actor(obs):
        _, outputs = agent.act(obs, None, timestep=0, timesteps=TIMESTEPS)
        return outputs["mean_actions"]

    def capture_rate():
        agent.enable_training_mode(False)
        return still_evader_capture_rate(actor)

    still = still_evader_capture_rate(lambda obs: torch.zeros(obs.shape[0], 3))
    before = capture_rate()
    trainer.train()
    after = capture_rate()
    env.close()
    assert still < 0.6 and after >= 0.9 and after > max(still, before), (still, before, after)
