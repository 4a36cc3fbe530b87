"""Env vs wire, step by step, for one episode (the tool for parity debugging).

    .venv/bin/python tools/trace_diff.py --mission s4 --policy s4.pt
    .venv/bin/python tools/trace_diff.py --mission s4 --policy s4.pt --episode 3 --episodes 20 --seed 7 \
        --speedup 20 --profile px4 --every 5 --json trace.json
Rolls episode i of ``eval --episodes N --seed S`` out in the env and flies it with the
bridge against an in-process SITL (its scenario reset), then prints per decision: the
trajectories' divergence (SITL truth vs env), the bridge's observation error (its world vs
the SITL's truth at the decision instant), when the SITL applied the setpoint, the wire's
one-step transition error (SITL vs one env step from the same state and action), the
action difference and the obstacle gaps; then a summary. Columns: uavbridge/harness/trace.py.
``--no-lockstep`` / ``--direct`` fly the free-running decision clock / the SITL's
50 Hz direct setpoint response instead (what the wire did before; docs/bridge.md).
"""

from uavbridge.harness.trace import main

raise SystemExit(main())
