"""SAC (skrl) for one side of the self-play game, behind the calls the runner makes of RSL-RL's PPO.

``train.algo: sac`` (``train/run.py --algo sac``) trains both sides with skrl's Soft Actor-Critic
(``skrl.agents.torch.sac.SAC``: twin Q critics, Polyak target critics, a learned entropy
coefficient). pewarp does not implement SAC: it builds skrl's agent, its models and its replay
memory, and drives skrl's agent API itself (``act``, ``record_transition``, ``update``) instead of
an skrl trainer or env wrapper, because the engine steps both sides of one batch of games at once
and the self-play runner owns the loop (schedule, opponent pool, anchors, curriculum,
checkpoints, TensorBoard). ``SACLearner`` answers the same calls as RSL-RL's PPO object there:

- ``act(obs)`` samples actions for the G x agents rows (the observation group ``policy``; the
  critics see the group ``critic``, skrl's "states": the same asymmetric critic as PPO's);
- ``process_env_step(obs, rewards, dones, extras)`` stores the transitions in skrl's replay memory
  (every game end is a termination, the t_f time-out included: DESIGN.md, "Game end");
- ``update()`` runs ``round(sac.gradient_steps x train.num_steps_per_env)`` gradient steps after each
  rollout (the runner collects its rollouts in ``torch.inference_mode``, where no gradient step can
  run; off-policy, the order does not change what SAC learns from), and returns the losses;
- ``get_policy()`` is the ``SACActor``: the module the opponent pool snapshots, the frozen
  opponent plays, evaluation loads and export writes (TorchScript/ONNX of its deterministic action);
- ``save()``/``load()`` hold everything but the replay memory (see ``SACLearner.save``).

The actor: an MLP of ``policy.hidden_dims`` and ``policy.activation`` (the PPO actor's sizes, so
that both methods are compared at one network size) giving the mean u of a Gaussian with a
state-independent log standard deviation (initially ``log(policy.init_std)``), squashed by tanh:
a = tanh(u), log pi(a) = log N(u) - sum log(1 - tanh(u)^2), the policy of the SAC paper
(Haarnoja et al. 2018, Appendix C); evaluation and export play tanh(mean). It is an skrl ``Model``
with this ``act`` of its own, not skrl's ``GaussianMixin``, whose samples are an unbounded Gaussian:
with it (measured on orbit_2v1 pursuers against a still evader) the standard deviation grew, the
mean saturated in one fixed direction and the pursuers flew thousands of km away, since the
critics extrapolate to actions far outside the [-1, 1] box they were trained on. With
``policy.obs_normalization``, skrl's ``RunningStandardScaler`` normalizes the actor's and the
critics' inputs (it learns from the sampled batches, as skrl does). skrl is an optional dependency
(``pip install "pewarp[sac]"``); this module imports it only where a SAC learner or actor is built.
"""

from __future__ import annotations

import math

import torch
from torch import nn
from tensordict import TensorDict

from pewarp.config import ConfigError
from pewarp.rl.exported import ExportedActor

INSTALL_HINT = 'pip install "pewarp[sac]" (or pip install "skrl>=2.1,<3")'
SAC_TRACKED = {  # skrl's tracked value -> the name of the runner's Loss/<name> scalar
    "Loss / Policy loss": "policy",
    "Loss / Critic loss": "critic",
    "Loss / Entropy loss": "entropy",
    "Coefficient / Entropy coefficient": "alpha",
    "Q-network / Q1 (mean)": "q_mean",
}
LOG_STD_MIN, LOG_STD_MAX = -20.0, 2.0  # skrl's GaussianMixin's defaults
# what save() keeps of skrl's checkpoint modules ("policy" and "observation_preprocessor" are inside the actor)
_AGENT_MODULES = ("critic_1", "critic_2", "target_critic_1", "target_critic_2", "policy_optimizer", "critic_optimizer",
                  "entropy_optimizer", "state_preprocessor")


def algo_of(cfg: dict) -> str:
    """The learner of a resolved config (``train.algo``; a config written before the key existed: ppo)."""
    return str(cfg.get("train", {}).get("algo", "ppo"))


def _skrl():
    try:
        import skrl  # noqa: F401
        from skrl.agents.torch.sac import SAC, SAC_CFG
        from skrl.memories.torch import RandomMemory
        from skrl.models.torch import DeterministicMixin, Model
        from skrl.resources.preprocessors.torch import RunningStandardScaler
    except ImportError as e:
        raise ConfigError(f"train.algo sac needs skrl, which is not installed ({e}): {INSTALL_HINT}") from e
    return SAC, SAC_CFG, RandomMemory, DeterministicMixin, Model, RunningStandardScaler


