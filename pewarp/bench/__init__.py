"""Benchmarks: the speed of the engine and of training (speed), and how fast a recipe learns (learning)."""
