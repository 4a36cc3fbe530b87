"""Golden rollouts: the env's outputs stay bit-identical to the committed recording.

Each case runs a batch of envs for a number of steps (random actions from a seeded numpy
RNG, or the ``apf`` expert) and compares every output of every step — obs, reward, done,
the info arrays (force and final_obs included) — and the final world state with
``tests/data/golden_<case>.npz``. Observations are stored as one digest per (step, env),
to keep the files small; everything else is stored whole.

A change that is meant to alter the env's dynamics re-records the files:
``.venv/bin/python tests/test_golden.py --record``.
"""

from __future__ import annotations

import hashlib
import sys
from pathlib import Path

import numpy as np
import pytest

from uavbridge.sim.env import UavEnv
from uavbridge.sim.kernels import PARALLEL_MIN_ENVS
from uavbridge.sim.rollout import apf_policy

DATA = Path(__file__).parent / "data"
# name: (mission, envs, steps, policy, with_force)
CASES = {
    "s1_apf": ("s1", 8, 200, "apf", True),
    "s2_apf": ("s2", 8, 200, "apf", True),
    "s3_rand": ("s3", 8, 200, "rand", True),
    "s3_apf": ("s3", 8, 200, "apf", True),
    "s4_rand": ("s4", 8, 200, "rand", True),
    "s4_apf": ("s4", 8, 200, "apf", True),
    "s5_rand": ("s5", 8, 200, "rand", True),
    "s5_apf": ("s5", 8, 200, "apf", True),
    "s4_apf_par": ("s4", PARALLEL_MIN_ENVS, 40, "apf", True),  # the parallel kernels
    "s4_rand_noforce": ("s4", 8, 100, "rand", False),
    "s4_rand_1": ("s4", 1, 300, "rand", True),
}
INFO = ("success", "collision", "out_of_bounds", "truncated", "steps", "force", "final_obs",
        "final_force")
DIGESTED = ("obs0", "obs", "final_obs")  # [steps, E, N, OBS_DIM]: one digest per (step, env)


def _digest(a: np.ndarray) -> np.ndarray:
    """uint64 digest of each a[t, e]."""
    out = np.empty(a.shape[:2], np.uint64)
    for t in range(a.shape[0]):
        for e in range(a.shape[1]):
            h = hashlib.blake2b(np.ascontiguousarray(a[t, e]).tobytes(), digest_size=8)
            out[t, e] = int.from_bytes(h.digest(), "little")
    return out


def rollout(mission: str, E: int, steps: int, policy: str, with_force: bool) -> dict:
    env = UavEnv(mission, num_envs=E, seed=123, with_force=with_force, fidelity="env",
                 shield=False)
    rng = np.random.default_rng(7)
    rec = {k: [] for k in ("obs", "reward", "done", *INFO)}
    rec["obs0"], rec["force0"] = [env.obs.copy()], [env.force.copy()]
    obs = env.obs
    for _ in range(steps):
        if policy == "apf":
            a = apf_policy(obs, env)
        else:
            a = rng.uniform(-1, 1, (E, env.num_uavs, 2)).astype(np.float32)
        obs, r, d, info = env.step(a)
        for k, v in (("obs", obs), ("reward", r), ("done", d)):
            rec[k].append(v.copy())
        for k in INFO:
            rec[k].append(info[k].copy())
    out = {k: np.stack(v) for k, v in rec.items()}
    for k in DIGESTED:
        out[k] = _digest(out[k])
    out.update(uav=env.uav.copy(), tgt=env.tgt.copy(), obst=env.obst.copy(),
               obst_ok=env.obst_ok.copy(), hold=env.hold.copy(), state=env.state())
    return out


def _first_diff(ref: np.ndarray, got: np.ndarray) -> str:
    where = np.argwhere(ref != got) if ref.dtype.kind not in "fc" else np.argwhere(
        ~((ref == got) | (np.isnan(ref) & np.isnan(got))))
    return f"{len(where)} elements differ, first at {tuple(int(x) for x in where[0])}"


@pytest.mark.parametrize("case", sorted(CASES))
def test_golden(case: str) -> None:
    ref = np.load(DATA / f"golden_{case}.npz")
    got = rollout(*CASES[case])
    assert sorted(ref.files) == sorted(got), "recorded keys differ"
    for k, v in got.items():
        r = ref[k]
        assert (r.shape, r.dtype) == (v.shape, v.dtype), k
        assert np.array_equal(r, v, equal_nan=r.dtype.kind == "f"), f"{k}: {_first_diff(r, v)}"


def record() -> None:
    DATA.mkdir(exist_ok=True)
    for name, case in CASES.items():
        res = rollout(*case)
        np.savez_compressed(DATA / f"golden_{name}.npz", **res)
        print(f"golden_{name}.npz: done rate {res['done'].mean():.3f}")


if __name__ == "__main__":
    if sys.argv[1:] != ["--record"]:
        raise SystemExit("usage: python tests/test_golden.py --record")
    record()
