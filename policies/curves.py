"""The learning-curve PNG of a run folder (``progress.csv`` + ``eval.csv``), for every
learner that writes those two logs."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np


def plot_curves(run_dir: Path) -> Path:
    """runs/<name>/learning_curve.png from progress.csv and eval.csv."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    def read(name):
        p = run_dir / name
        if not p.exists():
            return {}
        with p.open() as fh:
            rows = list(csv.DictReader(fh))
        return {k: np.array([float(r[k]) if r[k] not in ("", "None") else np.nan for r in rows])
                for k in (rows[0].keys() if rows else [])}

    pr, ev = read("progress.csv"), read("eval.csv")
    fig, ax = plt.subplots(1, 3, figsize=(14, 4))
    if pr:
        ax[0].plot(pr["env_steps"], pr["success_rate"], label="train (noisy)", alpha=0.5)
        if "beta1" in pr:  # MCDDPG's critic weight; other learners log their own columns
            ax[2].plot(pr["env_steps"], pr["beta1"], label="β₁ (Critic1)")
    if ev:
        ax[0].plot(ev["env_steps"], ev["success_rate"], "o-", label="eval (deterministic)")
        ax[1].plot(ev["env_steps"], ev["avg_step_cost"], "o-", label="eval step cost")
    ax[0].set(xlabel="env-steps", ylabel="success rate", ylim=(0, 1))
    ax[1].set(xlabel="env-steps", ylabel="avg step cost (successful)")
    ax[2].set(xlabel="env-steps", ylabel="β₁", ylim=(0, 1))
    for a in ax:
        a.grid(alpha=0.3)
        if a.get_legend_handles_labels()[0]:  # a learner without β leaves the third empty
            a.legend()
    fig.suptitle(run_dir.name)
    fig.tight_layout()
    out = run_dir / "learning_curve.png"
    fig.savefig(out, dpi=90)
    plt.close(fig)
    return out
