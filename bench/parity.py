"""Parity benchmark: ``fly`` (MAVLink, SITL at a speedup) vs ``eval`` (env), same worlds.

    .venv/bin/python bench/parity.py --mission s4 --episodes 50 --speedup 10
Goal (issue 6): success rates within 5 points for s3 and s4.
"""

import argparse
import json

from uavbridge.bridge.parity import run_parity

p = argparse.ArgumentParser()
p.add_argument("--mission", default="s4")
p.add_argument("--policy", default="apf")
p.add_argument("--episodes", type=int, default=50)
p.add_argument("--speedup", type=float, default=10.0)
p.add_argument("--profile", default="ardupilot")
p.add_argument("--json", action="store_true")
a = p.parse_args()
r = run_parity(a.mission, a.policy, list(range(a.episodes)), a.speedup, a.profile, verbose=not a.json)
if a.json:
    print(json.dumps(r))
else:
    print(f"{r['mission']} · {r['policy']} · {r['episodes']} episodes · speedup {r['speedup']:g}: "
          f"eval {r['eval_success']:.3f}  fly {r['fly_success']:.3f}  gap {r['gap_points']:+.1f} points"
          f"  · same outcome in {r['outcome_agreement']:.0%} of episodes")
