"""Run a policy for a fixed set of episodes and measure it (used by ``sim`` and ``eval``).

The episode set is fixed by (mission, seed, count): ``E = min(count, max_envs)`` envs run
side by side and episode ``r·E + e`` is env ``e``'s ``r``-th episode. The same arguments
give the same episodes and the same figures, whatever else ran before.

Metrics: *success rate* with a 95 % Wilson interval; *average step cost* as the paper
uses it — steps to complete, over successful episodes (``avg_step_cost``), and over all
episodes with failures counted at their length (``mean_steps``); collision and
out-of-bounds rates: the share of episodes with a collision / a UAV out of bounds (under
``rewards.on_failure: end`` that is the share ending in one). With the safety shield on
(the default): how often it changed a setpoint (``shield_rate``, fraction of UAV-decisions
of the counted episodes) and by how much when it did (mean |Δψ| in degrees, mean |Δv| in
m/s).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import asdict, dataclass, field

import numpy as np
from uavbridge.sim.env import UavEnv
from uavbridge.sim.vehicle import S_X, S_Y

from uavbridge.mission import Mission

MAX_ENVS = 1024
"""Envs ``evaluate`` runs side by side (at most)."""


def episode_slot(i: int, episodes: int, max_envs: int = MAX_ENVS) -> tuple[int, int]:
    """Episode ``i`` of the set of ``episodes`` → (env index, that env's episode number):
    the world of ``evaluate(…, episodes, seed)``'s episode ``i`` is
    ``rng.episode_key(seed, env, number)`` (the SITL's scenario reset draws it)."""
    E = min(episodes, max_envs)
    return i % E, i // E


Policy = Callable[[np.ndarray, UavEnv], np.ndarray]
"""``policy(obs[E, N, O], env) -> actions[E, N, 2]``; may read ``env.force``."""


@dataclass
class Trajectory:
    """One episode of env 0, for drawing: positions per step."""

    uav: list[np.ndarray] = field(default_factory=list)   # each [N, 2]
    tgt: list[np.ndarray] = field(default_factory=list)   # each [T, 2]
    obstacles: np.ndarray | None = None                   # [M, 3] present ones
    success: bool = False


@dataclass
class EvalResult:
    episodes: int
    success_rate: float
    success_ci95: tuple[float, float]
    avg_step_cost: float | None
    mean_steps: float
    collision_rate: float
    out_of_bounds_rate: float
    timeout_rate: float
    shield: bool = True
    shield_rate: float = 0.0
    shield_dpsi_deg: float | None = None
    shield_dv_mps: float | None = None
    trajectory: Trajectory | None = None

    def summary(self) -> dict:
        d = asdict(self)
        d.pop("trajectory")
        return d

    def text(self, title: str) -> str:
        """The human-readable report of ``sim`` and ``eval``."""
        lo, hi = self.success_ci95
        cost = f"{self.avg_step_cost:.1f}" if self.avg_step_cost is not None else "n/a"
        return (f"{title}\n"
                f"  success rate   {self.success_rate:.3f}  (95% CI {lo:.3f}–{hi:.3f})\n"
                f"  avg step cost  {cost}  (successful episodes; all: {self.mean_steps:.1f})\n"
                f"  collisions     {self.collision_rate:.3f}   out of bounds "
                f"{self.out_of_bounds_rate:.3f}   timeouts {self.timeout_rate:.3f}\n"
                f"  shield         {self.shield_text()}")

    def shield_text(self) -> str:
        return shield_line(self.shield, self.shield_rate, self.shield_dpsi_deg,
                           self.shield_dv_mps)


def shield_line(on: bool, rate: float, dpsi_deg: float | None, dv_mps: float | None) -> str:
    """How often and how much the shield intervened, in words (eval, sim, fly reports)."""
    if not on:
        return "off"
    if dpsi_deg is None or dv_mps is None:
        return "on, never intervened"
    return (f"on, intervened in {100 * rate:.2f}% of UAV-decisions; when it did, "
            f"mean |Δψ| {dpsi_deg:.1f}°, mean |Δv| {dv_mps:.2f} m/s")


def shield_figures(decisions: int, active: int, dpsi: float, dv: float,
                   metres_per_unit: float) -> dict:
    """The shield's fields of :class:`EvalResult` from its counts: UAV-decisions, those it
    changed, and the sums of |Δψ| (rad) and |Δv| (u/s) over those."""
    return {"shield_rate": active / decisions if decisions else 0.0,
            "shield_dpsi_deg": math.degrees(dpsi / active) if active else None,
            "shield_dv_mps": dv / active * metres_per_unit if active else None}


def wilson(k: int, n: int, z: float = 1.96) -> tuple[float, float]:
    if n == 0:
        return (0.0, 1.0)
    p = k / n
    den = 1 + z * z / n
    c = (p + z * z / (2 * n)) / den
    h = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / den
    return (max(0.0, c - h), min(1.0, c + h))


def random_policy(seed: int) -> Policy:
    rng = np.random.default_rng(seed)

    def act(obs: np.ndarray, env: UavEnv) -> np.ndarray:
        return rng.uniform(-1, 1, (env.num_envs, env.num_uavs, 2)).astype(np.float32)
    return act


def apf_policy(obs: np.ndarray, env: UavEnv) -> np.ndarray:
    from uavbridge.sim.apf import apf_action
    return apf_action(env.force)


apf_policy.needs_force = True  # type: ignore[attr-defined]  # evaluate() turns the force on


def evaluate(mission: Mission, policy: Policy, episodes: int, seed: int,
             max_envs: int = MAX_ENVS, record: bool = False,
             progress: Callable[[int], None] | None = None,
             with_force: bool | None = None, fidelity: str = "real",
             nominal: bool = False, shield: bool = True,
             lead: float | None = None, speed: str = "ground") -> EvalResult:
    """``with_force``: compute ``env.force`` (default: when the policy has a true
    ``needs_force`` attribute, as :func:`apf_policy` does; others step faster without).
    ``fidelity`` / ``nominal``: the env's vehicle (:class:`~uavbridge.sim.env.UavEnv`).
    ``shield``: the safety shield between policy and vehicles (``sim/shield.py``);
    ``lead``: the observation's lead (``UavEnv``; ``None``: the mission's expected delays);
    ``speed``: what the action's speed means on the realistic vehicle (``UavEnv``)."""
    if with_force is None:
        with_force = bool(getattr(policy, "needs_force", False))
    if episodes < 1:
        raise ValueError("episodes must be ≥ 1")
    E = min(episodes, max_envs)
    rounds = math.ceil(episodes / E)
    env = UavEnv(mission, num_envs=E, seed=seed, with_force=with_force, fidelity=fidelity,
                 nominal=nominal, shield=shield, lead=lead, speed=speed)
    done_count = np.zeros(E, np.int64)
    slot = np.arange(E)
    decisions, active, dpsi, dv = 0, 0, 0.0, 0.0  # the shield's, over counted episodes
    hit = np.zeros((E, 2), bool)  # a collision / out of bounds so far in env e's episode
    # per (round, env): success, collision, out, truncated, steps
    res = np.zeros((rounds, E, 5), np.int64)
    obs = env.obs
    traj, cur = None, Trajectory() if record else None

    def snap(t: Trajectory) -> None:
        t.uav.append(env.uav[0, :, [S_X, S_Y]].T.copy())
        t.tgt.append(env.tgt[0, :, [S_X, S_Y]].T.copy())

    if cur is not None:
        cur.obstacles = env.obst[0][env.obst_ok[0]].copy()
        snap(cur)
    finished = 0
    while finished < episodes:
        act = policy(obs, env)
        counted = (done_count < rounds) & (done_count * E + slot < episodes)
        obs, _, done, info = env.step(act)
        if shield:
            on = info["shield_active"][counted]
            decisions += on.size
            active += int(on.sum())
            dpsi += float(info["shield_dpsi"][counted].sum())
            dv += float(info["shield_dv"][counted].sum())
        hit[:, 0] |= info["collision"]
        hit[:, 1] |= info["out_of_bounds"]
        if cur is not None:
            if done[0]:
                # the env reset already: the final positions are not observable any
                # more, the last recorded step stands for them
                cur.success = bool(info["success"][0])
                if done_count[0] < rounds:
                    traj = cur
                cur = Trajectory(obstacles=env.obst[0][env.obst_ok[0]].copy())
            snap(cur)
        if not done.any():
            continue
        for e in np.flatnonzero(done):
            r = done_count[e]
            if r < rounds and r * E + e < episodes:
                res[r, e] = (info["success"][e], hit[e, 0], hit[e, 1], info["truncated"][e],
                             info["steps"][e])
                finished += 1
                if progress is not None:
                    progress(1)
            done_count[e] += 1
            hit[e] = False
    flat = res.reshape(-1, 5)[:episodes]
    n = len(flat)
    succ = flat[:, 0].astype(bool)
    k = int(succ.sum())
    return EvalResult(
        episodes=n, success_rate=k / n, success_ci95=wilson(k, n),
        avg_step_cost=float(flat[succ, 4].mean()) if k else None,
        mean_steps=float(flat[:, 4].mean()),
        collision_rate=float(flat[:, 1].mean()), out_of_bounds_rate=float(flat[:, 2].mean()),
        timeout_rate=float(flat[:, 3].mean()), shield=shield,
        **shield_figures(decisions, active, dpsi, dv, mission.world.metres_per_unit),
        trajectory=traj)
