"""The residual pursuer: a scripted law plus a bounded learned correction, as one RSL-RL actor.

With ``policy.residual_scale`` s > 0 the pursuers' actor is ``ResidualMLPModel``: its action distribution is a
Gaussian around ``teacher(o) + s * tanh(mlp(normalize(o)))``, where ``teacher`` is ``selfplay.imitation_teacher`` (a
scripted pursuer of ``pewarp.opponents`` that reads the raw policy observation o alone) and ``mlp`` is the MLP of
an ordinary ``MLPModel``. PPO learns the MLP (its log-probabilities are those of the whole action, the teacher
being a deterministic function of the observation), so the learned part moves the mean command at most s per axis
from the law's (residual policy learning: Silver et al. 2018, Johannink et al. 2019). With the
output layer's small initial gain the untrained actor flies the teacher.

Why: learned drone pursuers among obstacles were beaten by fresh evaders far more often than the law they were
cloned from (tasks/drone_2v1_obstacles.yaml, policy.residual_scale): a residual can only add to the law's play
what its correction buys, within a bound, instead of replacing it.

Every consumer of an actor sees the same module: the learner (``pewarp.rl.ppo``), the frozen actors rebuilt from
checkpoints (``pewarp.checkpoint``), the batched pool (``pewarp.selfplay.stacked`` adds the teacher after the
batched MLP) and export (``as_jit`` / ``as_onnx`` carry the teacher, traced).
"""

from __future__ import annotations

import copy
import warnings

import torch
from rsl_rl.models import MLPModel
from torch import nn

from pewarp.rl.exported import ExportedActor


def residual_mean(teacher_action: torch.Tensor, mlp_out: torch.Tensor, scale: float) -> torch.Tensor:
    """The residual actor's mean action: the law's plus ``scale`` times the bounded MLP output (the one definition,
    which the learner, the batched pool and the exported files use)."""
    return teacher_action + scale * torch.tanh(mlp_out)


class TeacherModule(nn.Module):
    """A scripted pursuer (``obs -> actions``) as a module without parameters, acting on the raw policy observation."""

    def __init__(self, task_cfg: dict):
        super().__init__()
        from pewarp.opponents import imitation_teacher

        self.law = imitation_teacher(task_cfg)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.law(x)


class ResidualMLPModel(MLPModel):
    """RSL-RL's ``MLPModel`` whose output (the distribution's input) is ``teacher(o) + residual_scale * tanh(mlp(...))``
    (see the module doc). ``task_cfg``: the task's config, which names the teacher and its game."""

    def __init__(self, obs, obs_groups, obs_set, output_dim, task_cfg: dict, residual_scale: float, **kwargs):
        super().__init__(obs, obs_groups, obs_set, output_dim, **kwargs)
        if obs_groups[obs_set] != ["policy"]:
            raise ValueError(f"ResidualMLPModel acts on the policy observation group alone, not {obs_groups[obs_set]}")
        self.teacher = TeacherModule(task_cfg)
        self.residual_scale = float(residual_scale)

    def forward(self, obs, masks=None, hidden_state=None, stochastic_output: bool = False) -> torch.Tensor:
        raw = self.mlp(self.get_latent(obs, masks, hidden_state))
        out = residual_mean(self.teacher(obs["policy"]), raw, self.residual_scale)
        if stochastic_output:
            self.distribution.update(out)
            return self.distribution.sample()
        return self.distribution.deterministic_output(out)

    def as_jit(self) -> nn.Module:
        return _ExportResidual(self)

    def as_onnx(self, verbose: bool) -> nn.Module:
        return _ExportResidual(self, trace=False)


class _ExportResidual(ExportedActor):
    """The deterministic residual actor on a pre-concatenated observation, for TorchScript (the teacher traced: a
    scripted law is Python over tensor ops, which ``torch.jit.script`` cannot compile) and ONNX (torch.export; its
    dummy input has 3 rows, as 1 row would make torch.export specialize the law's batch size to it)."""

    def __init__(self, model: ResidualMLPModel, trace: bool = True):
        super().__init__(model.obs_dim, dummy_rows=3)
        self.obs_normalizer = copy.deepcopy(model.obs_normalizer)
        self.mlp = copy.deepcopy(model.mlp)
        self.deterministic_output = model.distribution.as_deterministic_output_module()
        self.scale = model.residual_scale
        teacher = copy.deepcopy(model.teacher).eval()
        if trace:  # on 3 rows: the parity check at another batch size shows that no size was baked in
            example = torch.zeros(3, model.obs_dim)
            with torch.no_grad(), warnings.catch_warnings():
                warnings.simplefilter("ignore", torch.jit.TracerWarning)  # the law's width check, a constant here
                teacher = torch.jit.trace(teacher, example, check_trace=False)
        self.teacher = teacher

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        out = residual_mean(self.teacher(x), self.mlp(self.obs_normalizer(x)), self.scale)
        return self.deterministic_output(out)
