"""The potential-field model (paper Eq. 12–15): MCDDPG's Critic2 and the ``apf`` expert.

Our reading of the paper (it writes potentials, we use their gradients as forces):

* **Attraction** (Eq. 12) toward the UAV's *encirclement slot*, not the target centre (a
  UAV cannot sit on a target, and a fixed wing cannot hover at a point). UAVs are
  allocated to targets, ``k`` per target, greedily nearest-first and then improved by
  pairwise swaps toward the min-sum matching (which has no crossing paths). The ``n`` UAVs
  of a target, sorted by bearing, get slots ``φ₀ + 2πm/n``, ``φ₀`` the circular mean of
  their offsets, so slots move as little as possible. The attraction's *direction* is a
  Lyapunov guidance vector field onto the circle of the ring's mid radius ``R``
  (inward far out, tangential — counter-clockwise — on the circle), plus the target's
  velocity; its *magnitude* is 1 (full speed) beyond ``2R`` from the circle, and on it
  ``0.5 − ε·(phase error)``, so UAVs ahead of their slot slow down and those behind
  catch up. This is the gradient of no potential; it replaces ``½εd²``, whose gradient
  points at the centre.
* **Repulsion** (Eq. 13, ``U = ½η(1/d − 1/d₀)²`` → ``|F| = η(1/d − 1/d₀)/d²``) from
  obstacles, other UAVs and the four bounds, ``d`` surface to surface, active inside ``d₀``.
  Obstacles add a tangential part of the same size, toward the side the UAV already flies
  to (a rotational "vortex" field): the pure gradient field has an equilibrium in front of
  each obstacle, where a fixed wing — it cannot stop — circles until the episode times
  out (apf expert, 500 episodes seed 7: s1 0.03 → 0.64, s3 0.87 → 0.98, s4 0.31 → 0.61).
* ``F = F_att + F_rep`` (Eq. 14), its norm capped at ``apf.max_force``.
* **Critic2** (Eq. 15): ``q_F(s, a) = −|F(s)|·(1 − cos χ)``, χ the angle between the
  action (a velocity vector) and ``F``. ``F`` does not depend on the action, so the env
  hands it out with each observation (``info["force"]``) and :func:`q_f` is a tiny
  differentiable function of the action alone.
"""

from __future__ import annotations

import math

from typing import TYPE_CHECKING

import numpy as np
from uavbridge.sim.jit import jit

if TYPE_CHECKING:  # torch is imported by the learners, not by the env
    import torch
from uavbridge.sim.params import (
    P_APF_D0_B,
    P_APF_D0_OBS,
    P_APF_D0_UAV,
    P_APF_EPS,
    P_APF_ETA,
    P_APF_FMAX,
    P_APF_HORIZON,
    P_K,
    P_RING_IN,
    P_RING_OUT,
    P_UAV_R,
    P_UAV_VMAX,
    P_XMAX,
    P_XMIN,
    P_YMAX,
    P_YMIN,
)
from uavbridge.sim.vehicle import S_X, S_Y, norm2

_GAP_MIN = 0.005  # keeps 1/d² finite at contact


@jit(inline="always")
def _rep(gap: float, d0: float, eta: float) -> float:
    if gap >= d0:
        return 0.0
    g = max(gap, _GAP_MIN)
    return eta * (1.0 / g - 1.0 / d0) / (g * g)


@jit(inline="always")
def _pseudo_angle(x: float, y: float) -> float:
    """A value in [0, 4) that orders directions like their angle does, without atan2."""
    d = abs(x) + abs(y)
    if d == 0.0:
        return 0.0
    if y >= 0.0:
        return y / d if x >= 0.0 else 1.0 - x / d
    return 2.0 - y / d if x < 0.0 else 3.0 + x / d


@jit(inline="always")
def _rot_pow(c1: float, s1: float, m: int) -> tuple:
    """(cos mθ, sin mθ) from (cos θ, sin θ) by m complex products (m < 16)."""
    c, s = 1.0, 0.0
    for _ in range(m):
        c, s = c * c1 - s * s1, c * s1 + s * c1
    return c, s


