#!/usr/bin/env bash
# Set up (if needed) and run the whole test suite, on every core (pytest-xdist; a module
# whose tests share an expensive module fixture is one xdist group, so one worker builds
# it). Extra arguments go to pytest (`-n 0`: one process).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
# the torch-free flight venv of tests/bridge/test_fly_torch_free.py is setup, not test time
.venv/bin/python tests/bridge/fly_venv.py >/dev/null
exec .venv/bin/python -m pytest -q -n "${TEST_WORKERS:-auto}" --dist loadgroup "$@"
