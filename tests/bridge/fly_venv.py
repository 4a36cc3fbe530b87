"""The torch-free flight venv of ``test_fly_torch_free.py``: uavbridge installed with
``--no-deps`` plus the torch-free runtime set (the core dependencies less torch and the
drawing/progress ones, plus the ``fly`` extra, read from pyproject.toml as docs/bridge.md
gives them), built once into ``.venv-fly/`` and reused while the requirements hold.

``scripts/test.sh`` builds it before the suite (``python tests/bridge/fly_venv.py``), so
the build is setup time, not test time; the test builds it itself if it is missing."""

from __future__ import annotations

import hashlib
import re
import subprocess
import sys
import tomllib
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
VENV = REPO / ".venv-fly"
NOT_FOR_FLIGHT = {"torch", "matplotlib", "tqdm"}  # training, drawing, progress bars


def flight_requirements() -> list[str]:
    proj = tomllib.loads((REPO / "pyproject.toml").read_text())["project"]
    core = [d for d in proj["dependencies"]
            if re.match(r"[A-Za-z0-9_.-]+", d).group(0).lower() not in NOT_FOR_FLIGHT]
    return core + proj["optional-dependencies"]["fly"]


def torch_free_venv() -> Path:
    reqs = flight_requirements()
    stamp = VENV / ".requirements"
    want = hashlib.sha256("\n".join(reqs).encode()).hexdigest()
    py = VENV / "bin" / "python"
    if not (stamp.is_file() and stamp.read_text() == want and py.exists()):
        subprocess.run([sys.executable, "-m", "venv", "--clear", str(VENV)], check=True,
                       timeout=120)
        pip = [str(py), "-m", "pip", "install", "-q"]
        subprocess.run(pip + reqs, check=True, timeout=900)
        # editable: the sources (and numba's kernel cache beside them) are this checkout's
        subprocess.run(pip + ["--no-deps", "-e", str(REPO)], check=True, timeout=300)
        stamp.write_text(want)
    return py


if __name__ == "__main__":
    print(torch_free_venv())
