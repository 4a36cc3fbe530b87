#!/usr/bin/env bash
# The wheel as a user gets it: build it, install it (not editable) into a fresh venv with
# torch CPU first, then fly `uavbridge demo` from a folder outside the source tree; exit 0
# on success. pip's cache makes the second run quick.
set -euo pipefail
cd "$(dirname "$0")/.."
PY=${PYTHON:-python3}
export PIP_NO_COMPILE=1   # no .pyc for torch & co: most of an install's time, not needed once
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
lap() { echo "wheel smoke: $1 done at ${SECONDS}s"; }
"$PY" -m pip wheel -q --no-deps -w "$work/dist" .
rm -rf build   # setuptools' staging folder, not needed after the build
lap build
"$PY" -m venv "$work/venv"
bash scripts/torch_cpu.sh "$work/venv"
lap torch
"$work/venv/bin/python" -m pip install -q "$work"/dist/uavbridge-*.whl
lap install
"$PY" -c "import sys, zipfile; print('wheel packages:', *sorted({n.rsplit('/', 1)[0].replace('/', '.')
    for n in zipfile.ZipFile(sys.argv[1]).namelist() if '.dist-info' not in n}))" "$work"/dist/uavbridge-*.whl
mkdir "$work/run" && cd "$work/run"
# the installed package, not the source tree
"$work/venv/bin/python" -c "
import sys, uavbridge, uavbridge.bridge, uavbridge.sim, uavbridge.policies, uavbridge.missions
where = uavbridge.__file__
assert where.startswith(sys.prefix), where
print('uavbridge from', where)"
"$work/venv/bin/uavbridge" demo --speedup 50 --log flight.mcap --png flight.png
test -s flight.mcap && test -s flight.png
lap demo
echo "wheel smoke: ok"
