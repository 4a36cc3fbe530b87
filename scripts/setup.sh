#!/usr/bin/env bash
# Create .venv and install uavbridge (editable) with its test tools. Idempotent: a second
# run only checks a stamp. The CPU build of torch goes in first, so pip never pulls the
# multi-GB CUDA build.
set -euo pipefail
cd "$(dirname "$0")/.."
PY=${PYTHON:-python3}
VENV=${VENV:-.venv}
stamp="$VENV/.uavbridge-setup"
want=$(cat pyproject.toml scripts/setup.sh | sha256sum | cut -d' ' -f1)
if [ -f "$stamp" ] && [ "$(cat "$stamp")" = "$want" ]; then exit 0; fi
[ -x "$VENV/bin/python" ] || "$PY" -m venv "$VENV"
pip() { "$VENV/bin/python" -m pip "$@"; }
pip install -q --upgrade pip >/dev/null 2>&1 || true
if ! "$VENV/bin/python" -c "import torch" 2>/dev/null; then
  if ls /opt/wheels/torch-2.13.0+cpu-* >/dev/null 2>&1; then
    pip install -q "torch==2.13.0"          # this machine kind keeps the CPU wheel on disk
  else
    pip install -q torch --index-url https://download.pytorch.org/whl/cpu
  fi
fi
pip install -q -e ".[test]"
# Compile the env kernels once now (about 40 s of CPU), so the first run is quick; numba
# caches them beside the sources.
"$VENV/bin/python" -m uavbridge.sim.warmup
echo "$want" > "$stamp"
