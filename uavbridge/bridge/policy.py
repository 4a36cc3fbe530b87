"""The policy the bridge flies: the ``apf`` expert or a checkpoint (``load_policy``).

Both take the rebuilt world (:class:`~uavbridge.bridge.worldview.WorldView`, after
``observe``) and return actions ``[N, 2]`` in one batched call for all vehicles.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np

from uavbridge.mission import Mission
from uavbridge.policies.registry import vehicle_policy

Act = Callable[[object], np.ndarray]


def make_policy(name: str, mission: Mission, strict_mission: bool = True) -> tuple[Act, str]:
    """→ (act(worldview) → actions [N, 2] float32, a label for the report). ``act.meta``:
    the algorithm metadata (a checkpoint's ``meta``, or ``{"algo": "apf"}``)."""
    return vehicle_policy(name, mission, strict_mission=strict_mission)


def algo_metadata(meta: dict | None) -> dict:
    """The checkpoint's algorithm metadata for the flight log: algo, β (a value the
    checkpoint holds, else its β setting, e.g. ``ddp`` = adaptive), training extent."""
    meta = meta or {}
    args = meta.get("args") if isinstance(meta.get("args"), dict) else {}
    out = {"algo": meta.get("algo", "?")}
    for k in ("beta", "beta_final", "beta_min", "beta_warmup"):
        v = meta.get(k, args.get(k))
        if v is not None:
            out[k] = v
    for k in ("mission", "mission_hash", "env_steps", "git_rev", "created", "eval"):
        if k in meta:
            out[k] = meta[k]
    return out


def critic2(force: np.ndarray, action: np.ndarray, eps: float = 1e-6) -> np.ndarray:
    """Critic2 (Eq. 15) of ``action`` under the APF ``force``, per vehicle [N]: the formula
    of ``sim.apf.q_f`` (the trainer's, in torch) in numpy, so an ``apf`` flight needs no
    torch (tests/bridge check the two agree)."""
    f = np.asarray(force, np.float64)
    a = np.asarray(action, np.float64)
    fn, an = np.linalg.norm(f, axis=-1), np.linalg.norm(a, axis=-1)
    return -fn * (1.0 - (f * a).sum(-1) / (fn * an + eps))


def default_policy(mission: Mission, realistic: bool = False) -> tuple[str, str | None]:
    """The shipped policy of a mission — for the ``realistic`` vehicle its ``<name>_real.pt``
    where one is shipped — or ``apf`` with the reason when none is."""
    from uavbridge.policies.checkpoint import resolve_policy_path
    for name in ([f"{mission.name}_real.pt"] if realistic else []) + [f"{mission.name}.pt"]:
        p = resolve_policy_path(name)
        if Path(p).is_file():
            return str(p), None
    return "apf", f"no trained {mission.name}.pt is shipped yet; flying the apf expert"
