"""The paper's Table I on our env: how complex each agent's replay data is (``uavbridge analyze``).

Roll a policy out in :class:`~uavbridge.sim.env.UavEnv` and keep, from one random step of
each episode, what a replay buffer would hold for each agent (``docs/results.md``, "Data
complexity (Table I)"):

- a UAV's *replay record*: its observation (``sim/obs_spec.py``) and its action;
- a UAV's *own data*: its own state (x, y, cos ψ, sin ψ, speed of ``UavEnv.state()``) and
  its action — what it does, without what it sees of the target;
- a target's data: its state in ``UavEnv.state()`` (x, y, vx, vy).

Then the differential entropy of each UAV's replay record and of each target's data, and
the mutual information between each UAV's own data and each target's data. Not the
observation: it holds the target's offset next to the UAV's own position, so the target's
state is a function of it and the true MI is infinite (the estimate only grows with N).

Columns with an atom — one value in more than ``MAX_ATOM_SHARE`` of the rows (and in more
than ``K``): constants, absent slots, counts such as ``rank`` or ``hold``, a speed pinned
at its limit — are left out: a density does not exist there and a k-NN estimate would
fall without bound as samples grow (a few ties, a target at its region's edge, hardly move
it). Each kept column is standardised per agent (zero mean, unit variance), so a DE is in
nats of standardised data: at most 1.419 per dimension (independent Gaussians), lower the
more structure the data has (in tens of dimensions from thousands of samples the estimate
is biased and can pass that bound). The true MI ignores any scaling, but the KSG
estimate's joint max norm weighs X's units against Y's, so MI too sees standardised data.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from uavbridge.errors import UserError
from uavbridge.knn_info import entropy, mutual_information
from uavbridge.mission import Mission
from uavbridge.sim.env import UavEnv
from uavbridge.sim.obs_spec import field_names

K = 3
"""Neighbours of the k-NN estimators (Kraskov et al. use 2–4)."""
MAX_ATOM_SHARE = 0.01
MAX_ENVS = 256

PAPER_TABLE_I = {  # (UAVs, targets) → the paper's dimension, DE, MI
    (3, 1): {"dim": 12, "de": 0.450, "mi": 0.725},
    (6, 2): {"dim": 28, "de": 0.643, "mi": 0.607},
    (9, 3): {"dim": 40, "de": 0.855, "mi": 0.479},
}


@dataclass
class Samples:
    """One step per episode, every array [episodes, agents, columns]."""

    replay: np.ndarray   # observation, action
    own: np.ndarray      # own state (5), action
    target: np.ndarray   # target state (4)


def collect(mission: Mission, policy: Callable, episodes: int, seed: int) -> Samples:
    """One step drawn uniformly from each of ``episodes`` episodes, after the first step
    (``min(episodes, MAX_ENVS)`` envs side by side, env ``e`` running episodes ``e``,
    ``e + E``, …). One per episode so that samples are independent, as k-NN estimators
    assume: consecutive steps are nearly equal, and neighbours in time would measure the
    trajectory, not the data."""
    E = min(episodes, MAX_ENVS)
    # the paper's world: the ideal step (the observation is then the true state, as the own
    # record is) and the policy's own actions (no shield)
    env = UavEnv(mission, num_envs=E, seed=seed, fidelity="env", shield=False,
                 with_force=bool(getattr(policy, "needs_force", False)))
    N, T = env.num_uavs, env.num_targets
    rng = np.random.default_rng(seed)
    quota = np.array([len(range(e, episodes, E)) for e in range(E)])
    finished, t = np.zeros(E, np.int64), np.zeros(E, np.int64)
    held = None  # per env, the step chosen so far in its episode (reservoir of one)
    out: list[tuple[np.ndarray, ...]] = []
    obs = env.obs
    while (live := finished < quota).any():
        act = np.asarray(policy(obs, env), np.float32)
        s = env.state()
        rec = (np.concatenate([obs, act], axis=2),
               np.concatenate([s[:, :5 * N].reshape(E, N, 5), act], axis=2),
               s[:, 5 * N:5 * N + 4 * T].reshape(E, T, 4))
        t += 1
        # step t replaces the held one w.p. 1/(t − 1): uniform over steps 2…, as the spawn
        # step is one heading and speed for all (an atom); step 1 only if it is the last
        take = rng.random(E) * np.maximum(t - 1, 1) < 1.0
        held = tuple(r.copy() for r in rec) if held is None else held
        for h, r in zip(held, rec):
            h[take] = r[take]
        obs, _, done, _ = env.step(act)
        ended = done & live
        out.append(tuple(h[ended].copy() for h in held))
        finished += done
        t[done] = 0
    return Samples(*(np.concatenate(parts).astype(np.float64) for parts in zip(*out)))


def continuous(data: np.ndarray) -> np.ndarray:
    """Mask of the columns of ``data`` [R, C] without an atom (see the module docstring)."""
    keep = np.empty(data.shape[1], bool)
    for j in range(data.shape[1]):
        _, counts = np.unique(data[:, j], return_counts=True)
        keep[j] = counts.max() <= max(K, MAX_ATOM_SHARE * len(data))
    return keep


def _standardise(x: np.ndarray) -> np.ndarray:
    sd = x.std(axis=0)
    return (x - x.mean(axis=0)) / np.where(sd > 0, sd, 1.0)


def _kept(per_agent: np.ndarray) -> np.ndarray:
    """[R, A, C] → the mask of continuous columns, pooled over the agents."""
    return continuous(per_agent.reshape(-1, per_agent.shape[2]))


def analyze(mission: Mission, policy: Callable, episodes: int, seed: int) -> dict:
    """Table I's figures for ``mission`` (a JSON-ready dict; ``paper`` is None where the
    paper has no column with this many UAVs and targets)."""
    if episodes <= 2 * K:
        raise UserError(f"--episodes {episodes}: a k-NN estimate (k = {K}) needs more than "
                        f"{2 * K} samples, one per episode")
    data = collect(mission, policy, episodes, seed)
    replay, own, target = data.replay, data.own, data.target
    cols = {"uav": _kept(replay), "own": _kept(own), "target": _kept(target)}
    if not (cols["uav"].any() and cols["own"].any() and cols["target"].any()):
        raise UserError("no continuous column left to estimate on (every column has an "
                        "atom); give more --episodes")

    def de(x: np.ndarray, keep: np.ndarray) -> list[float]:
        return [entropy(_standardise(x[:, a][:, keep]), K) for a in range(x.shape[1])]

    try:
        uav_de, tgt_de = de(replay, cols["uav"]), de(target, cols["target"])
        mi = [[mutual_information(_standardise(own[:, i][:, cols["own"]]),
                                  _standardise(target[:, j][:, cols["target"]]), K)
               for j in range(target.shape[1])] for i in range(own.shape[1])]
    except ValueError as e:  # rows that repeat whole: no density to estimate
        raise UserError(f"{mission.name}: cannot estimate: {e}") from None
    names = field_names() + ["action.x", "action.y"]
    du, dt = int(cols["uav"].sum()), int(cols["target"].sum())
    return {
        "mission": mission.name, "episodes": episodes, "seed": seed, "k": K,
        "uav": {"count": replay.shape[1], "dim": du, "dim_recorded": replay.shape[2],
                "columns": [n for n, k in zip(names, cols["uav"]) if k],
                "de": float(np.mean(uav_de)), "de_per_dim": float(np.mean(uav_de)) / du,
                "de_per_agent": uav_de},
        "target": {"count": target.shape[1], "dim": dt, "de": float(np.mean(tgt_de)),
                   "de_per_dim": float(np.mean(tgt_de)) / dt, "de_per_agent": tgt_de},
        "mi": float(np.mean(mi)), "mi_dims": [int(cols["own"].sum()), dt], "mi_per_pair": mi,
        "paper": PAPER_TABLE_I.get((replay.shape[1], target.shape[1])),
    }
