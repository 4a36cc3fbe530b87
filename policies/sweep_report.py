"""What ``uavbridge compare`` writes from its cells' results: the Table V analogue, the
β ablation, the time to the paper's success, learning curves, and ``results.json``.

Figures are means ± sample standard deviations (n − 1) over the seeds of a group; the step
cost is the mean steps of the successful episodes, so a seed with no success has none (the
table says over how many seeds the cost is averaged when that is fewer than all).
"""

from __future__ import annotations

import math
import time
from pathlib import Path
from typing import Any

import numpy as np

from uavbridge.policies.curves import read_eval_csv
from uavbridge.policies.sweep_store import portable, run_dir_of, write_json
from uavbridge.policies.sweep_plots import plot_groups, plot_training

PAPER_TABLE_V = {
    "isac": {3: (0.43, 172.58)}, "masac": {3: (0.47, 166.29)}, "ippo": {3: (0.50, 106.23)},
    "maddpg": {3: (0.53, 92.79), 4: (0.43, 101.15), 5: (0.26, 148.13)},
    "mappo": {3: (0.90, 70.42), 4: (0.75, 89.56), 5: (0.56, 96.77)},
    "mcddpg": {3: (0.97, 56.30), 4: (0.86, 62.22), 5: (0.73, 75.85)}}
"""The paper's Table V, (success, step cost) per algo and scenario (MADDPG's scenario-5 cost
is printed "14813" there; read as 148.13)."""

PAPER_MCDDPG = {f"{fam}{k}": {"success_rate": sr, "avg_step_cost": c}
                for fam in "sp" for k, (sr, c) in PAPER_TABLE_V["mcddpg"].items()}
"""The paper's MCDDPG row per mission: s3–s5 fly its scenarios with fixed wings, p3–p5 in
its own point-mass world."""

BETA_LABEL = {"ddp": "DDP (Eq. 32)", "0": "0 (no Critic1)", "1": "1 (no Critic2)"}


def beta_label(beta: str) -> str:
    return BETA_LABEL.get(beta, f"fixed {beta}")


# -- numbers ------------------------------------------------------------------------------
def _mean_std(xs: list[float]) -> tuple[float, float] | None:
    if not xs:
        return None
    a = np.asarray(xs, np.float64)
    return float(a.mean()), float(a.std(ddof=1)) if len(a) > 1 else math.nan  # one seed


def group_figures(results: list[dict], planned: int | None = None) -> dict:
    """Mean ± std of held-out success and step cost over the ok results of one group
    (``planned``: its number of cells, those without a result yet included)."""
    ok = [r for r in results if r.get("status") == "ok"]
    succ = [r["heldout"]["success_rate"] for r in ok]
    cost = [r["heldout"]["avg_step_cost"] for r in ok
            if r["heldout"]["avg_step_cost"] is not None]
    return {"seeds": len(ok), "failed": len(results) - len(ok),
            "pending": max(0, (planned or len(results)) - len(results)),
            "success": _mean_std(succ),
            "step_cost": _mean_std(cost), "cost_seeds": len(cost),
            "train_min": _mean_std([r["train_wall_s"] / 60 for r in ok])}


def first_reach(curve: dict[str, np.ndarray], target: float) -> tuple[float, float] | None:
    """(env-steps, wall-clock s) of the first periodic evaluation with success ≥ target."""
    hit = np.flatnonzero(curve["success_rate"] >= target - 1e-12)
    if not len(hit):
        return None
    return float(curve["env_steps"][hit[0]]), float(curve["wall_s"][hit[0]])


def time_to_target(results: list[dict], target: float, out: Path) -> dict:
    reach = [first_reach(read_eval_csv(run_dir_of(r, out)), target)
             for r in results if r.get("status") == "ok"]
    hit = [x for x in reach if x is not None]
    return {"target": target, "seeds": len(reach), "reached": len(hit),
            "env_steps": _mean_std([x[0] for x in hit]), "wall_s": _mean_std([x[1] for x in hit])}


# -- markdown -----------------------------------------------------------------------------
def _pm(ms: tuple[float, float] | None, fmt: str) -> str:
    if ms is None:
        return "n/a"
    return f"{ms[0]:{fmt}} (1 seed)" if math.isnan(ms[1]) else f"{ms[0]:{fmt}} ± {ms[1]:{fmt}}"


def _cost(g: dict) -> str:
    ms = g["step_cost"]
    if ms is None or g["cost_seeds"] == g["seeds"]:
        return _pm(ms, ".1f")
    # fewer seeds with a success than seeds: say over how many, once
    spread = "" if math.isnan(ms[1]) else f" ± {ms[1]:.1f}"
    return f"{ms[0]:.1f}{spread} ({g['cost_seeds']}/{g['seeds']} seeds)"


