"""How much of a windy ``eval`` is the gust path: the same episodes flown again with each
vehicle's gust noise re-keyed, next to the episodes as ``eval`` flies them.

    .venv/bin/python tools/gust_paths.py --mission s4 --policy policies/s4_real.pt --episodes 200

Each path keeps every episode's world, realism draw and initial gust state and changes
only the gust filters' later noise (``uavbridge/harness/gust_paths.py``): the spread of
success over paths, and how many episodes end differently from the first path, is what the
gust realization alone decides. A flight over the wire meets another path of the same
weather; its gap to ``eval`` reads against this spread (docs/sitl.md, Reality gap).
"""

from __future__ import annotations

import argparse

import torch

from uavbridge.harness.gust_paths import SALTS, path_spread
from uavbridge.mission import load_mission
from uavbridge.policies.registry import env_policy
from uavbridge.sitl.physics import with_wind


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--mission", default="s4")
    ap.add_argument("--policy", default="policies/s4_real.pt")
    ap.add_argument("--episodes", type=int, default=200)
    ap.add_argument("--seed", type=int, default=2026, help="the reality gap's set (docs/sitl.md)")
    ap.add_argument("--wind", type=float, default=5.0, help="mean wind, m/s")
    ap.add_argument("--gusts", type=float, default=1.5, help="Dryden σ, m/s")
    ap.add_argument("--paths", type=int, default=5, choices=range(2, len(SALTS) + 1),
                    metavar=f"2..{len(SALTS)}")
    a = ap.parse_args()
    torch.set_num_threads(1)
    m = with_wind(load_mission(a.mission), a.wind, None, a.gusts)
    fly = env_policy(a.policy, m, seed=a.seed)[0]
    r = path_spread(m, fly, a.episodes, a.seed, a.paths)
    print(f"# {m.name} · {a.policy} · {a.episodes} episodes, seed {a.seed}, "
          f"{a.wind:g} m/s + {a.gusts:g} m/s gusts, shield on")
    print("| gust path | success | collisions | ends differently from path 0 |\n"
          "| --- | --- | --- | --- |")
    for k, (s, c) in enumerate(zip(r["success"], r["collision"])):
        diff = "–" if k == 0 else f"{r['differ_from_0'][k - 1]:.3f}"
        print(f"| {k}{' (eval’s)' if k == 0 else ''} | {s:.3f} | {c:.3f} | {diff} |")
    print(f"success over paths: mean {r['mean']:.3f}, sd {r['sd']:.3f}, "
          f"range {r['min']:.3f}–{r['max']:.3f}")


if __name__ == "__main__":
    main()
