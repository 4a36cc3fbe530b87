"""What a policy must match to fly a mission: the observation and action specs and the env
dynamics it was trained on and, unless told otherwise, the mission itself. Torch-free: the
``.pt`` loader (``policies/checkpoint.py``) and the ``.onnx`` one (``policies/onnx_actor.py``)
both check a policy's metadata here.
"""

from __future__ import annotations

from pathlib import Path

from uavbridge.errors import CheckpointError
from uavbridge.mission import Mission
from uavbridge.sim.dynamics import DYNAMICS_VERSION
from uavbridge.sim.obs_spec import spec_dict

ACTION_SPEC = {
    "dim": 2,
    "low": -1.0,
    "high": 1.0,
    "meaning": "commanded velocity vector: direction = heading, |a| clipped to 1 maps to "
               "speed in [uav.min_speed, uav.max_speed]",
}
LEGACY_DYNAMICS_VERSION = 1
"""What a checkpoint written before ``dynamics_version`` was recorded was trained on."""


def check_compatible(path: str | Path, meta: dict, mission: Mission, strict_mission: bool
                     ) -> None:
    spec = spec_dict()
    got = meta["obs_spec"]
    if not isinstance(got, dict) or got.get("version") != spec["version"]:
        v = got.get("version") if isinstance(got, dict) else got
        raise CheckpointError(f"{path}: trained on observation spec v{v}, this uavbridge "
                              f"builds v{spec['version']}")
    if got.get("dim") != spec["dim"] or list(got.get("fields", [])) != spec["fields"]:
        raise CheckpointError(f"{path}: observation fields differ from this uavbridge's "
                              f"(dim {got.get('dim')} vs {spec['dim']})")
    a = meta["action_spec"]
    if not isinstance(a, dict) or (a.get("dim"), a.get("low"), a.get("high")) != (
            ACTION_SPEC["dim"], ACTION_SPEC["low"], ACTION_SPEC["high"]):
        raise CheckpointError(f"{path}: action spec {a} differs from this uavbridge's")
    dyn = meta.get("dynamics_version", LEGACY_DYNAMICS_VERSION)
    if dyn != DYNAMICS_VERSION:
        raise CheckpointError(f"{path}: trained on env dynamics v{dyn}, this uavbridge "
                              f"simulates v{DYNAMICS_VERSION} (retrain the policy)")
    if strict_mission:
        if meta["mission"] != mission.name:
            raise CheckpointError(f"{path}: trained for mission '{meta['mission']}', not "
                                  f"'{mission.name}' (pass --mission {meta['mission']})")
        # Checkpoints before flight_hash existed recorded only the whole mission's hash,
        # of a mission that had no failure fields yet (training-only, as apf).
        key, now, also = (("flight_hash", mission.flight_hash, None) if "flight_hash" in meta
                          else ("mission_hash", mission.content_hash,
                                mission.legacy_content_hash))
        if meta[key] != now and meta[key] != also:
            raise CheckpointError(f"{path}: mission '{mission.name}' changed since training "
                                  f"(content hash {str(meta[key])[:12]} vs {now[:12]})")