def _steps(x: float) -> str:
    return f"{x / 1e6:.2f} M" if x >= 1e5 else f"{x:,.0f}"


def figures_table(rows: list[tuple[str, dict[str, dict]]], missions: list[str],
                  first_col: str) -> list[str]:
    """One row per group label, for each mission success and step cost (mean ± std)."""
    head = f"| {first_col} | " + " | ".join(f"{m} success | {m} step cost" for m in missions)
    lines = [head + " |", "|" + " --- |" * (1 + 2 * len(missions))]
    for label, per_m in rows:
        cells = []
        for m in missions:
            g = per_m.get(m)
            if g is None or not g["seeds"]:
                cells += ["—" if g is None else f"failed ({g['failed']})" if g["failed"]
                          else "not run yet", "—"]
                continue
            note = "".join(f" ({g[k]} {w})" for k, w in (("failed", "failed"),
                                                          ("pending", "not run yet")) if g[k])
            cells += [_pm(g["success"], ".3f") + note, _cost(g)]
        lines.append(f"| {label} | " + " | ".join(cells) + " |")
    return lines


def pooled_table(main: dict[str, dict[str, list[dict]]], missions: list[str],
                 algos: list[str]) -> list[str]:
    """The held-out episodes of a group's seeds pooled: success with its 95 % Wilson
    interval, and how the rest ended (collision, out of bounds, timeout)."""
    from uavbridge.sim.rollout import wilson

    lines = ["| mission | algo | episodes | success (95 % CI) | collision | out of bounds "
             "| timeout | step cost |", "|" + " --- |" * 8]
    for m in missions:
        for a in algos:
            hs = [r["heldout"] for r in main[m][a] if r.get("status") == "ok"]
            if not hs:
                continue
            n = sum(h["episodes"] for h in hs)
            k = sum(round(h["success_rate"] * h["episodes"]) for h in hs)

            def rate(key: str) -> str:
                return f"{sum(h.get(key, math.nan) * h['episodes'] for h in hs) / n:.3f}"
            won = [(h["avg_step_cost"], round(h["success_rate"] * h["episodes"]))
                   for h in hs if h["avg_step_cost"] is not None]
            k_cost = sum(w for _, w in won)
            lo, hi = wilson(k, n)
            lines.append(f"| {m} | {a} | {n} | {k / n:.3f} ({lo:.3f}–{hi:.3f}) | "
                         f"{rate('collision_rate')} | {rate('out_of_bounds_rate')} | "
                         f"{rate('timeout_rate')} | "
                         + (f"{sum(c * w for c, w in won) / k_cost:.1f}" if k_cost
                            else "n/a") + " |")
    return lines


def world_text(results: list[dict]) -> str:
    """The world(s) the held-out episodes were flown in (each cell's training world)."""
    from uavbridge.mission import load_mission

    models = {m: load_mission(m).uav.model
              for m in {r.get("args", {}).get("mission") for r in results if r.get("status") == "ok"}
              if m is not None}

    def one(r: dict) -> str:
        w = r.get("eval", {}).get("world")
        if not w:
            return "the realistic randomized vehicle, shield on"  # cells from before
        if models.get(r.get("args", {}).get("mission")) == "point_mass":
            vehicle = "the point mass"  # its one step, whatever the fidelity
        elif w["fidelity"] == "env":
            vehicle = "the ideal step"
        else:
            lead = "auto" if w["lead"] is None else f"{w['lead']} s"
            vehicle = (f"the realistic vehicle, {'nominal' if w['nominal'] else 'randomized'}, "
                       f"lead {lead}")
        return f"{vehicle}, shield {'on' if w['shield'] else 'off'}"
    return "; ".join(dict.fromkeys(one(r) for r in results if r.get("status") == "ok"))


def budget_text(plan: dict) -> str:
    """The sweep's per-cell budget in words."""
    if plan.get("minutes") is not None:
        return f"{plan['minutes']:g} min of wall-clock"
    return f"{plan['env_steps']:,} env-steps"


def paper_rows(missions: list[str], algos: list[str]) -> list[str]:
    """The paper's Table V row of each algo of the sweep that it reports (s3–s5 and p3–p5
    both read its scenarios 3–5)."""
    rows = []
    for a in algos:
        have = PAPER_TABLE_V.get(a, {})
        cells = []
        for m in missions:
            p = have.get(int(m[1])) if len(m) == 2 and m[0] in "sp" and m[1].isdigit() else None
            cells += ["—", "—"] if p is None else [f"{p[0]:.2f}", f"{p[1]:.1f}"]
        if any(c != "—" for c in cells):
            rows.append(f"| {a.upper()} (paper, Table V) | " + " | ".join(cells) + " |")
    return rows


