"""What an actor's export module shows ``pewarp.export``: a deterministic ``forward(x)`` on the pre-concatenated
policy observation [batch, obs_dim] -> [batch, 3], and the names, dummy input and ``reset`` that TorchScript and
ONNX export read (as RSL-RL's own export modules have them)."""

from __future__ import annotations

import torch
from torch import nn


class ExportedActor(nn.Module):
    """Base of the export modules of actors that RSL-RL's ``as_jit`` / ``as_onnx`` do not cover (SAC's, the residual
    pursuer's). ``input_size``: the observation width; ``dummy_rows``: the batch of the dummy input."""

    __jit_unused_properties__ = ["input_names", "output_names"]
    is_recurrent = False

    def __init__(self, input_size: int, dummy_rows: int = 1):
        super().__init__()
        self.input_size = int(input_size)
        self.dummy_rows = int(dummy_rows)

    @torch.jit.export
    def reset(self) -> None:
        pass

    def get_dummy_inputs(self) -> tuple[torch.Tensor]:
        return (torch.zeros(self.dummy_rows, self.input_size),)

    @property
    def input_names(self) -> list[str]:
        return ["obs"]

    @property
    def output_names(self) -> list[str]:
        return ["actions"]
