"""Where the realistic env's step goes: its physics sub-steps against the rest, one thread.

    NUMBA_NUM_THREADS=1 .venv/bin/python bench/vehicle_physics.py [--mission s4] [--envs 256]

Three figures, each the best of ``--reps`` timed passes, the three taken in turn (a
shared machine only ever makes a pass slower, and its load swings within seconds):

1. *physics*: the env's realistic vehicle alone (``env_vehicle.real_fly``: guidance, the
   kinematic airframe, the sensor ring buffer) over ``--envs`` envs, in ns per vehicle
   sub-step and µs per env-step (all its UAVs, every sub-step of one decision);
2. *env-step*: the whole step of the serial kernel (random actions, shield off, lead on)
   for the realistic vehicle and for the ideal step (``fidelity="env"``), µs per env-step;
3. the ceiling physics alone puts on ``bench/env_throughput.py``'s realistic row at this
   machine's core count (cores / physics µs), beside the row's implied rate
   (cores / env-step µs; the parallel kernel scales about so at batch 4096).
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np


def best_of(fns: dict, reps: int) -> dict:
    """The shortest of ``reps`` passes of each callable, passes taken in turn."""
    for fn in fns.values():
        fn()  # compile / warm
    out = dict.fromkeys(fns, float("inf"))
    for _ in range(reps):
        for k, fn in fns.items():
            t0 = time.perf_counter()
            fn()
            out[k] = min(out[k], time.perf_counter() - t0)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--mission", default="s4")
    ap.add_argument("--envs", type=int, default=256)
    ap.add_argument("--decisions", type=int, default=100, help="decisions a timed pass flies")
    ap.add_argument("--reps", type=int, default=7)
    a = ap.parse_args()

    from numba import njit

    from uavbridge.sim import kernels
    from uavbridge.sim.env import UavEnv
    from uavbridge.sim.env_vehicle import CF_NSUB, real_fly
    from uavbridge.sim.vehicle import L_VMAX

    @njit
    def fly_all(steps, uav, cmd, rl):
        for t in range(steps):
            for e in range(uav.shape[0]):
                real_fly(e, t, uav[e], cmd[e], rl)

    E, D = a.envs, a.decisions
    env = UavEnv(a.mission, num_envs=E, seed=0, shield=False)
    nsub, N = int(env._real.cfg[CF_NSUB]), env.num_uavs
    uav = env._st.uav.copy()
    cmd = np.zeros((E, N, 2))
    cmd[..., 0] = np.linspace(-3.0, 3.0, E * N).reshape(E, N)  # every vehicle turning
    cmd[..., 1] = env.packed.uav_lim[L_VMAX]

    def stepping(fidelity: str):
        ev = UavEnv(a.mission, num_envs=E, seed=0, shield=False, fidelity=fidelity)
        ev._step_k, ev._reset_k = kernels.step_serial, kernels.reset_serial
        acts = np.random.default_rng(0).uniform(-1, 1, (16, E, N, 2)).astype(np.float32)

        def run() -> None:
            for n in range(D):
                ev.step(acts[n & 15])
        return run

    t = best_of({"phys": lambda: fly_all(D, uav, cmd, env._real), "real": stepping("real"),
                 "plain": stepping("env")}, a.reps)
    phys, real, plain = (t[k] / (D * E) for k in ("phys", "real", "plain"))
    cores = os.cpu_count() or 1
    print(f"{a.mission}: {N} UAVs, {nsub} sub-steps a decision, {E} envs, one thread, "
          f"best of {a.reps}; load {os.getloadavg()[0]:.2f}")
    print(f"  physics          {phys / (N * nsub) * 1e9:8.1f} ns a vehicle sub-step, "
          f"{phys * 1e6:6.2f} µs an env-step")
    print(f"  env-step, real   {real * 1e6:8.2f} µs (physics {phys / real:.0%})")
    print(f"  env-step, plain  {plain * 1e6:8.2f} µs (real / plain {real / plain:.2f})")
    print(f"  {cores} cores: physics alone caps the realistic row at {cores / phys:,.0f} "
          f"env-steps/s; the whole step implies {cores / real:,.0f} (plain {cores / plain:,.0f})")


if __name__ == "__main__":
    main()
