"""pewarp: batched multi-agent pursuit-evasion games in NVIDIA Warp, trained by self-play PPO (RSL-RL)."""

import os

# OpenMP threads without work sleep instead of spinning (read when torch loads its OpenMP runtime, so pewarp is
# imported first): a spinning thread holds a core that a second job on the machine needs (docs/training.md,
# "Small runs and threads"). A value the user sets is kept.
os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")

__version__ = "0.1.0"