def _spaces(obs_dim: int, critic_dim: int):
    import gymnasium

    inf = float("inf")
    return (gymnasium.spaces.Box(-inf, inf, (obs_dim,)), gymnasium.spaces.Box(-inf, inf, (critic_dim,)),
            gymnasium.spaces.Box(-1.0, 1.0, (3,)))


# ---------------------------------------------------------------------------------------------------- the actor
class SACActor(nn.Module):
    """One side's SAC policy as pewarp uses actors: ``actor(obs TensorDict)`` -> [rows, 3] actions tanh(mean)
    (``stochastic_output=True``: tanh of a sample of the Gaussian, as in training).

    ``mlp`` (the pre-tanh mean) and ``log_std`` are the parameters skrl's policy model trains (the
    same tensors); ``obs_normalizer`` is the agent's running scaler (or the identity). ``as_jit`` and
    ``as_onnx`` give the deterministic action as plain modules of float32 [batch, obs_dim], the
    scaler baked in, for ``pewarp.export``.
    """

    def __init__(self, obs_dim: int, hidden_dims, activation: str, init_std: float,
                 obs_normalizer: nn.Module | None = None):
        from rsl_rl.modules import MLP

        super().__init__()
        self.obs_dim = int(obs_dim)
        self.mlp = MLP(self.obs_dim, 3, list(hidden_dims), activation)
        self.log_std = nn.Parameter(torch.full((3,), math.log(float(init_std))))
        self.obs_normalizer = obs_normalizer if obs_normalizer is not None else nn.Identity()

    def mean_action(self, x: torch.Tensor) -> torch.Tensor:
        return torch.tanh(self.mlp(self.obs_normalizer(x)))

    def forward(self, obs: TensorDict, stochastic_output: bool = False) -> torch.Tensor:
        u = self.mlp(self.obs_normalizer(obs["policy"]))
        if stochastic_output:
            u = u + self.output_std * torch.randn_like(u)
        return torch.tanh(u)

    @property
    def output_std(self) -> torch.Tensor:
        """The standard deviation of the Gaussian before the tanh (log std clipped to [LOG_STD_MIN, LOG_STD_MAX])."""
        return self.log_std.clamp(LOG_STD_MIN, LOG_STD_MAX).exp()

    def export_module(self) -> nn.Module:
        return _ExportedSACActor(self)

    def as_jit(self) -> nn.Module:
        return self.export_module()

    def as_onnx(self, verbose: bool = False) -> nn.Module:
        return self.export_module()


class _ExportedSACActor(ExportedActor):
    """The deterministic SAC action for TorchScript and ONNX: x float32 [batch, obs_dim] -> [batch, 3]. skrl's
    ``RunningStandardScaler`` (clamp((x - mean) / (sqrt(var) + eps), -clip, clip)) is copied into buffers."""

    def __init__(self, actor: SACActor):
        import copy

        super().__init__(actor.obs_dim)
        self.mlp = copy.deepcopy(actor.mlp).cpu().eval()
        norm = actor.obs_normalizer
        D = actor.obs_dim
        if hasattr(norm, "running_mean"):
            mean = norm.running_mean.detach().float().cpu()
            std = torch.sqrt(norm.running_variance.detach().float().cpu()) + float(norm.epsilon)
            clip = float(norm.clip_threshold)
        else:
            mean, std, clip = torch.zeros(D), torch.ones(D), float("inf")
        self.register_buffer("mean", mean.reshape(D).clone())
        self.register_buffer("std", std.reshape(D).clone())
        self.clip = clip

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return torch.tanh(self.mlp(torch.clamp((x - self.mean) / self.std, min=-self.clip, max=self.clip)))


def make_actor(cfg: dict, obs_dim: int, device: str = "cpu") -> SACActor:
    """A SAC actor of a config's policy section (with skrl's scaler where ``policy.obs_normalization``)."""
    pol = cfg["policy"]
    norm = None
    if pol["obs_normalization"]:
        *_, RunningStandardScaler = _skrl()
        norm = RunningStandardScaler(obs_dim, device=device)
    actor = SACActor(obs_dim, pol["hidden_dims"], pol["activation"], pol["init_std"], norm).to(device)
    from pewarp.rl.ppo import scale_output_layer

    scale_output_layer(actor, float(pol["output_gain"]))
    return actor


