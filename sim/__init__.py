"""Simulation: the shared vehicle model, the observation spec and the vectorized env."""
