"""The policy the bridge flies: the ``apf`` expert or a checkpoint (``load_policy``).

Both take the rebuilt world (:class:`~uavbridge.bridge.worldview.WorldView`, after
``observe``) and return actions ``[N, 2]`` in one batched call for all vehicles.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np

from uavbridge.errors import CheckpointError
from uavbridge.mission import Mission
from uavbridge.sim.apf import apf_action

Act = Callable[[object], np.ndarray]


def make_policy(name: str, mission: Mission, strict_mission: bool = True) -> tuple[Act, str]:
    """→ (act(worldview) → actions [N, 2] float32, a label for the report)."""
    if name == "apf":
        return (lambda w: apf_action(w.force)), "apf"
    try:
        from uavbridge.policies.common import load_policy, resolve_policy_path
    except ImportError:  # pragma: no cover - the policies package is part of uavbridge
        raise CheckpointError(f"{name}: checkpoint support is not installed") from None
    import torch

    if torch.get_num_threads() > 1:  # one small batch per decision: threads only add latency
        torch.set_num_threads(1)
    path = resolve_policy_path(name)
    actor, meta = load_policy(path, mission, strict_mission=strict_mission)

    @torch.no_grad()
    def act(w) -> np.ndarray:
        return actor(torch.from_numpy(w.obs)).numpy().astype(np.float32)
    return act, f"{Path(path).name} ({meta.get('algo', '?')})"


def default_policy(mission: Mission) -> tuple[str, str | None]:
    """The shipped policy of a mission, or ``apf`` with the reason when none is shipped."""
    try:
        from uavbridge.policies.common import resolve_policy_path
        p = resolve_policy_path(f"{mission.name}.pt")
        if Path(p).is_file():
            return str(p), None
    except ImportError:
        pass
    return "apf", f"no trained {mission.name}.pt is shipped yet; flying the apf expert"
