"""Export a checkpoint's actor to ONNX, with its metadata, for torch-free flight
(``uavbridge export s4.pt --onnx s4.onnx``; the runtime side is
``uavbridge/bridge/onnx_policy.py``).

The graph maps ``obs`` [B, OBS_DIM] float32 (any B: one row per vehicle) to ``action``
[B, 2], the actor exactly as the checkpoint builds it (a body-frame actor's rotations
included). The model's ``metadata_props`` carry the checkpoint's whole ``meta`` as JSON
under :data:`META_KEY`, which the flight checks as it checks a ``.pt``, plus plain copies
of the fields a model viewer should show (mission, hashes, observation spec version,
actor frame).
"""

from __future__ import annotations

import contextlib
import io
import json
import logging
import warnings
from pathlib import Path

import torch

from uavbridge.errors import CheckpointError, UserError
from uavbridge.policies.checkpoint import load_policy, resolve_policy_path
from uavbridge.policies.onnx_actor import FORMAT, FORMAT_VERSION, META_KEY
from uavbridge.sim.obs_spec import OBS_DIM

OPSET = 18


def onnx_metadata(meta: dict) -> dict[str, str]:
    """``metadata_props`` of the exported model."""
    return {
        META_KEY: json.dumps({"format": FORMAT, "format_version": FORMAT_VERSION, "meta": meta}),
        "mission": str(meta["mission"]), "mission_hash": str(meta["mission_hash"]),
        "flight_hash": str(meta.get("flight_hash", "")),
        "obs_spec_version": str(meta["obs_spec"].get("version")),
        "actor_frame": str(meta.get("actor_frame", "world")), "algo": str(meta.get("algo")),
    }


def export_onnx(pt: str | Path, out: str | Path) -> dict:
    """Write the actor of checkpoint ``pt`` to ``out``; → the checkpoint's meta."""
    try:
        import onnx
        import onnxscript  # noqa: F401  (torch.onnx's exporter builds the graph with it)
    except ImportError as e:
        raise UserError(f"exporting to ONNX needs {e.name}: pip install 'uavbridge[export]'"
                        ) from None
    path = resolve_policy_path(pt)
    # The mission is not checked here: the .onnx carries the checkpoint's hashes and the
    # flight checks them against the mission it flies (strict_mission=False reads no mission).
    actor, meta = load_policy(path, None, strict_mission=False)
    try:
        json.dumps(meta)
    except (TypeError, ValueError) as e:
        raise CheckpointError(f"{path}: metadata is not JSON-serializable ({e})") from None
    example = torch.zeros(2, OBS_DIM)
    batch = torch.export.Dim("vehicles", min=1, max=1 << 16)
    model = _quiet_export(actor, example, batch)
    for k, v in onnx_metadata(meta).items():
        entry = model.metadata_props.add()
        entry.key, entry.value = k, v
    out = Path(out)
    tmp = out.with_name(out.name + ".tmp")
    try:
        onnx.save_model(model, str(tmp))
        tmp.replace(out)
    except OSError as e:
        raise UserError(f"{out}: cannot write: {e.strerror}") from None
    return meta


def _quiet_export(actor: torch.nn.Module, example: torch.Tensor, batch) -> "onnx.ModelProto":
    """torch.onnx's exporter reports its progress on stdout and warns about optional
    packages; the command prints one line of its own."""
    log = logging.getLogger("torch.onnx")
    level = log.level
    log.setLevel(logging.ERROR)
    try:
        with contextlib.redirect_stdout(io.StringIO()), warnings.catch_warnings():
            warnings.simplefilter("ignore")
            prog = torch.onnx.export(actor, (example,), input_names=["obs"],
                                     output_names=["action"], dynamic_shapes=({0: batch},),
                                     opset_version=OPSET, dynamo=True, verbose=False)
    finally:
        log.setLevel(level)
    return prog.model_proto
