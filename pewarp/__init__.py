"""pewarp: batched multi-agent pursuit-evasion games in NVIDIA Warp, trained by self-play PPO (RSL-RL)."""

__version__ = "0.1.0"
