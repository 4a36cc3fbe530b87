"""The observation predicted over the delays it meets: one definition for env and bridge.

On the realistic vehicle a decision sees positions that are old (GPS latency plus the hold
between fixes) and its setpoint acts later still (link delay and decision jitter): on
average ``gps_lag + ½ fix period + setpoint_delay + ½ jitter`` — 0.43 s with the default
``sensors:`` ranges, close to one decision. A memoryless policy then steers for where it
was. Led by ``τ``, the observation is predicted to the instant its setpoint acts — the
ground-station side of what an EKF's delayed-fusion horizon does for GPS lag (ArduPilot
EKF3 ``EK3_GPS_DELAY``): own position and the walls move along the own velocity (heading ×
airspeed), every neighbour along its own velocity, targets (telemetry sends them as truth)
by the setpoint's delay only, obstacles stay. Slots are not re-sorted.

The lead is a function of the mission's sensor ranges, the same for the env and the
bridge (``expected_lead``), so ``eval`` and ``fly`` give the policy the same input for the
same sensed world; the ideal step and ``--nominal`` have no delay and no lead.
"""

from __future__ import annotations

import numpy as np

from uavbridge.sim.obs_spec import (
    K_OBSTACLES, K_TARGETS, K_UAVS, OBS_OFF, OBS_W, OBSTACLE, OWN, OWN_OFF, TARGET, TGT_OFF,
    TGT_W, UAV, UAV_OFF, UAV_W,
)

LEADS = ("auto", "off")
"""``--lead`` values besides a number of seconds."""


def _at(fields, off: int = 0) -> dict[str, int]:
    return {f.name: off + i for i, f in enumerate(fields)}


_O, _T, _U, _B = _at(OWN, OWN_OFF), _at(TARGET), _at(UAV), _at(OBSTACLE)


def expected_lead(sensors) -> tuple[float, float]:
    """→ (own-state age at the instant a setpoint acts, the setpoint's own delay), seconds:
    the middle of each ``sensors:`` range (a ``mission_realism.Sensors``)."""
    def mid(r) -> float:
        return 0.5 * (r.min + r.max) * 1e-3
    sp = mid(sensors.setpoint_delay_ms) + 0.5 * sensors.decision_jitter_ms * 1e-3
    return mid(sensors.gps_lag_ms) + 0.5 / sensors.gps_rate_hz + sp, sp


def parse_lead(value: str | float | None) -> float | None:
    """A ``--lead`` value → seconds, or ``None`` for ``auto``; raises ``ValueError``."""
    if value is None or value == "auto":
        return None
    if value == "off":
        return 0.0
    try:
        s = float(value)
    except (TypeError, ValueError):
        s = float("nan")
    if not 0.0 <= s <= 2.0:
        raise ValueError(f"lead must be auto, off or 0–2 seconds, got {value!r}")
    return s


def lead_observation(obs: np.ndarray, extent: float, max_speed: float, tau: float,
                     tau_target: float) -> None:
    """Lead ``obs`` [..., OBS_DIM] (lengths / ``extent``, speeds / ``max_speed``) in place:
    own state and neighbours by ``tau`` s, targets by ``tau_target`` s."""
    if tau == 0.0 and tau_target == 0.0:
        return  # bit for bit the observation itself
    o, k = obs, max_speed / extent
    sp = o[..., _O["speed"]] * (k * tau)
    sx, sy = o[..., _O["cos_psi"]] * sp, o[..., _O["sin_psi"]] * sp
    o[..., _O["x"]] += sx
    o[..., _O["y"]] += sy
    o[..., _O["wall_xmin"]] += sx
    o[..., _O["wall_xmax"]] -= sx
    o[..., _O["wall_ymin"]] += sy
    o[..., _O["wall_ymax"]] -= sy
    for b in range(TGT_OFF, TGT_OFF + K_TARGETS * TGT_W, TGT_W):
        p = o[..., b + _T["present"]]
        dx, dy = b + _T["dx"], b + _T["dy"]
        o[..., dx] += p * (o[..., b + _T["vx"]] * (k * tau_target) - sx)
        o[..., dy] += p * (o[..., b + _T["vy"]] * (k * tau_target) - sy)
        o[..., b + _T["dist"]] = p * np.hypot(o[..., dx], o[..., dy])
    for b in range(UAV_OFF, UAV_OFF + K_UAVS * UAV_W, UAV_W):
        # both ends led: the offset moves by the relative velocity
        p = o[..., b + _U["present"]]
        dx, dy = b + _U["dx"], b + _U["dy"]
        o[..., dx] += p * o[..., b + _U["dvx"]] * (k * tau)
        o[..., dy] += p * o[..., b + _U["dvy"]] * (k * tau)
        o[..., b + _U["dist"]] = p * np.hypot(o[..., dx], o[..., dy])
    for b in range(OBS_OFF, OBS_OFF + K_OBSTACLES * OBS_W, OBS_W):
        p = o[..., b + _B["present"]]
        dx, dy = b + _B["dx"], b + _B["dy"]
        d0 = np.hypot(o[..., dx], o[..., dy])
        o[..., dx] -= p * sx
        o[..., dy] -= p * sy
        o[..., b + _B["gap"]] += p * (np.hypot(o[..., dx], o[..., dy]) - d0)
