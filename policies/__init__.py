"""Learning algorithms and the shipped policy checkpoints."""
