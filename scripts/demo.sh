#!/usr/bin/env bash
# Set up (if needed) and run the main job: `uavbridge demo` starts a realistic SITL
# in-process (s3: 3 vehicles, a moving target, obstacles; 5 m/s wind), flies the shipped s3
# policy (policies/s3.pt) over MAVLink at a speedup, writes flight.mcap and flight.png and
# prints the report;
# exit 0 on success. Extra arguments go to `uavbridge demo` (e.g. --profile px4).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
exec .venv/bin/uavbridge demo "$@"
