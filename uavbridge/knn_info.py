"""k-nearest-neighbour estimators of differential entropy and mutual information, in nats.

- :func:`entropy`: Kozachenko–Leonenko (1987), in the max-norm form of Kraskov, Stögbauer
  & Grassberger, "Estimating mutual information", Phys. Rev. E 69, 066138 (2004), eq. 20:
  ``H = ψ(N) − ψ(k) + log c_d + d·mean(log ε_i)`` with ``ε_i`` twice the max-norm distance
  from sample ``i`` to its ``k``-th neighbour and ``c_d = 1`` (the max-norm ball of
  diameter 1 is the unit cube).
- :func:`mutual_information`: the same paper's first estimator (KSG 1, eq. 8):
  ``I = ψ(k) + ψ(N) − mean(ψ(n_x + 1) + ψ(n_y + 1))``, ``n_x`` the samples strictly inside
  the max-norm distance of ``i``'s ``k``-th neighbour in the joint space, counted in X alone.

Written here because neither scipy nor scikit-learn ships a multivariate version
(``scipy.stats.differential_entropy`` is 1-D, ``sklearn``'s ``mutual_info_regression``
pairs one feature with a scalar). Brute-force distances in row blocks: exact, numpy only,
and fast enough for the few thousand samples an estimate needs (a k-d tree gains little at
the tens of dimensions observations have). Every argument ψ takes is an integer, so ψ is a
harmonic-number table, not a special-function library.
"""

from __future__ import annotations

import numpy as np

EULER_GAMMA = 0.5772156649015329
BLOCK_FLOATS = 1 << 22
"""Distances in one block of rows (16 MiB as float32)."""


def digamma_int(n: np.ndarray | int) -> np.ndarray:
    """ψ(n) for integers n ≥ 1: ψ(n) = −γ + Σ_{m<n} 1/m."""
    n = np.asarray(n, np.int64)
    if n.size and n.min() < 1:
        raise ValueError("digamma_int needs n ≥ 1")
    top = int(n.max()) if n.size else 1
    table = np.concatenate([[0.0], np.cumsum(1.0 / np.arange(1, top))]) - EULER_GAMMA
    return table[n - 1]


def _as_samples(x: np.ndarray, k: int) -> np.ndarray:
    x = np.asarray(x, np.float64)
    x = x[:, None] if x.ndim == 1 else x
    if x.ndim != 2 or x.shape[1] < 1:
        raise ValueError(f"samples must be [N] or [N, d], got shape {x.shape}")
    if not 1 <= k < len(x):
        raise ValueError(f"k must be in 1…N−1 = {len(x) - 1}, got {k}")
    if not np.isfinite(x).all():
        raise ValueError("samples contain NaN or infinity")
    return x


def _blocks(n: int):
    step = max(1, BLOCK_FLOATS // n)
    for lo in range(0, n, step):
        yield slice(lo, min(n, lo + step))


def _cheb(x: np.ndarray, rows: slice) -> np.ndarray:
    """Max-norm distances [rows, N] from ``x[rows]`` to every sample, self at +inf."""
    d = np.abs(np.subtract.outer(x[rows, 0], x[:, 0]))
    tmp = np.empty_like(d)
    for j in range(1, x.shape[1]):  # one column at a time: no [rows, N, d] temporary
        np.abs(np.subtract.outer(x[rows, j], x[:, j], out=tmp), out=tmp)
        np.maximum(d, tmp, out=d)
    i = np.arange(rows.start, rows.stop)
    d[i - rows.start, i] = np.inf
    return d


def kth_distance(x: np.ndarray, k: int) -> np.ndarray:
    """Max-norm distance from each sample to its ``k``-th nearest other sample."""
    x = _as_samples(x, k).astype(np.float32)  # half the memory traffic of float64
    out = np.empty(len(x))
    for rows in _blocks(len(x)):
        out[rows] = np.partition(_cheb(x, rows), k - 1, axis=1)[:, k - 1]
    return out


def entropy(x: np.ndarray, k: int = 3) -> float:
    """Differential entropy (nats) of samples ``x`` [N, d] (Kozachenko–Leonenko)."""
    x = _as_samples(x, k)
    n, d = x.shape
    r = kth_distance(x, k)
    if (r <= 0).any():  # a repeated sample: the density is not continuous there
        raise ValueError("samples repeat: entropy of a distribution with atoms is −∞")
    return float(digamma_int(n) - digamma_int(k) + d * np.mean(np.log(2.0 * r)))


def mutual_information(x: np.ndarray, y: np.ndarray, k: int = 3) -> float:
    """Mutual information (nats) between paired samples ``x`` [N, dx] and ``y`` [N, dy]
    (KSG estimator 1). May come out slightly negative for independent data."""
    x, y = _as_samples(x, k).astype(np.float32), _as_samples(y, k).astype(np.float32)
    if len(x) != len(y):
        raise ValueError(f"x and y must pair up, got {len(x)} and {len(y)} samples")
    n = len(x)
    nx, ny = np.empty(n, np.int64), np.empty(n, np.int64)
    for rows in _blocks(n):
        dx, dy = _cheb(x, rows), _cheb(y, rows)
        eps = np.partition(np.maximum(dx, dy), k - 1, axis=1)[:, k - 1:k]
        nx[rows] = (dx < eps).sum(axis=1)
        ny[rows] = (dy < eps).sum(axis=1)
    return float(digamma_int(k) + digamma_int(n) - np.mean(digamma_int(nx + 1)
                                                           + digamma_int(ny + 1)))
