"""A flight from a venv without torch: uavbridge installed with ``--no-deps`` plus the
torch-free runtime set (the core dependencies less torch and the drawing/progress ones,
plus the ``fly`` extra, read from pyproject.toml as docs/bridge.md gives them), flying an
exported ``.onnx`` against a SITL started from that venv too.

Slow (the venv, ``fly_venv.py``, is built once into ``.venv-fly/`` — by ``scripts/test.sh``
before the suite — and reused):
``pytest -m "not slow"`` leaves it out."""

from __future__ import annotations

import json
import subprocess

import pytest
from fly_venv import torch_free_venv
from uavbridge.sitl.thread import free_udp_port

pytest.importorskip("onnxscript")


@pytest.mark.slow
@pytest.mark.timeout(1500)
def test_fly_onnx_from_a_venv_without_torch(tmp_path):
    from uavbridge.policies.onnx_export import export_onnx
    py = torch_free_venv()
    probe = subprocess.run([str(py), "-c", "import torch"], capture_output=True, timeout=60)
    assert probe.returncode != 0  # no torch there
    onnx_path = tmp_path / "s4.onnx"
    export_onnx("s4.pt", onnx_path)
    n, api = 6, free_udp_port(6)
    sitl = subprocess.Popen(
        [str(py), "-m", "uavbridge.cli", "sitl", "--n", str(n), "--mission", "s4", "--speedup", "20",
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
