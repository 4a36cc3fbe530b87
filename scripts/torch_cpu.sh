#!/usr/bin/env bash
# Install the CPU build of torch into the venv given as $1 (unless it has torch already),
# so pip never pulls the multi-GB CUDA build. Used by setup.sh and wheel_smoke.sh.
set -euo pipefail
VENV=$1
"$VENV/bin/python" -c "import torch" 2>/dev/null && exit 0
if ls /opt/wheels/torch-2.13.0+cpu-* >/dev/null 2>&1; then
  "$VENV/bin/python" -m pip install -q "torch==2.13.0"   # this machine kind keeps the CPU wheel on disk
else
  "$VENV/bin/python" -m pip install -q torch --index-url https://download.pytorch.org/whl/cpu
fi
