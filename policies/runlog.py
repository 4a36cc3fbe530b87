"""What every learner's training run shares: its folder and CSV logs, episode statistics,
the budget, the progress bar, and the periodic deterministic evaluation that picks the
shipped checkpoint. A learner file (``mcddpg.py``, ``mappo.py``, …) keeps only its own
networks, buffer use and update rule, so every algorithm is logged, selected and
checkpointed the same way — which is what makes ``uavbridge compare`` a fair comparison.

Run folder ``runs/<mission>-<algo>-<tag>-s<seed>-<UTC time>/``:

* ``args.json`` — the learner's ``Args`` plus ``"algo"`` (what ``train --resume`` reads);
* ``progress.csv`` — every ``log_every_s``: :data:`PROG_COLS` + the learner's own columns;
* ``eval.csv`` — every ``eval_every_s``: :data:`EVAL_COLS` (200 episodes, env seed
  ``10 000 + seed``, deterministic actor);
* ``policy.pt`` (unless ``out`` names another file), ``resume.pt``, ``final_actor.pt``,
  ``learning_curve.png``.

Model selection (the same for every algorithm): the shipped actor is the one of the
evaluation with the highest ``success_rate − 0.001 · avg_step_cost`` (a failed-only
evaluation counts a step cost of 200).
"""

from __future__ import annotations

import csv
import json
import math
import time
from dataclasses import asdict
from pathlib import Path
from typing import Any, Callable

import numpy as np
import torch
from torch import nn

from uavbridge.mission import Mission
from uavbridge.policies.checkpoint import checkpoint_meta, git_revision, save_checkpoint
from uavbridge.policies.curves import plot_curves
from uavbridge.policies.evaluation import eval_figures, torch_policy
from uavbridge.policies.nets import actor_net
from uavbridge.seeds import TRAIN_EVAL_SEED_OFFSET
from uavbridge.sim.obs_spec import OBS_DIM

PROG_COLS = ["env_steps", "wall_s", "env_steps_per_s", "updates", "episodes", "success_rate",
             "return", "ep_len"]
EVAL_COLS = ["env_steps", "wall_s", "episodes", "success_rate", "ci_low", "ci_high",
             "avg_step_cost", "mean_steps", "collision_rate", "out_of_bounds_rate",
             "timeout_rate", "beta1"]


def selection_score(figs: dict) -> float:
    cost = figs["avg_step_cost"] if figs["avg_step_cost"] is not None else 200.0
    return figs["success_rate"] - 0.001 * cost


class EpisodeStats:
    """Per-env running returns and the episodes ended since the last CSV row."""

    def __init__(self, num_envs: int):
        self.ep_ret = np.zeros(num_envs, np.float64)
        self.win = {"succ": 0, "eps": 0, "ret": 0.0, "len": 0.0}
        self.recent = {"succ": math.nan, "ret": math.nan, "len": math.nan}

    def record(self, rew: np.ndarray, done: np.ndarray, info: dict) -> int:
        """Add one vectorized step (``rew`` [E, N]); returns the number of episodes ended."""
        self.ep_ret += rew.mean(axis=1)
        if not done.any():
            return 0
        d = np.flatnonzero(done)
        self.win["eps"] += len(d)
        self.win["succ"] += int(info["success"][d].sum())
        self.win["ret"] += float(self.ep_ret[d].sum())
        self.win["len"] += float(info["steps"][d].sum())
        self.ep_ret[d] = 0.0
        return len(d)

    def take_window(self) -> dict:
        """Success rate, mean return and length over the window (the last values if no
        episode ended since), then start a new window."""
        w = self.win
        if w["eps"]:
            self.recent = {"succ": w["succ"] / w["eps"], "ret": w["ret"] / w["eps"],
                           "len": w["len"] / w["eps"]}
        self.win = {"succ": 0, "eps": 0, "ret": 0.0, "len": 0.0}
        return dict(self.recent)


