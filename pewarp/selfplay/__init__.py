"""Self-play: opponent pools, the alternating / simultaneous PPO runner, checkpoints."""
