"""A validated :class:`~uavbridge.mission.Mission` packed into flat arrays for the kernels.

Compiled code takes a float64 vector ``P`` indexed by the constants below instead of a
Python object; this module is the only place that knows both sides.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from uavbridge.sim.vehicle import pack_limits

from uavbridge.mission import Mission

# Indices into P, numbered by their order here: plain int constants, which compiled code
# folds and type checkers see (unpacking fails at import if the count is off).
(
    P_XMIN, P_XMAX, P_YMIN, P_YMAX, P_CX, P_CY, P_L, P_DT, P_MAX_STEPS,
    P_KIND, P_K, P_RING_IN, P_RING_OUT, P_TOL, P_HOLD,
    P_UAV_R, P_TGT_R, P_DET_R, P_VIEW_HALF, P_UAV_VMAX, P_UAV_VMIN, P_UAV_ALT,
    P_R_TASK, P_R_DET, P_R_STEP, P_R_COL, P_R_OOB,
    P_APF_EPS, P_APF_ETA, P_APF_D0_OBS, P_APF_D0_UAV, P_APF_D0_B, P_APF_HORIZON, P_APF_FMAX,
    P_TGT_MODEL, P_WP_R, P_TGT_RX0, P_TGT_RX1, P_TGT_RY0, P_TGT_RY1,
    P_TGT_SX0, P_TGT_SX1, P_TGT_SY0, P_TGT_SY1,
    P_UAV_SX0, P_UAV_SX1, P_UAV_SY0, P_UAV_SY1, P_SPAWN_HEADING,
    P_ORND_N, P_ORND_RMIN, P_ORND_RMAX, P_ORND_X0, P_ORND_X1, P_ORND_Y0, P_ORND_Y1, P_ORND_CLEAR,
    P_SPAWN_SEP, P_WITH_FORCE, P_TGT_SEP, P_FAIL_CONTINUES, P_R_FAIL,
    P_SHIELD, P_SH_HORIZON, P_SH_MARGIN, P_SH_TURN,
) = range(66)
P_DIM = 66

KIND_ENCIRCLE, KIND_REACH = 0, 1
MODEL_STATIC, MODEL_ROUTE, MODEL_RANDOM = 0, 1, 2

# The safety shield's settings (sim/shield.py), tuned on the validation seed 8.
SHIELD_HORIZON_S = 4.0   # prediction horizon (s)
SHIELD_MARGIN = 0.01     # units added to every clearance
SHIELD_TURN = 0.8        # predicted turn rate / limit: room for the real vehicle's roll lag


@dataclass(frozen=True)
class Packed:
    """Everything a kernel needs to know about a mission."""

    P: np.ndarray
    uav_lim: np.ndarray
    tgt_lim: np.ndarray
    route: np.ndarray
    """[W, 2] waypoints of the ``route`` motion model (W ≥ 1; unused otherwise)."""
    fixed_obstacles: np.ndarray
    """[F, 3] x, y, radius."""
    n_uavs: int
    n_targets: int
    n_obstacles: int


def pack(m: Mission, with_force: bool = True, shield: bool = True) -> Packed:
    """``with_force=False`` skips the potential-field force (only MCDDPG and the apf
    expert read it), which saves about a third of a step; ``shield=False`` passes the
    policy's setpoints to the vehicles unfiltered."""
    P = np.zeros(P_DIM)
    P[P_WITH_FORCE] = float(with_force)
    P[P_SHIELD] = float(shield)
    P[P_SH_HORIZON], P[P_SH_MARGIN], P[P_SH_TURN] = SHIELD_HORIZON_S, SHIELD_MARGIN, SHIELD_TURN
    b = m.world.bounds
    P[P_XMIN], P[P_XMAX], P[P_YMIN], P[P_YMAX] = b.x.min, b.x.max, b.y.min, b.y.max
    P[P_CX], P[P_CY] = 0.5 * (b.x.min + b.x.max), 0.5 * (b.y.min + b.y.max)
    P[P_L] = m.extent
    P[P_DT] = m.world.dt
    P[P_MAX_STEPS] = m.world.max_steps
    P[P_KIND] = KIND_ENCIRCLE if m.task.kind == "encircle" else KIND_REACH
    P[P_K] = m.task.uavs_per_target
    P[P_RING_IN], P[P_RING_OUT] = m.task.ring.inner, m.task.ring.outer
    P[P_TOL] = math.radians(m.task.angle_tolerance_deg)
    P[P_HOLD] = m.task.hold_steps
    P[P_UAV_R], P[P_TGT_R] = m.uav.radius, m.targets.radius
    P[P_DET_R] = m.uav.detection_radius
    P[P_VIEW_HALF] = math.radians(m.uav.view_angle_deg) / 2
    P[P_UAV_VMAX], P[P_UAV_VMIN] = m.uav.max_speed, m.uav.min_speed
    P[P_UAV_ALT] = m.world.altitude
    r = m.rewards
    P[P_R_TASK], P[P_R_DET], P[P_R_STEP] = r.task_completion, r.target_detection, r.step
    P[P_R_COL], P[P_R_OOB] = r.collision, r.out_of_bounds
    P[P_FAIL_CONTINUES] = float(r.on_failure == "continue")
    P[P_R_FAIL] = r.failure_penalty
    a = m.apf
    P[P_APF_EPS], P[P_APF_ETA] = a.attraction, a.repulsion
    P[P_APF_D0_OBS], P[P_APF_D0_UAV], P[P_APF_D0_B] = a.d0_obstacle, a.d0_uav, a.d0_bounds
    P[P_APF_HORIZON], P[P_APF_FMAX] = a.horizon, a.max_force
    mo = m.targets.motion
    P[P_TGT_MODEL] = {"static": MODEL_STATIC, "route": MODEL_ROUTE,
                      "random_waypoints": MODEL_RANDOM}[mo.model]
    P[P_WP_R] = mo.waypoint_radius
    P[P_TGT_SEP] = mo.separation or 0.0
    reg = mo.region or m.targets.spawn
    P[P_TGT_RX0], P[P_TGT_RX1], P[P_TGT_RY0], P[P_TGT_RY1] = reg.x.min, reg.x.max, reg.y.min, reg.y.max
    s = m.targets.spawn
    P[P_TGT_SX0], P[P_TGT_SX1], P[P_TGT_SY0], P[P_TGT_SY1] = s.x.min, s.x.max, s.y.min, s.y.max
    s = m.uav.spawn
    P[P_UAV_SX0], P[P_UAV_SX1], P[P_UAV_SY0], P[P_UAV_SY1] = s.x.min, s.x.max, s.y.min, s.y.max
    h = m.uav.spawn_heading_deg
    P[P_SPAWN_HEADING] = math.nan if h is None else math.radians(h)
    P[P_SPAWN_SEP] = m.uav.spawn_separation
    ro = m.obstacles.random
    if ro is not None:
        P[P_ORND_N] = ro.count
        P[P_ORND_RMIN], P[P_ORND_RMAX] = ro.radius.min, ro.radius.max
        rr = ro.region
        P[P_ORND_X0], P[P_ORND_X1], P[P_ORND_Y0], P[P_ORND_Y1] = rr.x.min, rr.x.max, rr.y.min, rr.y.max
        P[P_ORND_CLEAR] = ro.clearance
    route = np.array(mo.waypoints, dtype=np.float64).reshape(-1, 2)
    if len(route) == 0:
        route = np.zeros((1, 2))
    fixed = np.array([[c.x, c.y, c.radius] for c in m.obstacles.fixed],
                     dtype=np.float64).reshape(-1, 3)
    mpu = m.world.metres_per_unit
    return Packed(P=P, uav_lim=pack_limits(m.uav, mpu), tgt_lim=pack_limits(m.targets, mpu),
                  route=route, fixed_obstacles=fixed, n_uavs=m.uav.count,
                  n_targets=m.targets.count, n_obstacles=m.num_obstacles)
