"""The sweep's figures: success against env-steps and wall-clock per group of cells
(``curves_<m>.png``, ``ablation_<m>.png``, ``critic2_<m>.png``) and Fig. 12's training
curves (``critic2_train_<m>.png``), each a mean over seeds with a min–max band."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from uavbridge.policies.curves import read_eval_csv, read_run_csv, save_figure
from uavbridge.policies.sweep_store import run_dir_of


def mean_curve(curves: list[dict], key: str, y: str = "success_rate"
               ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None:
    """Mean, min and max of ``y`` over seeds on the x-range all seeds cover (x = ``key``);
    a seed's NaN rows (a column it does not log) are left out."""
    curves = [{key: c[key][ok], y: c[y][ok]} for c in curves if y in c
              for ok in [np.isfinite(c[y])] if ok.any()]
    if not curves:
        return None
    x_end = min(c[key].max() for c in curves)
    xs = np.unique(np.concatenate([c[key][c[key] <= x_end] for c in curves]))
    ys = np.stack([np.interp(xs, c[key], c[y]) for c in curves])
    return xs, ys.mean(0), ys.min(0), ys.max(0)


def plot_groups(groups: dict[str, list[dict]], title: str, path: Path,
                target: float | None, out: Path) -> None:
    """Success vs env-steps and vs wall-clock, one line per group (mean over seeds, band:
    min–max over seeds), from each run's eval.csv (in the sweep folder ``out``)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(1, 2, figsize=(12, 4.2))
    for label, results in groups.items():
        curves = [read_eval_csv(run_dir_of(r, out)) for r in results
                  if r.get("status") == "ok"]
        for a, key, scale in ((ax[0], "env_steps", 1e6), (ax[1], "wall_s", 60.0)):
            mc = mean_curve(curves, key)
            if mc is None:
                continue
            xs, mean, lo, hi = mc
            line, = a.plot(xs / scale, mean, "o-" if len(xs) < 4 else "-", ms=3,
                           label=f"{label} (n={len(curves)})")
            a.fill_between(xs / scale, lo, hi, color=line.get_color(), alpha=0.15)
    for a, xl in ((ax[0], "env-steps (M)"), (ax[1], "wall-clock per cell (min)")):
        if target is not None:
            a.axhline(target, ls="--", c="k", lw=0.8, label=f"paper MCDDPG {target:.2f}")
        a.set(xlabel=xl, ylabel="success rate (periodic eval)", ylim=(0, 1.02))
        a.set_xlim(left=0)
        a.grid(alpha=0.3)
        a.legend(fontsize=8)
    save_figure(fig, title, path)


TRAIN_PANELS = (("critic_loss", "Critic1 TD loss", True),
                ("c2_loss", "Critic2 TD loss (the learned forms)", True),
                ("q_mean", "Critic1 mean Q (replayed actions)", False),
                ("return", "training return per UAV episode", False))
"""Fig. 12's panels from each MCDDPG run's progress.csv: (column, title, log scale)."""


def plot_training(groups: dict[str, list[dict]], title: str, path: Path, out: Path) -> None:
    """Fig. 12 analogue: the critics' losses, Critic1's value and the training return
    against env-steps, one line per group (mean over seeds, band: min–max)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    cols = tuple(c for c, _, _ in TRAIN_PANELS)
    fig, axs = plt.subplots(1, len(TRAIN_PANELS), figsize=(16, 4))
    for i, (label, results) in enumerate(groups.items()):
        curves = [read_run_csv(run_dir_of(r, out), "progress.csv", cols, strict=False)
                  for r in results if r.get("status") == "ok"]
        for a, (col, _, logy) in zip(axs, TRAIN_PANELS):
            mc = mean_curve(curves, "env_steps", col)
            if mc is None:
                continue
            xs, mean, lo, hi = mc
            if logy and (mean <= 0).any():
                continue  # a TD loss is ≥ 0; a non-positive one is not a loss to plot
            a.plot(xs / 1e6, mean, "-", c=f"C{i}", label=f"{label} (n={len(curves)})")
            a.fill_between(xs / 1e6, lo, hi, color=f"C{i}", alpha=0.15)
    for a, (_, name, logy) in zip(axs, TRAIN_PANELS):
        a.set(xlabel="env-steps (M)", title=name)
        if logy:
            a.set_yscale("log")
        a.set_xlim(left=0)
        a.grid(alpha=0.3)
        if a.has_data():
            a.legend(fontsize=8)
        else:
            a.text(0.5, 0.5, "not logged by these forms", ha="center", transform=a.transAxes)
    save_figure(fig, title, path)
