"""A flight from a venv without torch: uavbridge installed with ``--no-deps`` plus the
torch-free runtime set (the core dependencies less torch and the drawing/progress ones,
plus the ``fly`` extra, read from pyproject.toml as docs/bridge.md gives them), flying an
exported ``.onnx`` against a SITL started from that venv too.

Slow (the venv is built once, into ``.venv-fly/``, about two minutes; later runs reuse it):
``pytest -m "not slow"`` leaves it out."""

from __future__ import annotations

import hashlib
import json
import re
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest
from test_fly import _free_block

pytest.importorskip("onnxscript")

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


@pytest.mark.slow
@pytest.mark.timeout(1500)
def test_fly_onnx_from_a_venv_without_torch(tmp_path):
    from uavbridge.policies.onnx_export import export_onnx
    py = torch_free_venv()
    probe = subprocess.run([str(py), "-c", "import torch"], capture_output=True, timeout=60)
    assert probe.returncode != 0  # no torch there
    onnx_path = tmp_path / "s4.onnx"
    export_onnx("s4.pt", onnx_path)
    n, api = 6, _free_block(6)
    sitl = subprocess.Popen(
        [str(py), "-m", "uavbridge.cli", "sitl", "--n", str(n), "--mission", "s4", "--speedup", "10",
         "--api-port-base", str(api), "--port-base", "0", "--gcs-port", "0", "--tracker-port", "0",
         "--quiet", "--duration", "3000"],
        stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, cwd=tmp_path)
    try:
        fly = subprocess.run(
            [str(py), "-m", "uavbridge.cli", "fly", "--policy", str(onnx_path), "--mission", "s4",
             "--connect", f"udpin:127.0.0.1:{api}+", "--json", "--heartbeat-timeout", "30"],
            capture_output=True, text=True, timeout=300, cwd=tmp_path)
    finally:
        sitl.terminate()
        try:
            sitl.wait(timeout=20)
        except subprocess.TimeoutExpired:
            sitl.kill()
            sitl.wait(timeout=20)
    assert fly.returncode in (0, 1), fly.stderr
    r = json.loads(fly.stdout)
    assert "onnx" in r["policy"] and r["steps"] >= 1
    assert r["outcome"] in ("success", "timeout", "collision", "out_of_bounds")
