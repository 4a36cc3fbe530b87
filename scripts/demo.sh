#!/usr/bin/env bash
# Set up (if needed) and run the main job: `uavbridge demo` starts a SITL in-process, flies
# a shipped policy over MAVLink at a speedup, writes flight.mcap and flight.png and prints
# the report. It flies s3 (3 vehicles, policies/s3.pt) until an s4 policy ships (issue 4);
# `scripts/demo.sh --mission s4` flies s4 with the apf expert instead.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
exec .venv/bin/uavbridge demo --mission s3 "$@"
