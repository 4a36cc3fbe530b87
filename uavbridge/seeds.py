"""The env seeds that name episode sets, so every command and tool draws the same ones."""

HELD_OUT_SEED = 7
"""The held-out episode set: used by neither training nor model selection; every published
figure (``eval``, ``compare``'s held-out table, bench/) is measured on it."""

VALIDATION_SEED = 8
"""The validation set: chooses between finished runs (which one ships) without touching
the held-out set."""

TRAIN_EVAL_SEED_OFFSET = 10_000
"""Periodic evaluation during training uses env seed ``TRAIN_EVAL_SEED_OFFSET + train
seed``: episodes no training env draws."""
