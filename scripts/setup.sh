#!/usr/bin/env bash
# Create .venv and install uavbridge (editable) with its test tools. Idempotent: a second
# run only checks a stamp. The CPU build of torch goes in first, so pip never pulls the
# multi-GB CUDA build.
set -euo pipefail
cd "$(dirname "$0")/.."
PY=${PYTHON:-python3}
VENV=${VENV:-.venv}
stamp="$VENV/.uavbridge-setup"
want=$(cat pyproject.toml setup.py scripts/setup.sh scripts/torch_cpu.sh | sha256sum | cut -d' ' -f1)
if [ -f "$stamp" ] && [ "$(cat "$stamp")" = "$want" ]; then exit 0; fi
[ -x "$VENV/bin/python" ] || "$PY" -m venv "$VENV"
pip() { "$VENV/bin/python" -m pip "$@"; }
pip install -q --upgrade pip >/dev/null 2>&1 || true
bash scripts/torch_cpu.sh "$VENV"
# sweep: ray, so tests/test_compare.py runs compare's Ray backend (about 80 MB of wheels).
pip install -q -e ".[test,sweep]"
# SITL test clients (tests/sitl/test_clients.py). MAVProxy without --no-deps would pull its
# GUI stack (wxPython, opencv, matplotlib pins); headless it needs only pyserial besides
# pymavlink. MAVSDK 4.x ships libcmavsdk (ctypes), no mavsdk_server.
"$VENV/bin/python" -c "import MAVProxy" 2>/dev/null || pip install -q --no-deps "mavproxy==1.8.75"
"$VENV/bin/python" -c "import serial" 2>/dev/null || pip install -q "pyserial>=3.5"
"$VENV/bin/python" -c "import mavsdk" 2>/dev/null || pip install -q "mavsdk>=4.1,<5"
# Compile the kernels once now (about 11 min on a 2-core machine: the realistic vehicle
# and the safety shield are large), so the first run is quick; numba caches them beside
# the sources. Each layer warms its own.
"$VENV/bin/python" -m uavbridge.sim.warmup
"$VENV/bin/python" -m uavbridge.sitl.warmup
"$VENV/bin/python" -m uavbridge.bridge.warmup
echo "$want" > "$stamp"
