"""An exported actor (``policies/onnx_export.py``) on onnxruntime: torch-free, so a
companion computer flies a policy with ``uavbridge fly --policy s4.onnx`` and no torch.

:func:`load_onnx_actor` checks the model as :func:`~uavbridge.policies.checkpoint.load_policy`
checks a ``.pt`` — its metadata against the mission (``policies/compat.py``), then its
input and output shapes — and raises a one-line
:class:`~uavbridge.errors.CheckpointError` on any mismatch.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from uavbridge.errors import CheckpointError, UserError, first_line
from uavbridge.mission import Mission
from uavbridge.policies.compat import check_compatible
from uavbridge.sim.obs_spec import OBS_DIM
from uavbridge.sim.vehicle import ACTION_DIM

META_KEY = "uavbridge_meta"
"""``metadata_props`` key of the JSON ``{"format", "format_version", "meta"}``."""
FORMAT = "uavbridge-policy-onnx"
FORMAT_VERSION = 1
REQUIRED = ("algo", "mission", "mission_hash", "obs_spec", "action_spec")


class OnnxActor:
    """``actor(obs [B, OBS_DIM] float32) → actions [B, 2] float32``."""

    def __init__(self, ort_session):
        self.ort_session = ort_session
        self.input = ort_session.get_inputs()[0].name

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        x = np.ascontiguousarray(obs, dtype=np.float32)
        return self.ort_session.run(None, {self.input: x})[0]


def read_onnx_meta(path: Path, ort_session) -> dict:
    """The checkpoint metadata an exported model carries; damage → CheckpointError."""
    raw = ort_session.get_modelmeta().custom_metadata_map.get(META_KEY)
    if raw is None:
        raise CheckpointError(f"{path}: not a uavbridge policy (no '{META_KEY}' metadata; "
                              f"export one with `uavbridge export X.pt --onnx {path.name}`)")
    try:
        blob = json.loads(raw)
    except ValueError:
        raise CheckpointError(f"{path}: '{META_KEY}' metadata is not JSON") from None
    if not isinstance(blob, dict) or blob.get("format") != FORMAT:
        raise CheckpointError(f"{path}: not a uavbridge ONNX policy")
    if blob.get("format_version") != FORMAT_VERSION:
        raise CheckpointError(f"{path}: ONNX policy format version {blob.get('format_version')}"
                              f", this uavbridge reads {FORMAT_VERSION}")
    meta = blob.get("meta")
    if not isinstance(meta, dict):
        raise CheckpointError(f"{path}: ONNX policy metadata lacks 'meta'")
    for key in REQUIRED:
        if key not in meta:
            raise CheckpointError(f"{path}: ONNX policy metadata lacks '{key}'")
    return meta


def _check_shapes(path: Path, ort_session, n_vehicles: int) -> None:
    ins, outs = ort_session.get_inputs(), ort_session.get_outputs()
    if len(ins) != 1 or len(outs) != 1:
        raise CheckpointError(f"{path}: the actor must have one input and one output, "
                              f"has {len(ins)} and {len(outs)}")
    i, o = ins[0], outs[0]
    if i.type != "tensor(float)":
        raise CheckpointError(f"{path}: input '{i.name}' is {i.type}, expected tensor(float)")
    if len(i.shape) != 2 or i.shape[1] != OBS_DIM:
        raise CheckpointError(f"{path}: input '{i.name}' has shape {list(i.shape)}, expected "
                              f"[vehicles, {OBS_DIM}] (observation spec dim {OBS_DIM})")
    if isinstance(i.shape[0], int) and i.shape[0] != n_vehicles:
        raise CheckpointError(f"{path}: input '{i.name}' is fixed at {i.shape[0]} vehicles, "
                              f"the mission flies {n_vehicles}")
    if len(o.shape) != 2 or o.shape[1] != ACTION_DIM:
        raise CheckpointError(f"{path}: output '{o.name}' has shape {list(o.shape)}, expected "
                              f"[vehicles, {ACTION_DIM}]")


def load_onnx_actor(path: str | Path, mission: Mission, strict_mission: bool = True
                    ) -> tuple[OnnxActor, dict]:
    """→ (actor, the checkpoint meta it carries), checked against ``mission``."""
    path = Path(path)
    if not path.is_file():
        raise CheckpointError(f"{path}: no such policy file")
    try:
        import onnxruntime as ort
    except ImportError:
        raise UserError(f"{path}: flying an ONNX policy needs onnxruntime "
                        "(pip install 'uavbridge[fly]')") from None
    opts = ort.SessionOptions()
    # one small batch per decision: threads only add latency (the .pt path does the same)
    opts.intra_op_num_threads = opts.inter_op_num_threads = 1
    opts.log_severity_level = 3
    try:
        ort_session = ort.InferenceSession(str(path), opts, providers=["CPUExecutionProvider"])
    except Exception as e:  # onnxruntime raises its own types for a damaged or foreign file
        raise CheckpointError(f"{path}: not a readable ONNX model ({first_line(e)})") from None
    meta = read_onnx_meta(path, ort_session)
    check_compatible(path, meta, mission, strict_mission)
    _check_shapes(path, ort_session, mission.uav.count)
    actor = OnnxActor(ort_session)
    try:
        probe = actor(np.zeros((mission.uav.count, OBS_DIM), np.float32))
    except Exception as e:
        raise CheckpointError(f"{path}: the actor does not run ({first_line(e)})") from None
    if probe.shape != (mission.uav.count, ACTION_DIM) or not np.isfinite(probe).all():
        raise CheckpointError(f"{path}: the actor returns {probe.shape} (finite: "
                              f"{bool(np.isfinite(probe).all())}), expected "
                              f"({mission.uav.count}, {ACTION_DIM}) finite actions")
    return actor, meta
