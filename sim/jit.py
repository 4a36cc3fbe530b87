"""One compile policy for every kernel.

``error_model="numpy"`` drops Python's zero-division checks from every division, and the
fast-math flags allow reassociation and fused multiply-add; no flag assumes away NaN or
infinity (the kernels use ``inf`` as a sentinel). Results stay bit-identical for a given
env at any batch size — each env is computed by the same code, alone.
"""

from __future__ import annotations

import hashlib
import os
from functools import partial
from pathlib import Path

import numba
from numba import njit


def _cache_dir() -> str | None:
    """A numba cache folder keyed by the hash of every ``sim/*.py``: numba invalidates a
    cached kernel only when *its own* file changes, so an edited inlined helper in another
    file (``apf.py`` under ``kernels.py``) would otherwise keep running stale code."""
    here = Path(__file__).parent
    h = hashlib.sha256()
    for p in sorted(here.glob("*.py")):
        h.update(p.name.encode() + b"\0" + p.read_bytes())
    d = here / "__pycache__" / f"numba-{h.hexdigest()[:16]}"
    try:
        d.mkdir(parents=True, exist_ok=True)
    except OSError:  # a read-only install: numba's own locator picks a user cache
        return None
    return str(d) if os.access(d, os.W_OK) else None


if not os.environ.get("NUMBA_CACHE_DIR"):
    numba.config.CACHE_DIR = _cache_dir() or ""

FASTMATH = {"nsz", "arcp", "contract", "reassoc"}

jit = partial(njit, cache=True, error_model="numpy", fastmath=FASTMATH)
"""``@jit`` / ``@jit(inline="always")`` / ``@jit(parallel=True)``."""
