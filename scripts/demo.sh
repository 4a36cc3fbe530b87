#!/usr/bin/env bash
# Set up (if needed) and run the main job: `uavbridge demo` starts a SITL in-process (s4:
# 6 vehicles, 2 moving targets, 4 obstacles), flies the shipped s4 policy (policies/s4.pt)
# over MAVLink at a speedup, writes flight.mcap and flight.png and prints the report;
# exit 0 on success. Extra arguments go to `uavbridge demo` (e.g. --profile px4).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
exec .venv/bin/uavbridge demo "$@"
