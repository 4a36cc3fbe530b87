#!/usr/bin/env bash
# Set up (if needed) and run the main job: `uavbridge demo` starts a SITL of the default
# mission (s4, 6 vehicles) in-process, flies the shipped s4 policy over MAVLink at a
# speedup, writes flight.mcap and flight.png and prints the report.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
exec .venv/bin/uavbridge demo "$@"
