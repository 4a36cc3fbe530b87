"""Golden rollouts of the env: record them once, then check that a change leaves them intact.

    .venv/bin/python bench/golden_check.py record [--dir /tmp]
    .venv/bin/python bench/golden_check.py check  [--dir /tmp]

Each case runs a batch of envs for a number of steps (random actions from a seeded numpy
RNG, or the ``apf`` expert) and stores every output of every step: obs, reward, done and
the info arrays (final_obs, force, final_force included), plus the final world state.
``check`` requires booleans and integers identical and floats within 1e-9 (and reports
whether they are bit-identical).
"""

from __future__ import annotations

import argparse
import os

import numpy as np
from uavbridge.sim.env import UavEnv
from uavbridge.sim.rollout import apf_policy

# name: (mission, envs, steps, policy, with_force) — 256 envs take the parallel kernel
CASES = {
    "s3_rand": ("s3", 64, 300, "rand", True),
    "s4_rand": ("s4", 64, 300, "rand", True),
    "s5_rand": ("s5", 64, 300, "rand", True),
    "s3_apf": ("s3", 64, 300, "apf", True),
    "s4_apf": ("s4", 64, 300, "apf", True),
    "s5_apf": ("s5", 64, 300, "apf", True),
    "s4_rand_par": ("s4", 256, 100, "rand", True),
    "s4_apf_par": ("s4", 256, 150, "apf", True),
    "s4_rand_noforce": ("s4", 64, 200, "rand", False),
    "s4_rand_1": ("s4", 1, 400, "rand", True),
}
KEYS = ("obs", "reward", "done", "success", "collision", "out_of_bounds", "truncated", "steps",
        "force", "final_obs", "final_force")


def run(mission: str, E: int, steps: int, policy: str, with_force: bool) -> dict:
    env = UavEnv(mission, num_envs=E, seed=123, with_force=with_force)
    rng = np.random.default_rng(7)
    rec = {k: [] for k in KEYS}
    rec["obs0"] = [env.obs.copy()]
    rec["force0"] = [env.force.copy()]
    obs = env.obs
    for _ in range(steps):
        if policy == "apf":
            a = apf_policy(obs, env)
        else:
            a = rng.uniform(-1, 1, (E, env.num_uavs, 2)).astype(np.float32)
        obs, r, d, info = env.step(a)
        for k, v in (("obs", obs), ("reward", r), ("done", d)):
            rec[k].append(v.copy())
        for k in KEYS[3:]:
            rec[k].append(info[k].copy())
    out = {k: np.stack(v) for k, v in rec.items()}
    out.update(uav=env.uav.copy(), tgt=env.tgt.copy(), obst=env.obst.copy(),
               obst_ok=env.obst_ok.copy(), hold=env.hold.copy(), state=env.state())
    return out


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("mode", choices=("record", "check"))
    ap.add_argument("--dir", default="/tmp")
    ap.add_argument("--cases", default=",".join(CASES))
    a = ap.parse_args()
    bad = 0
    for name in a.cases.split(","):
        res = run(*CASES[name])
        path = os.path.join(a.dir, f"golden_{name}.npz")
        if a.mode == "record":
            np.savez_compressed(path, **res)
            print(f"recorded {path}: done rate {res['done'].mean():.3f}")
            continue
        ref = np.load(path)
        exact, worst, fails = True, 0.0, []
        for k, v in res.items():
            r = ref[k]
            if r.shape != v.shape or r.dtype != v.dtype:
                fails.append(f"{k}: shape/dtype {r.shape} {r.dtype} vs {v.shape} {v.dtype}")
                continue
            if v.dtype.kind in "biu":
                if not np.array_equal(r, v):
                    fails.append(f"{k}: {int((r != v).sum())} differ")
                continue
            if not np.array_equal(r, v, equal_nan=True):
                exact = False
                diff = float(np.nanmax(np.abs(r.astype(np.float64) - v)))
                worst = max(worst, diff)
                if diff > 1e-9:
                    fails.append(f"{k}: max abs diff {diff:.3g}")
        bad += bool(fails)
        tag = "FAIL " + "; ".join(fails) if fails else ("exact" if exact else f"ok ({worst:.2g})")
        print(f"{name:18s} {tag}", flush=True)
    if a.mode == "check":
        print("ALL OK" if not bad else f"{bad} case(s) FAILED")
        raise SystemExit(1 if bad else 0)


if __name__ == "__main__":
    main()