class Run:
    """One training run: folder, counters, budget, logs, evaluation and checkpoints.

    ``counters`` is a plain dict saved in ``resume.pt``; a learner may keep its own running
    values in it too (they round-trip with the rest).
    """

    def __init__(self, algo: str, args: Any, mission: Mission, num_envs: int, tag: str = "",
                 extra_prog_cols: tuple[str, ...] = (), log: Callable[..., Any] = print):
        self.algo, self.args, self.mission, self.log = algo, args, mission, log
        # the code this process runs: HEAD may move on while it trains
        self.git_rev = git_revision()
        self.prog_cols = PROG_COLS + [c for c in extra_prog_cols if c not in PROG_COLS]
        self.stats = EpisodeStats(num_envs)
        self.counters: dict[str, Any] = {
            "env_steps": 0, "updates": 0, "episodes": 0, "wall": 0.0,
            "best_score": -math.inf, "best_eval": None,
            "last_eval_wall": 0.0, "last_ckpt_wall": 0.0, "last_log_wall": 0.0}
        self.best_actor: dict | None = None
        if args.resume:
            self.dir = Path(args.resume)
        else:
            stamp = time.strftime("%Y%m%d-%H%M%S", time.gmtime())
            name = "-".join(x for x in (mission.name, algo, tag, f"s{args.seed}", stamp) if x)
            self.dir = Path(args.run_dir or f"runs/{name}")
            self.dir.mkdir(parents=True, exist_ok=True)
            for f in ("progress.csv", "eval.csv"):
                (self.dir / f).unlink(missing_ok=True)
            (self.dir / "args.json").write_text(json.dumps({**asdict(args), "algo": algo},
                                                           indent=1))
        # never a shipped file by default: the policy lives with its run
        self.out = Path(args.out) if args.out else self.dir / "policy.pt"
        self.budget_steps = args.env_steps if args.env_steps is not None else math.inf
        self.budget_wall = args.minutes * 60.0 if args.minutes is not None else math.inf
        self._t0 = 0.0
        self._sps_mark = (0, 0.0)
        self.bar = None

    # -- resume ------------------------------------------------------------------------
    def state_dict(self) -> dict:
        return {"counters": dict(self.counters), "win": dict(self.stats.win),
                "ep_ret": torch.from_numpy(self.stats.ep_ret.copy()),
                "best_actor": self.best_actor}

    def load_state_dict(self, R: dict) -> None:
        self.counters.update(R["counters"])
        self.stats.win.update(R["win"])
        self.stats.ep_ret = R["ep_ret"].numpy().astype(np.float64)
        self.best_actor = R["best_actor"]

    # -- the loop ----------------------------------------------------------------------
    def start(self) -> None:
        """Start the wall clock (continuing a resumed run's) and the progress bar."""
        c = self.counters
        self._t0 = time.perf_counter() - c["wall"]
        self._sps_mark = (c["env_steps"], c["wall"])
        if self.args.progress:
            from tqdm import tqdm
            self.bar = tqdm(total=self.args.env_steps, initial=c["env_steps"], unit="step",
                            unit_scale=True, dynamic_ncols=True,
                            desc=f"{self.algo} {self.mission.name}")

    def running(self) -> bool:
        c = self.counters
        return c["env_steps"] < self.budget_steps and c["wall"] < self.budget_wall

    def fraction(self) -> float:
        """How far along the budget is, 0…1 (the further of env-steps and wall-clock)."""
        c = self.counters
        return min(1.0, max(c["env_steps"] / self.budget_steps, c["wall"] / self.budget_wall))

    def advance(self, env_steps: int) -> None:
        """Count ``env_steps`` more and read the clock."""
        c = self.counters
        c["env_steps"] += env_steps
        c["wall"] = time.perf_counter() - self._t0
        if self.bar is not None:
            self.bar.update(env_steps)

    def csv_row(self, name: str, cols: list[str], row: dict) -> None:
        p = self.dir / name
        new = not p.exists()
        with p.open("a", newline="") as fh:
            w = csv.writer(fh)
            if new:
                w.writerow(cols)
            w.writerow([row.get(k, "") for k in cols])

    def maybe_log(self, extra: Callable[[], dict] | None = None,
                  postfix: Callable[[], str] | None = None) -> None:
        """A progress.csv row every ``log_every_s`` (``extra()``: the learner's columns)."""
        c = self.counters
        if c["wall"] - c["last_log_wall"] < self.args.log_every_s:
            return
        sps = (c["env_steps"] - self._sps_mark[0]) / max(c["wall"] - self._sps_mark[1], 1e-9)
        self._sps_mark = (c["env_steps"], c["wall"])
        w = self.stats.take_window()
        row = {"env_steps": c["env_steps"], "wall_s": round(c["wall"], 2),
               "env_steps_per_s": round(sps, 1), "updates": c["updates"],
               "episodes": c["episodes"], "success_rate": w["succ"], "return": w["ret"],
               "ep_len": w["len"], **(extra() if extra else {})}
        self.csv_row("progress.csv", self.prog_cols, row)
        c["last_log_wall"] = c["wall"]
        if self.bar is not None:
            self.bar.set_postfix_str(f"{sps:,.0f} st/s eps {c['episodes']} succ "
                                     f"{w['succ']:.2f} ret {w['ret']:.2f}"
                                     + (f" {postfix()}" if postfix else ""))

    def maybe_eval(self, actor: nn.Module, device: torch.device, learning: bool,
                   beta1: float | None = None) -> dict | None:
        """Evaluate every ``eval_every_s`` once ``learning`` (and always at the budget's
        end); the best evaluation's actor is written to ``self.out`` at once."""
        c = self.counters
        if not learning or (c["wall"] - c["last_eval_wall"] < self.args.eval_every_s
                            and self.running()):
            return None
        from uavbridge.policies.learner import env_world
        from uavbridge.sim.rollout import evaluate
        was_training = actor.training
        actor.eval()
        seed = TRAIN_EVAL_SEED_OFFSET + self.args.seed
        res = evaluate(self.mission, torch_policy(actor, device), self.args.eval_episodes,
                       seed, max_envs=min(self.args.eval_episodes, 1024),
                       **env_world(self.args))
        actor.train(was_training)
        figs = eval_figures(res)
        c["last_eval_wall"] = c["wall"]
        self.csv_row("eval.csv", EVAL_COLS, {
            "env_steps": c["env_steps"], "wall_s": round(c["wall"], 2),
            "episodes": figs["episodes"], "success_rate": figs["success_rate"],
            "ci_low": figs["success_ci95"][0], "ci_high": figs["success_ci95"][1],
            "avg_step_cost": figs["avg_step_cost"], "mean_steps": figs["mean_steps"],
            "collision_rate": figs["collision_rate"],
            "out_of_bounds_rate": figs["out_of_bounds_rate"],
            "timeout_rate": figs["timeout_rate"], "beta1": "" if beta1 is None else beta1})
        score = selection_score(figs)
        if score > c["best_score"]:
            c["best_score"] = score
            c["best_eval"] = {**figs, "env_steps": c["env_steps"], "wall_time_s": c["wall"],
                              "eval_seed": seed}
            self.best_actor = {k: v.detach().cpu().clone() for k, v in actor.state_dict().items()}
            self.write_policy(self.best_actor, c["best_eval"])
        if self.bar is not None:
            cost = figs["avg_step_cost"]
            self.bar.write(f"eval @ {c['env_steps']:,} env-steps ({c['wall'] / 60:.1f} min): "
                           f"success {figs['success_rate']:.3f} step cost "
                           f"{'n/a' if cost is None else round(cost, 1)}"
                           + ("" if beta1 is None else f" β₁ {beta1:.2f}"))
        return figs

    def write_policy(self, actor_state: dict, figures: dict | None) -> None:
        hidden = list(self.args.actor_hidden)
        frame = getattr(self.args, "actor_frame", "world")
        with torch.random.fork_rng(devices=[]):  # a fresh net's init must not move the
            tmp = actor_net(hidden, frame)        # learner's random stream (exact resume)
        tmp.load_state_dict(actor_state)
        meta = checkpoint_meta(self.mission, self.algo, asdict(self.args),
                               [OBS_DIM, *hidden, 2], self.counters["env_steps"],
                               self.counters["wall"], figures, git_rev=self.git_rev,
                               actor_frame=frame)
        save_checkpoint(self.out, tmp, meta)

    def maybe_checkpoint(self, write_resume: Callable[[], None]) -> None:
        c = self.counters
        if c["wall"] - c["last_ckpt_wall"] >= self.args.checkpoint_every_s and self.running():
            write_resume()
            c["last_ckpt_wall"] = c["wall"]

    def save_resume(self, R: dict) -> None:
        """``resume.pt`` atomically (a kill mid-write keeps the previous one)."""
        tmp = self.dir / "resume.pt.tmp"
        torch.save(R, tmp)
        tmp.replace(self.dir / "resume.pt")

    def finish(self, actor: nn.Module, write_resume: Callable[[], None], **extra) -> dict:
        """Close the bar, write resume.pt, final_actor.pt and the curve; the summary."""
        if self.bar is not None:
            self.bar.close()
        write_resume()
        if self.best_actor is None:  # budget ended before learning started: ship what we have
            self.best_actor = {k: v.detach().cpu().clone() for k, v in actor.state_dict().items()}
            self.write_policy(self.best_actor, None)
        torch.save({k: v.detach().cpu() for k, v in actor.state_dict().items()},
                   self.dir / "final_actor.pt")
        try:
            plot_curves(self.dir)
        except Exception as e:  # a plot must never lose a finished run
            self.log(f"learning curve not drawn: {e}")
        c = self.counters
        return {"algo": self.algo, "run_dir": str(self.dir), "out": str(self.out),
                "env_steps": c["env_steps"], "updates": c["updates"],
                "episodes": c["episodes"], "wall_s": c["wall"], "best_eval": c["best_eval"],
                **extra}
