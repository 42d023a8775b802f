"""Game kernels shared by every domain: capture cone, rewards, constraints, resets, observations."""
