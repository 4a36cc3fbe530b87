"""Env-steps per second of the uavbridge env and, in the same run, of its peers.

    .venv/bin/python bench/env_throughput.py [--seconds 2] [--batches 1,64,1024,4096]

One *env-step* advances one environment (all its agents) by one step; a batch of E envs
stepped once counts E. Our env is driven by a plain Python loop calling ``step`` with
uniform random actions (the hardest case for us: random flying crashes often, so about
one env in ten resets every step). Each mission runs three times with the ideal vehicle
(``fidelity="env"``): the plain env (safety shield off), with the shield (``sim/shield.py``;
random actions make it search for a safe setpoint far more often than a policy does, so
this row is its worst case), and with ``with_force=True`` (the potential-field force
MCDDPG's Critic2 reads). The peers compute neither, so the plain row is the like-for-like
one. The missions of ``--realistic`` (default s4) run a fourth time as the env trains by
default: the realistic vehicle with the default randomization (``fidelity="real"``:
guidance and airframe sub-stepped, wind, sensors, setpoint delay; shield off), and a fifth
with the shield on (its realistic model: every UAV's plan at 10 Hz over the horizon, and
under random actions a search in most decisions). Peers, when installed, run in this same process:
VMAS ``simple_spread`` (6 agents, torch CPU), JaxMARL ``MPE_simple_facmac_6a_v1`` and
``MPE_simple_spread_v3`` (6 agents; jitted, vmapped ``step`` in a Python loop) and
PettingZoo ``mpe2`` ``simple_spread_v4`` (6 agents, one env). Prints a table and the ratio
ours/peer at equal batch size.
"""

from __future__ import annotations

import argparse
import os
import time
from collections.abc import Callable

import numpy as np


def timed(step: Callable[[], None], batch: int, seconds: float) -> float:
    step()  # warm-up / compile
    n, t0 = 0, time.perf_counter()
    while True:
        step()
        n += 1
        dt = time.perf_counter() - t0
        if dt >= seconds and n >= 3:
            return n * batch / dt


def ours(mission: str, E: int, seconds: float, with_force: bool, shield: bool = False,
         fidelity: str = "env") -> float:
    from uavbridge.sim.env import UavEnv
    env = UavEnv(mission, num_envs=E, seed=0, with_force=with_force, shield=shield,
                 fidelity=fidelity)
    rng = np.random.default_rng(0)
    acts = rng.uniform(-1, 1, (16, E, env.num_uavs, 2)).astype(np.float32)
    i = [0]

    def step() -> None:
        env.step(acts[i[0] & 15])
        i[0] += 1
    return timed(step, E, seconds)


def vmas_spread(E: int, seconds: float) -> float:
    import torch
    import vmas
    env = vmas.make_env("simple_spread", num_envs=E, device="cpu", continuous_actions=True,
                        n_agents=6, seed=0)
    acts = [torch.rand(E, 2) * 2 - 1 for _ in env.agents]
    return timed(lambda: env.step(acts), E, seconds)


def jaxmarl_env(name: str, E: int, seconds: float, **kw) -> float:
    import jax
    import jaxmarl
    env = jaxmarl.make(name, **kw)
    key = jax.random.PRNGKey(0)
    keys = jax.random.split(key, E)
    obs, state = jax.vmap(env.reset)(keys)

    def act(k):
        ks = jax.random.split(k, env.num_agents)
        return {a: env.action_space(a).sample(ks[i]) for i, a in enumerate(env.agents)}
    actions = jax.vmap(act)(keys)
    vstep = jax.jit(jax.vmap(env.step))
    box = [state]

    def step() -> None:
        _, st, _, _, _ = vstep(keys, box[0], actions)
        jax.block_until_ready(st)
        box[0] = st
    return timed(step, E, seconds)


def mpe2_spread(seconds: float) -> float:
    from mpe2 import simple_spread_v4
    env = simple_spread_v4.parallel_env(N=6, continuous_actions=True, max_cycles=10**9)
    env.reset(seed=0)
    spaces = {a: env.action_space(a) for a in env.possible_agents}

    def step() -> None:
        env.step({a: spaces[a].sample() for a in env.agents})
    return timed(step, 1, seconds)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=2.0)
    ap.add_argument("--batches", default="1,64,1024,4096")
    ap.add_argument("--missions", default="s3,s4,s5")
    ap.add_argument("--realistic", default="s4", help="missions that also get a realistic row")
    ap.add_argument("--no-peers", action="store_true")
    a = ap.parse_args()
    batches = [int(b) for b in a.batches.split(",")]
    rows: dict[str, dict[int, float]] = {}
    print(f"cpu cores: {os.cpu_count()}; {a.seconds:.1f} s per cell", flush=True)
    realistic = [m for m in a.realistic.split(",") if m]
    for m in a.missions.split(","):
        # the plain env, with the shield, with MCDDPG's APF force, the realistic vehicle
        # without and with the shield
        for suffix, wf, sh, fid in (("", False, False, "env"), (" + shield", False, True, "env"),
                                    (" + APF force", True, False, "env"),
                                    (" realistic", False, False, "real"),
                                    (" realistic + shield", False, True, "real")):
            if fid == "real" and m not in realistic:
                continue
            name = f"uavbridge {m}{suffix}"
            rows[name] = {E: ours(m, E, a.seconds, wf, sh, fid) for E in batches}
            print(f"  {name:34s}" + "".join(f"{rows[name][E]:>12,.0f}" for E in batches), flush=True)
        if m in realistic:
            plain, real = rows[f"uavbridge {m}"], rows[f"uavbridge {m} realistic"]
            print(f"  {'  realistic / plain':34s}" + "".join(f"{real[E] / plain[E]:>12.2f}"
                                                          for E in batches), flush=True)
    if not a.no_peers:
        peers = {
            "VMAS simple_spread (6)": lambda E: vmas_spread(E, a.seconds),
            "JaxMARL MPE_simple_facmac_6a_v1": lambda E: jaxmarl_env(
                "MPE_simple_facmac_6a_v1", E, a.seconds),
            "JaxMARL MPE_simple_spread_v3 (6)": lambda E: jaxmarl_env(
                "MPE_simple_spread_v3", E, a.seconds, num_agents=6, num_landmarks=6),
            "PettingZoo mpe2 simple_spread_v4 (6)": lambda E: mpe2_spread(a.seconds) if E == 1 else None,
        }
        for name, fn in peers.items():
            try:
                rows[name] = {E: v for E in batches if (v := fn(E)) is not None}
                print(f"  {name:34s}" + "".join(
                    f"{rows[name][E]:>12,.0f}" if E in rows[name] else f"{'-':>12}"
                    for E in batches), flush=True)
            except ImportError as e:
                print(f"  {name:34s} not installed ({e.name})", flush=True)
    print("\n| env | " + " | ".join(f"batch {E}" for E in batches) + " |")
    print("|---|" + "---|" * len(batches))
    for name, r in rows.items():
        print(f"| {name} | " + " | ".join(f"{r[E]:,.0f}" if E in r else "-" for E in batches)
              + " |")
    for ref in ("uavbridge s4", "uavbridge s4 + APF force"):
        if ref not in rows:
            continue
        print(f"\nratio {ref} / peer at equal batch:")
        for name, r in rows.items():
            if name.startswith("uavbridge"):
                continue
            ratios = [f"batch {E}: {rows[ref][E] / r[E]:.2f}×" for E in batches if E in r]
            print(f"  vs {name}: " + ", ".join(ratios))


if __name__ == "__main__":
    main()
