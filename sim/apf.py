"""The potential-field model (paper Eq. 12–15): MCDDPG's Critic2 and the ``apf`` expert.

Our reading of the paper (it writes potentials, we use their gradients as forces):

* **Attraction** (Eq. 12) toward the UAV's *encirclement slot*, not the target centre (a
  UAV cannot sit on a target, and a fixed wing cannot hover at a point). UAVs are
  allocated to targets, ``k`` per target, greedily nearest-first and then improved by
  pairwise swaps toward the min-sum matching (which has no crossing paths); the last
  allocation is kept unless the new one is ``SWITCH_GAIN`` shorter (moving targets would
  otherwise make UAVs swap back and forth). The ``n`` UAVs of a target, sorted by bearing,
  get slots ``φ₀ + 2πm/n``, ``φ₀`` the circular mean of their offsets, so slots move as
  little as possible. A UAV still in transit (beyond ``ring.outer``) counts at the offset
  where it would be on the orbit now had it arrived already, so its ring-mates are spaced
  for it when it comes in. The attraction's *direction* is a guidance field onto a circle
  around the target: outside it, along the tangent that joins the circle in the orbit's
  direction (a fixed wing arrives already turning, without overshoot); inside, outward
  and then tangential. Each target's orbit turns the way its UAVs already turn about it
  (no UAV is told to reverse). Slots are spaced by the circle's radius and the speed
  together: a UAV ε·(phase error) behind its slot flies an inner circle fast, one ahead an
  outer circle slowly (angular rate v/r: ×4 between the two; speed alone gives ×2 and can
  hardly slow down above ``min_speed``). The circles stay inside the ring band (by
  ``RING_MARGIN``), inside half the distance to the nearest other target (the success
  test counts a UAV for its nearest target) and clear of the obstacles' safety circles.
  Magnitude: 1 (full speed) far out, the orbit speed on the circle; plus the target's
  velocity. This is the gradient of no potential; it replaces ``½εd²``,
  whose gradient points at the centre.
* **Obstacles**: a course (the summed force) that would cross an obstacle's safety circle
  (surface gap ``2·uav.radius``) within ``d0_obstacle`` turns to the circle's tangent, on
  the side the UAV already flies to (unless a bound closes it), nearest obstacle last;
  inside the circle the UAV turns hard away; near an obstacle it slows (a fixed wing's
  turn radius shrinks with speed). Applied last, so no other term pushes a UAV back in.
  The paper's pure repulsion has equilibria in front of and between obstacles, where a
  fixed wing — it cannot stop — circles until the episode times out.
* **Repulsion** (Eq. 13, ``U = ½η(1/d − 1/d₀)²`` → ``|F| = η(1/d − 1/d₀)/d²``) from other
  UAVs (at their closest approach within ``horizon``) and the four bounds, ``d`` surface
  to surface, active inside ``d₀``.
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
from uavbridge.sim.allocation import allocate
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
    P_UAV_VMIN,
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
RING_MARGIN = 0.25
"""How far (in UAV radii) the orbit circles keep inside the ring band: a wide band of
circles lets the slot spacing change angular rates more."""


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


@jit(inline="always")
def _outside(x: float, y: float, P, margin: float) -> bool:
    return not (P[P_XMIN] + margin <= x <= P[P_XMAX] - margin
                and P[P_YMIN] + margin <= y <= P[P_YMAX] - margin)


@jit(inline="always")
def _steer_round(i, fx, fy, uav, obst, obst_ok, g_uo, kin, P) -> tuple:
    """Obstacle avoidance, applied to the summed force, last (so no other term, a bound or
    a neighbour, can push the UAV back into an obstacle). A course that would cross an
    obstacle's safety circle (surface gap < ``2·uav.radius``) turns to the circle's
    tangent, on the side the UAV already flies to (the other if a bound closes it); inside
    the circle and closing it turns hard away. Heading for the circle it also slows: a
    fixed wing's turn radius shrinks with speed.
    Pure repulsion fields have equilibria in front of obstacles and between two of them,
    where a fixed wing circles until the episode times out."""
    amag = norm2(fx, fy)
    if amag < 1e-9:
        return fx, fy
    x, y = uav[i, S_X], uav[i, S_Y]
    ux, uy = fx / amag, fy / amag
    safe = 2.0 * P[P_UAV_R]
    d0 = P[P_APF_D0_OBS]
    slow = 1.0
    hx, hy = kin[i, 0], kin[i, 1]
    # Farthest first, nearest last: between two obstacles the nearer one has the last word.
    prev = d0
    for _ in range(obst.shape[0]):
        m, g = -1, -1e9
        for k in range(obst.shape[0]):
            if obst_ok[k] and g < g_uo[i, k] < prev:
                m, g = k, g_uo[i, k]
        if m < 0:
            break
        prev = g
        cx, cy = obst[m, 0] - x, obst[m, 1] - y
        dist = max(norm2(cx, cy), 1e-9)
        rho = obst[m, 2] + P[P_UAV_R] + safe
        left = hx * cy - hy * cx > 0.0     # the obstacle is left of the heading
        # ... unless that side is closed by a bound (a UAV passing an obstacle on its
        # right passes the point centre + (ρ + safe)·(cy, −cx)/dist, on its left the other)
        # (decided early only: a late switch crosses the obstacle's bow)
        w = (rho + safe) / dist * (1.0 if left else -1.0)
        if g > 0.5 * d0 and _outside(obst[m, 0] + w * cy, obst[m, 1] - w * cx, P, safe):
            left = not left
        if hx * cx + hy * cy > 0.0 and abs(hx * cy - hy * cx) < rho:
            # heading into the circle: slow down, to turn tighter
            slow = min(slow, max((g - safe) / (d0 - safe), 0.0))
            if dist <= rho:
                # inside it and closing: the hardest turn away, whatever the course
                ux, uy = (hy, -hx) if left else (-hy, hx)
                continue
        if dist <= rho:
            if ux * cx + uy * cy > 0.0:
                ux, uy = hx, hy   # leaving along the heading; never turn back in
            continue
        if ux * cx + uy * cy <= 0.0 or abs(ux * cy - uy * cx) >= rho:
            continue  # the course leaves the safety circle alone
        # the course's tangent to the circle, on the side the UAV already flies to (its
        # heading: the course flips sides as the other terms change, the heading does not)
        off = math.asin(rho / dist)
        ang = -off if left else off
        ca, sa = math.cos(ang), math.sin(ang)
        ux, uy = (cx * ca - cy * sa) / dist, (cx * sa + cy * ca) / dist
    v_min = P[P_UAV_VMIN] / P[P_UAV_VMAX]
    amag = min(amag, v_min + (1.0 - v_min) * slow)
    return ux * amag, uy * amag


@jit(inline="always")
def _arrival_offset(px: float, py: float, sd: float, r_c: float, omega: float, ivmax: float,
                    r_out: float) -> tuple:
    """The offset from the target at which a UAV in transit (``r > r_out``) would be on
    the orbit now had it arrived already: its tangent point on the circle of radius
    ``r_c``, turned back by ``omega`` times its time to get there at full speed. A UAV on
    the ring: its own offset."""
    r = norm2(px, py)
    if r <= r_out:
        return px, py
    a = sd * (math.acos(min(r_c / r, 1.0)) - omega * math.sqrt(max(r * r - r_c * r_c, 0.0)) * ivmax)
    ca, sa = math.cos(a), math.sin(a)
    return px * ca - py * sa, px * sa + py * ca


@jit(inline="always")
def _orbit_radii(j, tgt, tgt_ok, obst, obst_ok, P) -> tuple:
    """(mid radius, half width) of the band of orbit circles round target ``j``: inside
    the ring band, inside half the distance to the nearest other target (the success test
    counts a UAV for its nearest target) and clear of the obstacles' safety circles (an
    orbit through one sends its UAV round the obstacle, a detour out of the ring)."""
    T = tgt.shape[0]
    hi = P[P_RING_OUT] - RING_MARGIN * P[P_UAV_R]
    for q in range(T):
        if q != j and tgt_ok[q]:
            hi = min(hi, 0.5 * norm2(tgt[q, S_X] - tgt[j, S_X], tgt[q, S_Y] - tgt[j, S_Y]) - P[P_UAV_R])
    for q in range(obst.shape[0]):
        if obst_ok[q]:
            hi = min(hi, norm2(obst[q, 0] - tgt[j, S_X], obst[q, 1] - tgt[j, S_Y])
                     - obst[q, 2] - 3.0 * P[P_UAV_R])
    lo = P[P_RING_IN] + RING_MARGIN * P[P_UAV_R]
    hi = max(hi, lo)
    return 0.5 * (lo + hi), 0.5 * (hi - lo)


@jit(inline="always")
def _slot_phase(j, n, sd, r_c, omega, ivmax, uav, tgt, assign, bear, rank, P) -> tuple:
    """Ranks target ``j``'s UAVs by bearing (``rank``) and returns the unit direction of
    slot 0, φ₀, the circular mean of their offsets less 2πm/n, and (cos, sin) of 2π/n. A UAV still in transit
    counts at the offset where it would be on the orbit now had it arrived already (see
    :func:`_arrival_offset`), so its ring-mates make room for it before it comes in."""
    N = uav.shape[0]
    for i in range(N):
        if assign[i] == j:
            px, py = _arrival_offset(uav[i, S_X] - tgt[j, S_X], uav[i, S_Y] - tgt[j, S_Y],
                                     sd, r_c, omega, ivmax, P[P_RING_OUT])
            bear[i] = _pseudo_angle(px, py)
    c1, s1 = math.cos(2.0 * math.pi / n), math.sin(2.0 * math.pi / n)
    fx, fy = 0.0, 0.0
    for i in range(N):
        if assign[i] == j:
            rank[i] = _bearing_rank(assign, bear, i, j, N)
            px, py = uav[i, S_X] - tgt[j, S_X], uav[i, S_Y] - tgt[j, S_Y]
            px, py = _arrival_offset(px, py, sd, r_c, omega, ivmax, P[P_RING_OUT])
            ir = 1.0 / max(norm2(px, py), 1e-9)
            c, sn = _rot_pow(c1, s1, rank[i])
            fx += (px * c + py * sn) * ir      # e^{i(bearing − 2πm/n)}
            fy += (py * c - px * sn) * ir
    fn = norm2(fx, fy)
    fx, fy = (fx / fn, fy / fn) if fn > 1e-9 else (1.0, 0.0)
    return fx, fy, c1, s1


@jit(inline="always")
def _attract(j, uav, tgt, tgt_ok, obst, obst_ok, P, kin, tv, assign, bear, rank, out) -> None:
    """``out[i]`` ← the attraction of each UAV allocated to target ``j``: a guidance field
    onto a circle around the target (fixed wings cannot hover, so "being at the slot"
    means orbiting). Slots are kept spaced by the circle's radius and the speed together:
    a UAV behind its slot flies an inner circle at full speed, one ahead an outer circle
    slowly (angular rate v/r: ×4 between the two, where speed alone gives ×2 and can
    barely slow down above min_speed)."""
    N = uav.shape[0]
    eps = P[P_APF_EPS]
    r_mid = 0.5 * (P[P_RING_IN] + P[P_RING_OUT])
    ivmax = 1.0 / P[P_UAV_VMAX]
    v_min = P[P_UAV_VMIN] * ivmax
    s_orbit = 0.5 * (1.0 + v_min)
    band_w = 0.5 * (P[P_RING_OUT] - P[P_RING_IN])
    n = 0
    spin = 0.0
    for i in range(N):
        if assign[i] == j:
            px, py = uav[i, S_X] - tgt[j, S_X], uav[i, S_Y] - tgt[j, S_Y]
            spin += (px * kin[i, 3] - py * kin[i, 2]) / max(norm2(px, py), 1e-9)
            n += 1
    if n == 0:
        return
    # Orbit the way the UAVs already turn about the target (their mean angular
    # momentum): no UAV is ever told to reverse a turn it has started.
    sd = 1.0 if spin >= 0.0 else -1.0
    tvx, tvy = tv[j, 0] * ivmax, tv[j, 1] * ivmax
    r_c, band = _orbit_radii(j, tgt, tgt_ok, obst, obst_ok, P)
    omega = s_orbit / (ivmax * r_c)  # the orbit's angular rate, rad/s
    fx, fy, c1, s1 = _slot_phase(j, n, sd, r_c, omega, ivmax, uav, tgt, assign, bear, rank, P)
    for i in range(N):
        if assign[i] != j:
            continue
        px, py = uav[i, S_X] - tgt[j, S_X], uav[i, S_Y] - tgt[j, S_Y]
        r = max(norm2(px, py), 1e-9)
        c, sn = _rot_pow(c1, s1, rank[i])
        sx, sy = fx * c - fy * sn, fx * sn + fy * c  # the slot's direction
        # > 0: ahead of the slot in the orbit's direction (n = 1: never ahead)
        ax, ay = _arrival_offset(px, py, sd, r_c, omega, ivmax, P[P_RING_OUT])
        err = 0.0 if n == 1 else sd * math.atan2(sx * ay - sy * ax, sx * ax + sy * ay)
        rc = r_c + band * min(max(eps * err, -1.0), 1.0)
        if r >= rc:
            # outside: along the tangent to the circle that joins it in the orbit's
            # direction, so a fixed wing arrives already turning, without overshoot
            ta = sd * math.asin(rc / r)
            h, g = math.cos(ta), math.sin(ta)
        else:
            h = max((r - rc) / band_w, -1.0)   # inside: outward, then tangential
            g = sd * math.sqrt(1.0 - h * h)
        dx = (-h * px - g * py) / r   # h: inward part, g: along the orbit
        dy = (-h * py + g * px) / r
        near = min(max((r - r_mid) / (2.0 * r_mid), 0.0), 1.0)
        spd = near + (1.0 - near) * min(max(s_orbit - eps * err, v_min), 1.0)
        out[i, 0] = spd * dx + tvx
        out[i, 1] = spd * dy + tvy


@jit(inline="always")
def _repel(i, uav, uav_ok, P, d_uu, kin) -> tuple:
    """The repulsion on UAV ``i`` from the other UAVs, at their closest approach within
    the horizon (straight flight: fixed wings cannot stop, so a neighbour is repelled
    before it is near), and from the four bounds."""
    N = uav.shape[0]
    eta = P[P_APF_ETA]
    two_r = 2.0 * P[P_UAV_R]
    x, y = uav[i, S_X], uav[i, S_Y]
    fx, fy = 0.0, 0.0
    vxi, vyi = kin[i, 2], kin[i, 3]
    reach = 2.0 * P[P_UAV_VMAX] * P[P_APF_HORIZON]  # no closer than this within the horizon
    for u in range(N):
        if u != i and uav_ok[u] and d_uu[i, u] - two_r < P[P_APF_D0_UAV] + reach:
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
    return fx, fy


@jit
def apf_force(uav, uav_ok, tgt, tgt_ok, obst, obst_ok, P, d_ut, d_uu, g_uo, near, kin, tv,
              assign, bear, rank, count, pair_d, pair_k, out):
    """``out[N, 2]`` = the force on each UAV. Scratch: ``assign``, ``bear``, ``rank`` [N],
    ``count`` [T], ``pair_d``, ``pair_k`` [N·T].
    Call :func:`uavbridge.sim.world.geometry` first for the tables."""
    N, T = uav.shape[0], tgt.shape[0]
    allocate(uav_ok, tgt_ok, d_ut, near, int(P[P_K]), assign, rank, count, pair_d, pair_k)
    for i in range(N):
        out[i, 0] = 0.0
        out[i, 1] = 0.0
    for j in range(T):
        _attract(j, uav, tgt, tgt_ok, obst, obst_ok, P, kin, tv, assign, bear, rank, out)
    for i in range(N):
        if not uav_ok[i]:
            continue
        fx, fy = _repel(i, uav, uav_ok, P, d_uu, kin)
        fx, fy = _steer_round(i, fx + out[i, 0], fy + out[i, 1], uav, obst, obst_ok, g_uo, kin, P)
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
