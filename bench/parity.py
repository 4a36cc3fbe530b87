"""Parity benchmark: ``fly`` (MAVLink, SITL at a speedup) vs ``eval`` (env), same worlds.

    .venv/bin/python bench/parity.py --mission s4 --episodes 50 --speedup 10
    .venv/bin/python bench/parity.py --mission s4 --episodes 50 --set --seed 7
    .venv/bin/python bench/parity.py --mission s4 --policy s4_real.pt --episodes 16 --set \
        --seed 2026 --fidelity real --wind 5 --gusts 1.5
Goal (issue 6): success rates within 5 points for s3 and s4. Default: episode s = the
first episode of seed s (one SITL per episode); ``--set``: the set of ``eval --episodes N
--seed S``, flown by ``fly --episodes N --seed S`` against one SITL (its scenario reset).
"""

import argparse
import json

from uavbridge.harness.parity import run_parity, run_parity_set
from uavbridge.seeds import HELD_OUT_SEED

p = argparse.ArgumentParser()
p.add_argument("--mission", default="s4")
p.add_argument("--policy", default="apf")
p.add_argument("--episodes", type=int, default=50)
p.add_argument("--speedup", type=float, default=10.0)
p.add_argument("--profile", default="ardupilot")
p.add_argument("--json", action="store_true")
p.add_argument("--set", action="store_true", help="fly --episodes N --seed S vs eval, same set")
p.add_argument("--seed", type=int, default=HELD_OUT_SEED, help="with --set: the episode set's seed")
p.add_argument("--no-lockstep", action="store_true", help="with --set: free-running decisions")
p.add_argument("--fidelity", default="env", choices=["env", "real"],
               help="with --set: the SITL's vehicle (env: the env-step twin)")
p.add_argument("--wind", type=float, default=None, help="with --set --fidelity real: mean wind, m/s")
p.add_argument("--gusts", type=float, default=None, help="with --set --fidelity real: Dryden σ, m/s")
a = p.parse_args()
if a.set:
    sitl = {"fidelity": a.fidelity, **({"wind": a.wind} if a.wind is not None else {}),
            **({"gusts": a.gusts} if a.gusts is not None else {})}
    r = run_parity_set(a.mission, a.policy, a.episodes, a.seed, a.speedup, a.profile,
                       lockstep=not a.no_lockstep, sitl=sitl)
    print(json.dumps(r) if a.json else
          f"{r['mission']} · {r['policy']} · fly --episodes {r['episodes']} --seed {r['seed']} · speedup "
          f"{r['speedup']:g}: eval {r['eval_success']:.3f}  fly {r['fly_success']:.3f}  gap "
          f"{r['gap_points']:+.1f} points · mean steps eval {r['eval_mean_steps']:.1f} fly "
          f"{r['fly_mean_steps']:.1f}"
          + (f" · same outcome in {r['outcome_agreement']:.0%} of episodes"
             if r.get("outcome_agreement") is not None else ""))
    raise SystemExit(0)
r = run_parity(a.mission, a.policy, list(range(a.episodes)), a.speedup, a.profile, verbose=not a.json)
if a.json:
    print(json.dumps(r))
else:
    print(f"{r['mission']} · {r['policy']} · {r['episodes']} episodes · speedup {r['speedup']:g}: "
          f"eval {r['eval_success']:.3f}  fly {r['fly_success']:.3f}  gap {r['gap_points']:+.1f} points"
          f"  · same outcome in {r['outcome_agreement']:.0%} of episodes")
