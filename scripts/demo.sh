#!/usr/bin/env bash
# Set up (if needed) and run the main job: the default mission (s4) flown by the apf
# expert, with a report and a picture of the last episode.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
exec .venv/bin/uavbridge sim --mission s4 --policy apf --episodes 100 --seed 0 --png s4.png "$@"
