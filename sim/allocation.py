"""Which UAVs fly to which target, k per target: the potential field's allocation.

Greedy nearest-first, then improved by pairwise swaps toward the min-sum matching (which
has no crossing paths); the last allocation is kept unless the new one is
``SWITCH_GAIN`` shorter, since moving targets would otherwise make UAVs swap back and
forth.
"""

from __future__ import annotations

from uavbridge.sim.jit import jit


@jit
def _greedy_2opt(uav_ok, tgt_ok, d_ut, k, assign, count, pair_d, pair_k) -> None:
    N, T = d_ut.shape
    n = 0
    for i in range(N):  # all pairs, sorted by distance (insertion sort: N·T is small)
        if not uav_ok[i]:
            continue
        for j in range(T):
            if not tgt_ok[j]:
                continue
            d, p = d_ut[i, j], n
            while p > 0 and pair_d[p - 1] > d:
                pair_d[p] = pair_d[p - 1]
                pair_k[p] = pair_k[p - 1]
                p -= 1
            pair_d[p] = d
            pair_k[p] = i * T + j
            n += 1
    for i in range(N):
        assign[i] = -1
    for j in range(T):
        count[j] = 0
    for p in range(n):
        i, j = pair_k[p] // T, pair_k[p] % T
        if assign[i] < 0 and count[j] < k:
            assign[i] = j
            count[j] += 1
    # 2-opt: swap two UAVs' targets while that shortens the total distance. A min-sum
    # matching has no crossing paths, and crossing fixed wings collide.
    for _ in range(4):
        improved = False
        for i in range(N):
            for u in range(i + 1, N):
                a, b = assign[i], assign[u]
                if a < 0 or b < 0 or a == b:
                    continue
                if d_ut[i, b] + d_ut[u, a] < d_ut[i, a] + d_ut[u, b] - 1e-9:
                    assign[i], assign[u] = b, a
                    improved = True
        if not improved:
            break



SWITCH_GAIN = 0.1
"""Allocation hysteresis, env units of summed UAV–target distance (see :func:`allocate`)."""


@jit(inline="always")
def _keep_last(last, new, uav_ok, tgt_ok, d_ut, k, count) -> bool:
    """Whether ``last`` is a valid allocation (same UAVs allocated as ``new``, ≤ k per
    present target) no more than SWITCH_GAIN longer than ``new``. ``count``: scratch [T]."""
    N, T = d_ut.shape
    for j in range(T):
        count[j] = 0
    c_last, c_new = 0.0, 0.0
    for i in range(N):
        if (last[i] >= 0) != (new[i] >= 0):
            return False
        if last[i] < 0:
            continue
        j = last[i]
        if j >= T or not tgt_ok[j] or not uav_ok[i]:
            return False
        count[j] += 1
        if count[j] > k:
            return False
        c_last += d_ut[i, j]
        c_new += d_ut[i, new[i]]
    return c_last <= c_new + SWITCH_GAIN


@jit(inline="always")
def allocate(uav_ok, tgt_ok, d_ut, near, k, assign, rank, count, pair_d, pair_k) -> None:
    """``assign`` ← k UAVs per target. When no target is the nearest of more than k UAVs,
    each UAV simply takes its nearest (what the greedy would give, and already min-sum).
    Otherwise: greedy over all (UAV, target) pairs nearest first, then 2-opt. ``assign``
    holds the last call's allocation on entry (−1 after a reset): it is kept in ``rank``
    (free until the slots are ranked) for the hysteresis."""
    N, T = d_ut.shape
    for i in range(N):
        rank[i] = assign[i]
    for j in range(T):
        count[j] = 0
    crowded = False
    for i in range(N):
        assign[i] = near[i] if uav_ok[i] else -1
        if assign[i] >= 0:
            count[assign[i]] += 1
            crowded |= count[assign[i]] > k
    if crowded:
        _greedy_2opt(uav_ok, tgt_ok, d_ut, k, assign, count, pair_d, pair_k)
    # Hysteresis: keep the last allocation unless the new one is shorter by SWITCH_GAIN in
    # total. Without it, moving targets make UAVs swap targets back and forth, and each
    # swap costs a re-formation.
    if _keep_last(rank, assign, uav_ok, tgt_ok, d_ut, k, count):
        for i in range(N):
            assign[i] = rank[i]
