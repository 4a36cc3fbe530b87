"""Env snapshots for exact resume: everything the vectorized env carries between steps."""

from __future__ import annotations

from typing import Any

import numpy as np
import torch

from uavbridge.errors import CheckpointError


def env_snapshot(env) -> dict:
    """Everything the env carries between steps, as tensors. The env has no public
    snapshot API; this copies its state, scratch and output buffers (numpy arrays)."""
    snap: dict[str, Any] = {"cur": env._cur}
    for name, tup in (("st", env._st), ("sc", env._sc), ("b0", env._bufs[0]),
                      ("b1", env._bufs[1])):
        for f in tup._fields:
            snap[f"{name}.{f}"] = torch.from_numpy(np.array(getattr(tup, f), copy=True))
    return snap


def env_restore(env, snap: dict) -> None:
    for name, tup in (("st", env._st), ("sc", env._sc), ("b0", env._bufs[0]),
                      ("b1", env._bufs[1])):
        for f in tup._fields:
            dst = getattr(tup, f)
            src = snap[f"{name}.{f}"].numpy()
            if src.shape != dst.shape:
                raise CheckpointError(f"env snapshot field {name}.{f} has shape {src.shape}, "
                                      f"the env {dst.shape} (different --envs or mission?)")
            np.copyto(dst, src)
    env._cur = int(snap["cur"])
