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
    for name, tup in _parts(env):
        for f in tup._fields:
            a = np.array(getattr(tup, f), copy=True)
            snap[f"{name}.{f}"] = torch.from_numpy(a.view(np.int64) if a.dtype == np.uint64 else a)
    return snap


def _parts(env) -> tuple:
    return (("st", env._st), ("sc", env._sc), ("b0", env._bufs[0]), ("b1", env._bufs[1]),
            ("rl", env._real))


def env_restore(env, snap: dict) -> None:
    for name, tup in _parts(env):
        for f in tup._fields:
            dst = getattr(tup, f)
            if dst.dtype == np.uint64:
                dst = dst.view(np.int64)
            src = snap[f"{name}.{f}"].numpy()
            if src.shape != dst.shape:
                raise CheckpointError(f"env snapshot field {name}.{f} has shape {src.shape}, "
                                      f"the env {dst.shape} (different --envs or mission?)")
            np.copyto(dst, src)
    env._cur = int(snap["cur"])