@jit(inline="always")
def _bearing_rank(assign, bear, i, j, N) -> int:
    m = 0
    for u in range(N):
        if assign[u] == j and (bear[u] < bear[i] or (bear[u] == bear[i] and u < i)):
            m += 1
    return m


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


@jit
def apf_force(uav, uav_ok, tgt, tgt_ok, obst, obst_ok, P, d_ut, d_uu, g_uo, near, kin, tv,
              assign, bear, rank, count, pair_d, pair_k, out):
    """``out[N, 2]`` = the force on each UAV. Scratch: ``assign``, ``bear``, ``rank`` [N],
    ``count`` [T], ``pair_d``, ``pair_k`` [N·T].
    Call :func:`uavbridge.sim.world.geometry` first for the tables."""
    N, T, M = uav.shape[0], tgt.shape[0], obst.shape[0]
    k = int(P[P_K])
    eps, eta = P[P_APF_EPS], P[P_APF_ETA]
    r_mid = 0.5 * (P[P_RING_IN] + P[P_RING_OUT])
    two_r = 2.0 * P[P_UAV_R]
    # Allocation, k UAVs per target. When no target is the nearest of more than k UAVs,
    # each UAV simply takes its nearest (what the greedy would give, and already
    # min-sum). Otherwise: greedy over all (UAV, target) pairs nearest first, then 2-opt.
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
    for i in range(N):
        out[i, 0] = 0.0
        out[i, 1] = 0.0
    # Attraction: a Lyapunov guidance vector field onto the ring (fixed wings cannot
    # hover, so "being at the slot" means orbiting), speed set to keep the slots spaced.
    # Angles are handled as unit vectors (complex products): one atan2 per UAV.
    s_orbit = 0.5
    ivmax = 1.0 / P[P_UAV_VMAX]
    for j in range(T):
        n = 0
        for i in range(N):
            if assign[i] == j:
                bear[i] = _pseudo_angle(uav[i, S_X] - tgt[j, S_X], uav[i, S_Y] - tgt[j, S_Y])
                n += 1
        if n == 0:
            continue
        # Slots: the m-th UAV by bearing gets φ₀ + 2πm/n, φ₀ the circular mean offset.
        c1, s1 = math.cos(2.0 * math.pi / n), math.sin(2.0 * math.pi / n)
        fx, fy = 0.0, 0.0
        for i in range(N):
            if assign[i] == j:
                rank[i] = _bearing_rank(assign, bear, i, j, N)
                px, py = uav[i, S_X] - tgt[j, S_X], uav[i, S_Y] - tgt[j, S_Y]
                ir = 1.0 / max(norm2(px, py), 1e-9)
                c, sn = _rot_pow(c1, s1, rank[i])
                fx += (px * c + py * sn) * ir      # e^{i(bearing − 2πm/n)}
                fy += (py * c - px * sn) * ir
        fn = norm2(fx, fy)
        fx, fy = (fx / fn, fy / fn) if fn > 1e-9 else (1.0, 0.0)
        tvx, tvy = tv[j, 0] * ivmax, tv[j, 1] * ivmax
        for i in range(N):
            if assign[i] != j:
                continue
            px, py = uav[i, S_X] - tgt[j, S_X], uav[i, S_Y] - tgt[j, S_Y]
            r = max(norm2(px, py), 1e-9)
            r2, R2 = r * r, r_mid * r_mid
            h = (r2 - R2) / (r2 + R2)       # radial: inward outside the ring, outward inside
            g = 2.0 * r * r_mid / (r2 + R2)  # tangential, counter-clockwise
            dx = (-h * px - g * py) / r
            dy = (-h * py + g * px) / r
            c, sn = _rot_pow(c1, s1, rank[i])
            sx, sy = fx * c - fy * sn, fx * sn + fy * c  # the slot's direction
            err = math.atan2(sx * py - sy * px, sx * px + sy * py)  # > 0: ahead, slow down
            near = min(max((r - r_mid) / (2.0 * r_mid), 0.0), 1.0)
            spd = near + (1.0 - near) * min(max(s_orbit - eps * err, 0.05), 1.0)
            out[i, 0] = spd * dx + tvx
            out[i, 1] = spd * dy + tvy
    # Repulsion.
    for i in range(N):
        if not uav_ok[i]:
            continue
        x, y = uav[i, S_X], uav[i, S_Y]
        fx, fy = 0.0, 0.0
        for m in range(M):
            if obst_ok[m]:
                f = _rep(g_uo[i, m], P[P_APF_D0_OBS], eta)
                if f > 0.0:
                    d = max(g_uo[i, m] + obst[m, 2] + P[P_UAV_R], 1e-9)
                    nx, ny = (x - obst[m, 0]) / d, (y - obst[m, 1]) / d
                    # Plus a tangential (vortex) part toward the side the UAV already
                    # flies to (its velocity: no chattering between sides): a pure
                    # gradient field has a minimum in front of each obstacle, where a
                    # fixed wing (it cannot stop) circles for ever.
                    side = 1.0 if ny * kin[i, 2] - nx * kin[i, 3] <= 0.0 else -1.0
                    fx += f * (nx - side * ny)
                    fy += f * (ny + side * nx)
        vxi, vyi = kin[i, 2], kin[i, 3]
        reach = 2.0 * P[P_UAV_VMAX] * P[P_APF_HORIZON]  # no closer than this within the horizon
        for u in range(N):
            if u != i and uav_ok[u] and d_uu[i, u] - two_r < P[P_APF_D0_UAV] + reach:
                # Distance at the closest approach within the horizon (straight flight):
                # fixed wings cannot stop, so a neighbour is repelled before it is near.
                rx, ry = x - uav[u, S_X], y - uav[u, S_Y]
                wx, wy = vxi - kin[u, 2], vyi - kin[u, 3]
                w2 = wx * wx + wy * wy
                t = 0.0 if w2 < 1e-12 else min(max(-(rx * wx + ry * wy) / w2, 0.0), P[P_APF_HORIZON])
                cx, cy = rx + wx * t, ry + wy * t
                d = max(norm2(cx, cy), 1e-9)
                f = _rep(d - two_r, P[P_APF_D0_UAV], eta)
                if f > 0.0:
                    fx += f * cx / d
                    fy += f * cy / d
        d0b = P[P_APF_D0_B]
        fx += _rep(x - P[P_XMIN], d0b, eta) - _rep(P[P_XMAX] - x, d0b, eta)
        fy += _rep(y - P[P_YMIN], d0b, eta) - _rep(P[P_YMAX] - y, d0b, eta)
        fx += out[i, 0]
        fy += out[i, 1]
        norm = norm2(fx, fy)
        if norm > P[P_APF_FMAX]:
            fx *= P[P_APF_FMAX] / norm
            fy *= P[P_APF_FMAX] / norm
        out[i, 0] = fx
        out[i, 1] = fy


def apf_action(force: np.ndarray) -> np.ndarray:
    """The ``apf`` expert: fly along F; ``|F|`` ≥ 1 is full speed. ``force[..., 2]``."""
    norm = np.linalg.norm(force, axis=-1, keepdims=True)
    return (force / np.maximum(norm, 1.0)).astype(np.float32)


def q_f(force: torch.Tensor, action: torch.Tensor, eps: float = 1e-6) -> torch.Tensor:
    """Critic2, Eq. 15: ``−|F|·(1 − cos χ)``; differentiable in ``action``. Shapes [..., 2]."""
    fn = force.norm(dim=-1)
    an = action.norm(dim=-1)
    cos = (force * action).sum(-1) / (fn * an + eps)
    return -fn * (1.0 - cos)
