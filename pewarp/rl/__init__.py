"""RSL-RL adapters: each side of the game seen as an ``rsl_rl.env.VecEnv``."""
