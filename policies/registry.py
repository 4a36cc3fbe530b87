"""Policy name → callable: the one place a ``--policy`` value (``apf``, ``random`` or a
checkpoint path, ``.pt`` or an exported ``.onnx``) becomes something that acts, for ``eval``, ``sim``, ``fly``, the parity
check and bench/.

Two views of the same table: :func:`env_policy` acts on the vectorized env (a
:data:`uavbridge.sim.rollout.Policy`), :func:`vehicle_policy` on the vehicles a bridge
observes (any object with ``obs`` [N, O] and ``force`` [N, 2]). torch is imported only for
a checkpoint, so the built-in policies fly without it.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from uavbridge.mission import Mission

BUILTIN: dict[str, str] = {
    "apf": "the potential-field expert (sim/apf.py)",
    "random": "uniform random actions",
}
"""The policies that need no checkpoint; any other name is a checkpoint path (a bare
``s4.pt`` resolves in the packaged ``policies/`` folder)."""


def is_builtin(name: str) -> bool:
    return name in BUILTIN


def checkpoint_mission(name: str | Path) -> str:
    """The mission a checkpoint was trained for (what ``eval`` flies by default)."""
    from uavbridge.policies.checkpoint import read_checkpoint, resolve_policy_path
    return read_checkpoint(resolve_policy_path(name))["meta"]["mission"]


def _load_actor(name: str | Path, mission: Mission, strict_mission: bool, device: str):
    """→ (actor in eval mode, meta, resolved path)."""
    from uavbridge.policies.checkpoint import load_policy, resolve_policy_path
    path = resolve_policy_path(name)
    actor, meta = load_policy(path, mission, strict_mission=strict_mission, device=device)
    return actor, meta, path


def env_policy(name: str, mission: Mission, seed: int = 0, device: str = "cpu",
               strict_mission: bool = True) -> tuple[Callable, dict[str, Any]]:
    """→ (a :data:`~uavbridge.sim.rollout.Policy` for ``evaluate``, its metadata: the
    checkpoint's ``meta`` or ``{"algo": name}``). ``seed`` seeds ``random``'s actions."""
    from uavbridge.sim.rollout import apf_policy, random_policy
    if name == "apf":
        return apf_policy, {"algo": "apf"}
    if name == "random":
        return random_policy(seed), {"algo": "random"}
    from uavbridge.policies.evaluation import torch_policy
    actor, meta, _ = _load_actor(name, mission, strict_mission, device)
    return torch_policy(actor, device), meta


def vehicle_policy(name: str, mission: Mission, strict_mission: bool = True,
                   seed: int = 0) -> tuple[Callable[[Any], np.ndarray], str]:
    """→ (act(view) → actions [N, 2] float32 for all vehicles in one batched call, a label
    for the report). ``act.meta``: the checkpoint's ``meta`` or ``{"algo": name}``."""
    if name == "apf":
        from uavbridge.sim.apf import apf_action

        def act(w) -> np.ndarray:
            return apf_action(w.force)
    elif name == "random":
        rng = np.random.default_rng(seed)

        def act(w) -> np.ndarray:
            return rng.uniform(-1, 1, (len(w.obs), 2)).astype(np.float32)
    elif str(name).endswith(".onnx"):  # an exported actor on onnxruntime: no torch
        from uavbridge.policies.onnx_actor import load_onnx_actor
        actor, meta = load_onnx_actor(name, mission, strict_mission=strict_mission)

        def act(w) -> np.ndarray:
            return actor(w.obs)
        act.meta = meta
        return act, f"{Path(name).name} ({meta.get('algo', '?')}, onnx)"
    else:
        import torch

        if torch.get_num_threads() > 1:  # one small batch per decision: threads add latency
            torch.set_num_threads(1)
        actor, meta, path = _load_actor(name, mission, strict_mission, "cpu")

        @torch.no_grad()
        def act(w) -> np.ndarray:
            return actor(torch.from_numpy(w.obs)).numpy().astype(np.float32)
        act.meta = meta
        return act, f"{Path(path).name} ({meta.get('algo', '?')})"
    act.meta = {"algo": name}
    return act, name