def differs_table(main: dict[str, dict[str, dict]], missions: list[str]) -> list[str]:
    """Ours vs the paper's MCDDPG, per mission."""
    lines = ["| mission | success: ours | paper | ours − paper | step cost: ours | paper "
             "| ours − paper |", "|" + " --- |" * 7]
    for m in missions:
        g, p = main.get("mcddpg", {}).get(m), PAPER_MCDDPG.get(m)
        if g is None or p is None or not g["seeds"]:
            continue
        s, c = g["success"], g["step_cost"]
        lines.append(f"| {m} | {_pm(s, '.3f')} | {p['success_rate']:.2f} | "
                     f"{s[0] - p['success_rate']:+.3f} | {_pm(c, '.1f')} | "
                     f"{p['avg_step_cost']:.1f} | "
                     + ("n/a" if c is None else f"{c[0] - p['avg_step_cost']:+.1f}") + " |")
    return lines if len(lines) > 2 else []


def ttt_table(ttt: dict[str, dict[str, dict]], missions: list[str], algos: list[str]
              ) -> list[str]:
    lines = ["| mission | target (paper MCDDPG success) | algo | seeds reached | env-steps "
             "| wall-clock (min) |", "|" + " --- |" * 6]
    for m in missions:
        for a in algos:
            t = ttt.get(m, {}).get(a)
            if t is None:
                continue
            if not t["seeds"]:
                lines.append(f"| {m} | {t['target']:.2f} | {a} | — | not run yet | — |")
                continue
            if not t["reached"]:
                lines.append(f"| {m} | {t['target']:.2f} | {a} | 0/{t['seeds']} | not reached "
                             "| not reached |")
                continue
            es, ws = t["env_steps"], t["wall_s"]
            one = math.isnan(es[1])
            lines.append(f"| {m} | {t['target']:.2f} | {a} | {t['reached']}/{t['seeds']} | "
                         f"{_steps(es[0])}" + ("" if one else f" ± {_steps(es[1])}") + " | "
                         f"{ws[0] / 60:.1f}" + ("" if one else f" ± {ws[1] / 60:.1f}") + " |")
    return lines


def fastest_lines(main: dict, ttt: dict, missions: list[str]) -> list[str]:
    """Per mission: MCDDPG's time to the paper's success vs the best baseline's (the
    baseline with the highest held-out success at the budget)."""
    out = []
    for m in missions:
        if m not in ttt or "mcddpg" not in ttt[m]:
            continue
        base = [(g["success"][0], a) for a, per in main.items() if a != "mcddpg"
                for mm, g in per.items() if mm == m and g["success"] is not None]

        def say(a: str) -> str:
            t = ttt[m][a]
            if not t["reached"]:
                return f"{a}: not reached (0/{t['seeds']} seeds)"
            return (f"{a}: {_steps(t['env_steps'][0])} env-steps, "
                    f"{t['wall_s'][0] / 60:.1f} min ({t['reached']}/{t['seeds']} seeds)")
        line = f"- {m} (target {ttt[m]['mcddpg']['target']:.2f}): {say('mcddpg')}"
        if base and max(base)[0] > 0:
            best = max(base)[1]
            line += f"; best baseline {say(best)}"
        elif base:  # a tie at zero has no best
            line += "; no baseline had a held-out success"
        out.append(line)
    return out


