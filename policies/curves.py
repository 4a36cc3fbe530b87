"""A run folder's CSV logs (``progress.csv``, ``eval.csv``) read back, and its
learning-curve PNG, for every learner that writes those two logs."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np


def _or_nan(v: str | None) -> float:
    """A lenient field: empty or missing (``None`` written by an older run) reads as NaN."""
    return float("nan") if v in (None, "", "None") else float(v)


def read_run_csv(run_dir: str | Path, name: str, cols: tuple[str, ...],
                 strict: bool = True) -> dict[str, np.ndarray]:
    """``env_steps`` and ``cols`` of a run's ``name`` (eval.csv, progress.csv), one float
    array each (empty if the file is missing). A row with a field missing or not a number
    is skipped if ``strict``, else that field reads as NaN (a column a learner does not
    log, or an older run's file without it).

    A run continued from its resume.pt redoes the rows logged after that checkpoint: a row
    whose env_steps do not grow drops the earlier rows it replaces."""
    keys = ("env_steps", *cols)
    rows: list[tuple[float, ...]] = []
    try:
        with (Path(run_dir) / name).open() as fh:
            for r in csv.DictReader(fh):
                try:
                    row = (float(r["env_steps"]),
                           *(float(r[k]) if strict else _or_nan(r.get(k)) for k in cols))
                except (KeyError, TypeError, ValueError):
                    continue
                while rows and rows[-1][0] >= row[0]:
                    rows.pop()
                rows.append(row)
    except OSError:
        pass
    a = np.array(rows, np.float64).reshape(-1, len(keys))
    return {k: a[:, i] for i, k in enumerate(keys)}


def read_eval_csv(run_dir: str | Path) -> dict[str, np.ndarray]:
    """env_steps, wall_s, success_rate of a run's periodic evaluations (empty if none)."""
    return read_run_csv(run_dir, "eval.csv", ("wall_s", "success_rate"))


def save_figure(fig, title: str, path: Path) -> None:
    """Title, lay out and write a figure; a half-written file never takes the name."""
    import matplotlib.pyplot as plt

    fig.suptitle(title)
    fig.tight_layout()
    tmp = path.with_name(f".{path.name}.tmp.png")
    fig.savefig(tmp, dpi=90)
    plt.close(fig)
    tmp.replace(path)


def plot_curves(run_dir: Path) -> Path:
    """runs/<name>/learning_curve.png from progress.csv and eval.csv."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    pr = read_run_csv(run_dir, "progress.csv", ("success_rate", "beta1"), strict=False)
    ev = read_run_csv(run_dir, "eval.csv", ("success_rate", "avg_step_cost"), strict=False)
    fig, ax = plt.subplots(1, 3, figsize=(14, 4))
    if pr["env_steps"].size:
        ax[0].plot(pr["env_steps"], pr["success_rate"], label="train (noisy)", alpha=0.5)
        if np.isfinite(pr["beta1"]).any():  # MCDDPG's critic weight; others leave it empty
            ax[2].plot(pr["env_steps"], pr["beta1"], label="β₁ (Critic1)")
    if ev["env_steps"].size:
        ax[0].plot(ev["env_steps"], ev["success_rate"], "o-", label="eval (deterministic)")
        ax[1].plot(ev["env_steps"], ev["avg_step_cost"], "o-", label="eval step cost")
    ax[0].set(xlabel="env-steps", ylabel="success rate", ylim=(0, 1))
    ax[1].set(xlabel="env-steps", ylabel="avg step cost (successful)")
    ax[2].set(xlabel="env-steps", ylabel="β₁", ylim=(0, 1))
    for a in ax:
        a.grid(alpha=0.3)
        if a.get_legend_handles_labels()[0]:  # a learner without β leaves the third empty
            a.legend()
    out = run_dir / "learning_curve.png"
    save_figure(fig, run_dir.name, out)
    return out
