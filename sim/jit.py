"""One compile policy for every kernel.

``error_model="numpy"`` drops Python's zero-division checks from every division, and the
fast-math flags allow reassociation and fused multiply-add; no flag assumes away NaN or
infinity (the kernels use ``inf`` as a sentinel). Results stay bit-identical for a given
env at any batch size — each env is computed by the same code, alone.
"""

from __future__ import annotations

from functools import partial

from numba import njit

FASTMATH = {"nsz", "arcp", "contract", "reassoc"}

jit = partial(njit, cache=True, error_model="numpy", fastmath=FASTMATH)
"""``@jit`` / ``@jit(inline="always")`` / ``@jit(parallel=True)``."""