# ---------------------------------------------------------------------------------------------------- the learner
class SACLearner:
    """skrl's SAC agent for one side (``TeamVecEnv``), with the runner's PPO-shaped calls (module docstring)."""

    def __init__(self, env, cfg: dict, device: str):
        SAC, SAC_CFG, RandomMemory, DeterministicMixin, Model, RunningStandardScaler = _skrl()
        from rsl_rl.modules import MLP
        from skrl.agents.torch import ExperimentCfg

        sac, pol = cfg["sac"], cfg["policy"]
        obs = env.get_observations()
        obs_dim, critic_dim = int(obs["policy"].shape[1]), int(obs["critic"].shape[1])
        obs_space, state_space, action_space = _spaces(obs_dim, critic_dim)
        self.num_envs = env.num_envs
        self.device = device
        self.steps_per_rollout = int(cfg["train"]["num_steps_per_env"])
        self.gradient_steps = float(sac["gradient_steps"])
        self.batch_size = int(sac["batch_size"])
        self.actor = make_actor(cfg, obs_dim, device)  # its scaler is replaced by the agent's below
        actor = self.actor

        class Policy(Model):
            """The tanh-squashed Gaussian policy over the actor's MLP and log std (the same parameters), with the
            outputs skrl's SAC reads: actions, and "log_prob" [rows, 1] of them (module docstring)."""

            def __init__(self):
                Model.__init__(self, observation_space=obs_space, state_space=state_space, action_space=action_space,
                               device=device)
                self.mlp, self.log_std = actor.mlp, actor.log_std

            def compute(self, inputs, role=""):
                u = self.mlp(inputs["observations"])
                return u, {"log_std": self.log_std.clamp(LOG_STD_MIN, LOG_STD_MAX).expand_as(u)}

            def act(self, inputs, role=""):
                mean, out = self.compute(inputs, role)
                dist = torch.distributions.Normal(mean, out["log_std"].exp(), validate_args=False)
                u = dist.rsample()
                # log(1 - tanh(u)^2) = 2 (log 2 - u - softplus(-2 u)), stable for large |u|
                log_det = 2.0 * (math.log(2.0) - u - nn.functional.softplus(-2.0 * u))
                out["log_prob"] = (dist.log_prob(u) - log_det).sum(dim=-1, keepdim=True)
                out["mean_actions"] = torch.tanh(mean)
                return torch.tanh(u), out

        class Critic(DeterministicMixin, Model):
            """Q(critic observation, action), an MLP of the policy's sizes."""

            def __init__(self):
                Model.__init__(self, observation_space=obs_space, state_space=state_space, action_space=action_space,
                               device=device)
                DeterministicMixin.__init__(self, clip_actions=False)
                self.net = MLP(critic_dim + 3, 1, list(pol["hidden_dims"]), pol["activation"])

            def compute(self, inputs, role=""):
                return self.net(torch.cat([inputs["states"], inputs["taken_actions"]], dim=-1)), {}

        models = {"policy": Policy(), "critic_1": Critic(), "critic_2": Critic(), "target_critic_1": Critic(),
                  "target_critic_2": Critic()}
        for m in models.values():
            m.to(device)
        # the replay memory: the last sac.buffer_decisions decisions of every row
        self.memory = RandomMemory(memory_size=int(sac["buffer_decisions"]), num_envs=self.num_envs, device=device,
                                   replacement=True)
        scaler = {}
        if pol["obs_normalization"]:
            scaler = {"observation_preprocessor": RunningStandardScaler,
                      "observation_preprocessor_kwargs": {"size": obs_space, "device": device},
                      "state_preprocessor": RunningStandardScaler,
                      "state_preprocessor_kwargs": {"size": state_space, "device": device}}
        agent_cfg = SAC_CFG(
            gradient_steps=1, batch_size=self.batch_size, discount_factor=float(sac["gamma"]), polyak=float(sac["tau"]),
            learning_rate=(float(sac["actor_learning_rate"]), float(sac["critic_learning_rate"]),
                           float(sac["alpha_learning_rate"])),
            random_timesteps=0, learning_starts=0, grad_norm_clip=float(sac["max_grad_norm"]), learn_entropy=True,
            initial_entropy_value=float(sac["initial_alpha"]), target_entropy=float(sac["target_entropy"]),
            # no skrl TensorBoard writer and no skrl checkpoints: the runner writes both
            experiment=ExperimentCfg(write_interval=0, checkpoint_interval=0), **scaler)
        self.agent = SAC(models=models, memory=self.memory, observation_space=obs_space, state_space=state_space,
                         action_space=action_space, device=device, cfg=agent_cfg)
        self.agent.init()
        self.agent.enable_training_mode(True)  # record_transition stores only in training mode
        if pol["obs_normalization"]:  # the actor normalizes with the agent's own (learning) scaler
            self.actor.obs_normalizer = self.agent.checkpoint_modules["observation_preprocessor"]
        self.decisions = 0  # env steps recorded
        self.updates = 0  # gradient steps done
        self._last: tuple | None = None

    # ------------------------------------------------------------------ what the runner calls
    @property
    def learning_rate(self) -> float:
        return float(self.agent.policy_optimizer.param_groups[0]["lr"])

    def get_policy(self) -> SACActor:
        return self.actor

    def act(self, obs: TensorDict) -> torch.Tensor:
        o, s = obs["policy"], obs["critic"]
        actions, _ = self.agent.act(o, s, timestep=self.decisions, timesteps=0)
        self._last = (o, s, actions)
        return actions

    def process_env_step(self, obs: TensorDict, rewards: torch.Tensor, dones: torch.Tensor, extras: dict) -> None:
        """Store the transitions of the last ``act``. After a game end the engine has already reset the game,
        so ``obs`` is the next game's first observation: SAC never bootstraps through a termination, and every
        game end is one (``extras["time_outs"]`` is all false), so it is never used there."""
        o, s, a = self._last
        done = dones.reshape(-1, 1).bool()
        self.agent.record_transition(
            observations=o, states=s, actions=a, rewards=rewards.reshape(-1, 1).float(),
            next_observations=obs["policy"], next_states=obs["critic"], terminated=done,
            truncated=extras["time_outs"].reshape(-1, 1).bool(), infos=None, timestep=self.decisions, timesteps=0)
        self.decisions += 1
        self._last = None

    def compute_returns(self, obs: TensorDict) -> None:
        """Nothing to do: SAC bootstraps from its critics at every gradient step."""

    def train_mode(self) -> None:
        """Nothing to do: ``update`` switches skrl's models to training mode and back, as skrl's agent does."""

    def update(self) -> dict[str, float]:
        """``round(sac.gradient_steps x train.num_steps_per_env)`` gradient steps (none while the memory holds fewer
        than ``sac.batch_size`` transitions); the losses of the last one (tracking every step would read the
        device after each gradient step)."""
        n = max(1, round(self.gradient_steps * self.steps_per_rollout))
        if len(self.memory) < self.batch_size:
            return {}
        agent = self.agent
        agent.enable_models_training_mode(True)
        try:
            if n > 1:
                agent.cfg.gradient_steps = n - 1
                agent.update(timestep=self.decisions, timesteps=0)
            agent.cfg.gradient_steps = 1
            agent.write_interval = 1  # skrl tracks its losses only while it would write them
            agent.tracking_data.clear()
            agent.update(timestep=self.decisions, timesteps=0)
        finally:
            agent.write_interval = 0
            agent.enable_models_training_mode(False)
        self.updates += n
        out = {name: float(agent.tracking_data[k][-1]) for k, name in SAC_TRACKED.items() if agent.tracking_data.get(k)}
        agent.tracking_data.clear()
        return out

    # ------------------------------------------------------------------ checkpoints
    def save(self) -> dict:
        """The actor (pool, evaluation and export read ``actor_state_dict``, as of a PPO checkpoint), skrl's critics,
        target critics, optimizers and critic scaler, the entropy coefficient (skrl's own checkpoint omits it: only
        its optimizer is a checkpoint module) and the counters. Not the replay memory (rows x
        ``sac.buffer_decisions`` transitions, hundreds of MB for a GPU batch): a resumed run refills it, and its
        gradient steps start once it holds ``sac.batch_size`` transitions."""
        agent = self.agent
        out = {"actor_state_dict": self.actor.state_dict(), "decisions": self.decisions, "updates": self.updates,
               "log_entropy_coefficient": agent.log_entropy_coefficient.detach().clone()}
        for name in _AGENT_MODULES:
            module = agent.checkpoint_modules.get(name)
            if module is not None:
                out[name] = module.state_dict()
        return out

    def load(self, state: dict, load_cfg=None, strict: bool = True) -> None:
        """Restore ``save()``'s state (KeyError, RuntimeError, ... for one that does not fit: the runner names the
        file)."""
        agent = self.agent
        self.actor.load_state_dict(state["actor_state_dict"], strict=strict)
        for name in _AGENT_MODULES:
            module = agent.checkpoint_modules.get(name)
            if module is not None:
                module.load_state_dict(state[name])
        with torch.no_grad():
            agent.log_entropy_coefficient.copy_(state["log_entropy_coefficient"].to(agent.log_entropy_coefficient))
        agent._entropy_coefficient = torch.exp(agent.log_entropy_coefficient.detach())  # as skrl's update sets it
        self.decisions, self.updates = int(state["decisions"]), int(state["updates"])


def build_sac(env, cfg: dict, device: str) -> SACLearner:
    """A skrl SAC learner for one side (``TeamVecEnv``)."""
    return SACLearner(env, cfg, device)