# -- the whole report ---------------------------------------------------------------------
def write_report(out: Path, plan: dict, results: dict[str, dict], log=print) -> list[Path]:
    """Every file of the report from ``plan`` (what compare built: missions, algos, seeds,
    budget, groups of cell names) and ``results`` (cell name → result)."""
    missions, algos = plan["missions"], plan["algos"]
    written: list[Path] = []

    def res_of(names: list[str]) -> list[dict]:
        return [results[n] for n in names if n in results]

    main = {a: {m: group_figures(res_of(plan["main"][m][a]), len(plan["main"][m][a]))
                for m in missions} for a in algos}
    ttt = {m: {a: time_to_target(res_of(plan["main"][m][a]), PAPER_MCDDPG[m]["success_rate"],
                                 out)
               for a in algos} for m in missions if m in PAPER_MCDDPG}
    head = [f"Budget: {budget_text(plan)} per cell; held-out evaluation: "
            f"{plan['eval_episodes']} episodes, env seed {plan['eval_seed']} (the same "
            f"episodes for every cell), in the world each cell trained in "
            f"({world_text(list(results.values()))}); seeds {', '.join(map(str, plan['seeds']))}; mean ± "
            "std over seeds. Step cost: mean steps of the successful episodes.", ""]
    md = ["# Table V analogue (`uavbridge compare`)", "", *head,
          *figures_table([(a, main[a]) for a in algos], missions, "algo"),
          *paper_rows(missions, list(dict.fromkeys(algos + ["mcddpg"]))), "",
          "## Held-out episodes pooled over seeds", "",
          *pooled_table({m: {a: res_of(plan["main"][m][a]) for a in algos} for m in missions},
                        missions, algos)]
    diff = differs_table(main, missions)
    if diff:
        md += ["", "## MCDDPG: differs from the paper", "", *diff]
    if ttt:
        md += ["", "## Time to the paper's MCDDPG success", "",
               "First periodic evaluation (during training, 200 episodes by default) with "
               "success ≥ the paper's MCDDPG success; mean ± std over the seeds that reached "
               "it. Wall-clock is each cell's own training time.", "",
               *ttt_table(ttt, [m for m in missions if m in ttt], algos), "",
               *fastest_lines(main, ttt, [m for m in missions if m in ttt])]
    if plan.get("settings"):
        md += ["", "Settings: " + ", ".join(f"`{s}`" for s in plan["settings"])]
    (out / "table.md").write_text("\n".join(md) + "\n")
    written.append(out / "table.md")
    def draw(name: str, title: str, m: str, groups: dict[str, list[dict]],
             plot=None) -> None:
        p = out / name
        try:
            if plot is None:
                plot_groups(groups, title, p, PAPER_MCDDPG.get(m, {}).get("success_rate"),
                            out)
            else:
                plot(groups, title, p, out)
            written.append(p)
        except Exception as e:  # a plot must never lose a sweep
            log(f"{p}: not drawn ({e})")

    for m in missions:
        draw(f"curves_{m}.png", f"{m}: success during training ({budget_text(plan)})", m,
             {a: res_of(plan["main"][m][a]) for a in algos})
    abl = None
    if plan.get("ablation"):
        am, betas = plan["ablation_missions"], plan["betas"]
        abl = {b: {m: group_figures(res_of(plan["ablation"][m][b]), len(plan["ablation"][m][b]))
                   for m in am} for b in betas}
        md = ["# MCDDPG β ablation (Fig. 14–15 analogue)", "", *head,
              "β₁ is Critic1's weight in the actor update (β₂ = 1 − β₁).", "",
              *figures_table([(beta_label(b), abl[b]) for b in betas], am, "β₁")]
        (out / "ablation.md").write_text("\n".join(md) + "\n")
        written.append(out / "ablation.md")
        for m in am:
            draw(f"ablation_{m}.png", f"{m}: MCDDPG β ablation", m,
                 {beta_label(b): res_of(plan["ablation"][m][b]) for b in betas})
    c2 = None
    if plan.get("critic2_ablation"):
        c2abl = plan["critic2_ablation"]
        forms = list(dict.fromkeys(c for m in c2abl for c in c2abl[m]))
        c2 = {c: {m: group_figures(res_of(c2abl[m][c]), len(c2abl[m][c]))
                  for m in c2abl if c in c2abl[m]} for c in forms}
        md = ["# MCDDPG Critic2 ablation (Fig. 12–13 analogue)", "", *head,
              "Critic2 in place of the field model: `arima` (a statistical forecast of the "
              "target), `lstm` (a recurrent Q); `docs/mcddpg.md`.", "",
              *figures_table([(c, c2[c]) for c in forms], list(c2abl), "Critic2")]
        (out / "critic2.md").write_text("\n".join(md) + "\n")
        written.append(out / "critic2.md")
        for m in c2abl:
            groups = {c: res_of(names) for c, names in c2abl[m].items()}
            draw(f"critic2_{m}.png", f"{m}: MCDDPG Critic2 ablation", m, groups)
            draw(f"critic2_train_{m}.png", f"{m}: MCDDPG Critic2 ablation, training",
                 m, groups, plot_training)
    write_json(out / "results.json", {
        "created": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
        "plan": plan, "paper_mcddpg": PAPER_MCDDPG, "summary": _jsonable(main),
        "ablation": _jsonable(abl), "critic2_ablation": _jsonable(c2),
        "time_to_target": _jsonable(ttt),
        "cells": [portable(results[n], out) for n in plan["cells"] if n in results]})
    written.insert(1, out / "results.json")
    return written


def _jsonable(x: Any) -> Any:
    if isinstance(x, dict):
        return {k: _jsonable(v) for k, v in x.items()}
    if isinstance(x, tuple):
        return {"mean": _jsonable(x[0]), "std": _jsonable(x[1])}
    if isinstance(x, float) and not math.isfinite(x):
        return None
    return x
