"""The policy checkpoint format: writing, reading, and checking a checkpoint against the
mission (and the code) it is asked to fly.

A ``.pt`` written by :func:`save_checkpoint`, read back with ``torch.load(weights_only=True)``
only — no arbitrary unpickling::

    {"format": "uavbridge-policy", "format_version": 1,
     "actor": {state_dict of the actor MLP},
     "meta": {"algo", "args", "mission", "mission_hash", "flight_hash", "obs_spec",
              "action_spec", "actor_layers", "env_steps", "wall_time_s", "eval", "git_rev",
              "created", "dynamics_version", and "actor_frame" when it is not "world"}}

``mission_hash`` covers the whole mission; ``flight_hash`` all of it but the training-only
``apf:`` field, and is what :func:`load_policy` checks (older checkpoints without it are
held to ``mission_hash``). ``dynamics_version`` is ``sim/dynamics.py``'s
:data:`~uavbridge.sim.dynamics.DYNAMICS_VERSION` at training time (checkpoints without it
read as version 1).

:func:`load_policy` checks all of it and raises :class:`~uavbridge.errors.CheckpointError`
with one line on any mismatch or damage.
"""

from __future__ import annotations

import datetime as _dt
import subprocess
from pathlib import Path

import torch
from torch import nn

from uavbridge.errors import CheckpointError, first_line
from uavbridge.mission import Mission
# torch-free, so the .onnx loader (policies/onnx_actor.py) checks the same things
from uavbridge.policies.compat import ACTION_SPEC, check_compatible
from uavbridge.policies.nets import ACTOR_FRAMES, actor_net
from uavbridge.sim.dynamics import DYNAMICS_VERSION
from uavbridge.sim.obs_spec import OBS_DIM, spec_dict

FORMAT = "uavbridge-policy"
FORMAT_VERSION = 1
POLICIES_DIR = Path(__file__).resolve().parent
def git_revision() -> str:
    try:
        out = subprocess.run(["git", "rev-parse", "--short=12", "HEAD"], cwd=POLICIES_DIR,
                             capture_output=True, text=True, timeout=5)
        rev = out.stdout.strip()
        if out.returncode != 0 or not rev:
            return "unknown"
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"],
                               cwd=POLICIES_DIR, capture_output=True, text=True, timeout=5)
        return rev + ("-dirty" if dirty.stdout.strip() else "")
    except (OSError, subprocess.SubprocessError):
        return "unknown"


def checkpoint_meta(mission: Mission, algo: str, args: dict, actor_layers: list[int],
                    env_steps: int, wall_time_s: float, eval_figures: dict | None,
                    git_rev: str | None = None, actor_frame: str = "world") -> dict:
    """``git_rev``: the code the run started on (default: HEAD now). ``actor_frame`` is
    recorded only when it is not ``world``, so older checkpoints read as they always did."""
    return {
        "algo": algo, "args": args, "mission": mission.name,
        "mission_hash": mission.content_hash, "flight_hash": mission.flight_hash,
        "num_uavs": mission.uav.count,
        "obs_spec": spec_dict(), "action_spec": dict(ACTION_SPEC),
        "actor_layers": list(actor_layers), "env_steps": int(env_steps),
        "wall_time_s": float(wall_time_s), "eval": eval_figures or {},
        "git_rev": git_rev or git_revision(),
        "created": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
        "dynamics_version": DYNAMICS_VERSION,
        **({} if actor_frame == "world" else {"actor_frame": actor_frame}),
    }


def save_checkpoint(path: str | Path, actor: nn.Module, meta: dict) -> None:
    """Write atomically (temp file + rename), weights on the CPU."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    blob = {"format": FORMAT, "format_version": FORMAT_VERSION,
            "actor": {k: v.detach().cpu().clone() for k, v in actor.state_dict().items()},
            "meta": meta}
    tmp = path.with_name(path.name + ".tmp")
    torch.save(blob, tmp)
    tmp.replace(path)


def resolve_policy_path(name: str | Path) -> Path:
    """``s4.pt`` (no directory part) that does not exist here → the packaged ``policies/``."""
    p = Path(name)
    if p.exists() or len(p.parts) > 1:
        return p
    packaged = POLICIES_DIR / p.name
    return packaged if packaged.exists() else p


def read_checkpoint(path: str | Path) -> dict:
    """Load and validate the structure; any damage → :class:`CheckpointError`."""
    path = Path(path)
    if not path.is_file():
        raise CheckpointError(f"{path}: no such policy file")
    try:
        blob = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as e:  # truncated zip, not a torch file, unsafe pickle, ...
        raise CheckpointError(f"{path}: not a readable policy checkpoint ({first_line(e)})"
                              ) from None
    if not isinstance(blob, dict) or blob.get("format") != FORMAT:
        raise CheckpointError(f"{path}: not a uavbridge policy checkpoint")
    if blob.get("format_version") != FORMAT_VERSION:
        raise CheckpointError(f"{path}: checkpoint format version {blob.get('format_version')}"
                              f", this uavbridge reads {FORMAT_VERSION}")
    meta, weights = blob.get("meta"), blob.get("actor")
    if not isinstance(meta, dict) or not isinstance(weights, dict):
        raise CheckpointError(f"{path}: checkpoint lacks its metadata or actor weights")
    for key in ("algo", "mission", "mission_hash", "obs_spec", "action_spec", "actor_layers"):
        if key not in meta:
            raise CheckpointError(f"{path}: checkpoint metadata lacks '{key}'")
    return blob


def load_policy(path: str | Path, mission: Mission, strict_mission: bool = True,
                device: str | torch.device = "cpu") -> tuple[nn.Module, dict]:
    """The actor of a checkpoint, checked against ``mission``; → (actor in eval mode, meta)."""
    path = resolve_policy_path(path)
    blob = read_checkpoint(path)
    meta = blob["meta"]
    check_compatible(path, meta, mission, strict_mission)
    layers = meta["actor_layers"]
    if (not isinstance(layers, list) or len(layers) < 2 or layers[0] != OBS_DIM
            or layers[-1] != 2 or not all(isinstance(x, int) and x > 0 for x in layers)):
        raise CheckpointError(f"{path}: bad actor layer sizes {layers}")
    frame = meta.get("actor_frame", "world")
    if frame not in ACTOR_FRAMES:
        raise CheckpointError(f"{path}: unknown actor frame {frame!r} "
                              f"(this version knows {', '.join(ACTOR_FRAMES)})")
    actor = actor_net(layers[1:-1], frame)
    try:
        actor.load_state_dict(blob["actor"])
    except (RuntimeError, KeyError, TypeError) as e:
        raise CheckpointError(f"{path}: actor weights do not fit its layer sizes "
                              f"({str(e).splitlines()[0][:120]})") from None
    if not all(torch.isfinite(p).all() for p in actor.parameters()):
        raise CheckpointError(f"{path}: actor weights contain NaN or infinity")
    return actor.to(device).eval(), meta
