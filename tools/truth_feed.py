"""Which telemetry feed costs the wire its success: the reality gap's free-running flight
with the tracker feed replaced by the SITL's true targets at each decision instant.

    .venv/bin/python tools/truth_feed.py --mission s4 --policy s4_real.pt --episodes 200
    .venv/bin/python tools/truth_feed.py --mission s4 --policy s4_real.pt --episodes 200 --feed

Flies ``fly --episodes N --seed S --no-lockstep`` against an in-process realistic SITL in
``--wind`` m/s with ``--gusts`` (as ``bench/reality_gap.py``'s wind rows) next to ``eval``
of the same episodes, judged on the truth. Without ``--feed`` the bridge's targets at
decision ``t_k`` are the SITL's true targets at ``t_k`` (``SitlThread.truth_at``) instead
of what ADSB_VEHICLE told it; with ``--feed`` the ADSB feed is flown as ``fly`` flies it.
The difference between the two runs is what the tracker feed costs.
"""

from __future__ import annotations

import argparse
import json
import sys

from uavbridge.bridge import fleet as bridge_fleet
from uavbridge.harness.parity import run_parity_set
from uavbridge.sitl import thread as sitl_thread


def true_targets() -> None:
    """Every Fleet.fill writes the in-process SITL's true targets at its instant."""
    held = {}
    init, fill = sitl_thread.SitlThread.__init__, bridge_fleet.Fleet.fill

    def keep(self, *a, **k):
        init(self, *a, **k)
        held["sitl"] = self

    def fill_true(self, t, uav, uav_ok, tgt, tgt_ok):
        fill(self, t, uav, uav_ok, tgt, tgt_ok)
        truth = held["sitl"].truth_at(t)
        if truth is not None:
            tgt[:], tgt_ok[:] = truth[1], True

    sitl_thread.SitlThread.__init__ = keep
    bridge_fleet.Fleet.fill = fill_true


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--mission", default="s4")
    ap.add_argument("--policy", default="s4_real.pt")
    ap.add_argument("--episodes", type=int, default=200)
    ap.add_argument("--seed", type=int, default=2026, help="the reality gap's set (docs/sitl.md)")
    ap.add_argument("--speedup", type=float, default=10.0)
    ap.add_argument("--wind", type=float, default=5.0, help="mean wind, m/s")
    ap.add_argument("--gusts", type=float, default=1.5, help="Dryden σ, m/s")
    ap.add_argument("--feed", action="store_true", help="fly the ADSB feed, not the truth")
    ap.add_argument("--json", help="write the figures and per-episode outcomes here")
    a = ap.parse_args(argv)
    if not a.feed:
        true_targets()
    r = run_parity_set(a.mission, a.policy, a.episodes, a.seed, a.speedup, lockstep=False,
                       sitl={"fidelity": "real", "wind": a.wind, "gusts": a.gusts}, judge="truth")
    row = {"targets": "ADSB feed" if a.feed else "truth", "eval_success": r["eval_success"],
           "fly_success": r["fly_success"], "gap_points": r["gap_points"],
           "outcome_agreement": r["outcome_agreement"], "fly_latency_ms": r["fly_latency_ms"],
           "wall_s": round(r["wall_s"], 1), "args": vars(a)}
    print(json.dumps(row))
    if a.json:
        with open(a.json, "w") as f:
            json.dump({**row, "fly_outcomes": r["fly_outcomes"], "eval_outcomes": r["eval_outcomes"]}, f)
    return 0


if __name__ == "__main__":
    sys.exit(main())
