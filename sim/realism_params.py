"""The realistic vehicle's parameters packed into one float64 row per vehicle.

Guidance (``guidance.py``), airframe (``airframe.py``), wind (``wind.py``) and sensors
(``sensors.py``) read a row ``q`` indexed by the constants below, in env units (u, u/s) and
radians; the mission gives SI units and degrees (``uavbridge/mission_realism.py``) and
:func:`pack_ranges` converts them once. A parameter the mission gives as a range is drawn
per episode: :func:`draw_row` (compiled, counter-based, so the env can draw inside its
kernels) fills a row from ``lo``/``hi`` and derives the dependent columns.
"""

from __future__ import annotations

import math

import numpy as np

from uavbridge.mission import Mission
from uavbridge.mission_realism import Response, Sensors, Wind
from uavbridge.sim.jit import jit
from uavbridge.sim.rng import uniform
from uavbridge.sim.vehicle import G

_NAMES = (
    "H",           # physics step, s
    "G",           # gravity, u/s²
    "ROLL_TAU",    # s, bank time constant (RLL2SRV_TCONST / FW_R_TC)
    "ROLL_RMAX",   # rad/s, bank rate limit (0 = none)
    "BANK_MAX",    # rad, bank demand limit (LIM_ROLL_CD)
    "NAV_K",       # 1/s, lateral guidance gain: a = NAV_K · V · sin η
    "HDG_P",       # rad of bank per rad of heading error (ArduPlane GUIDED_P, held heading)
    "V_TAU",       # s, airspeed time constant
    "AMAX",        # u/s², airspeed rate limit
    "VMIN",        # u/s, airspeed demand limits (ARSPD_FBW_MIN / MAX)
    "VMAX",
    "ALT_TAU",     # s, height time constant
    "CLIMB",       # m/s, climb / sink rate limit
    "WIND_SPD",    # u/s, mean wind speed
    "WIND_DIR",    # rad, where the wind blows FROM, clockwise from north
    "WIND_E",      # u/s, mean wind velocity east / north (derived)
    "WIND_N",
    "GUST_SIG",    # u/s, Dryden σ_u = σ_v
    "GUST_LU",     # u, Dryden scale lengths L_u, L_v (derived from the altitude)
    "GUST_LV",
    "GPS_EVERY",   # physics ticks between GPS fixes
    "GPS_LAG",     # s, GPS latency
    "GPS_LAG_TICKS",  # derived: round(GPS_LAG / H)
    "GPS_NOISE",   # u, σ per axis
    "VEL_NOISE",   # u/s, σ per axis
    "ALT_NOISE",   # m
    "HDG_NOISE",   # rad
    "ATT_NOISE",   # rad
    "SP_DELAY",    # s, setpoint delay (the env's link model)
    "JITTER",      # s, the most a decision's setpoint arrives later still (uniform)
)
(Q_H, Q_G, Q_ROLL_TAU, Q_ROLL_RMAX, Q_BANK_MAX, Q_NAV_K, Q_HDG_P, Q_V_TAU, Q_AMAX, Q_VMIN, Q_VMAX,
 Q_ALT_TAU, Q_CLIMB, Q_WIND_SPD, Q_WIND_DIR, Q_WIND_E, Q_WIND_N, Q_GUST_SIG, Q_GUST_LU,
 Q_GUST_LV, Q_GPS_EVERY, Q_GPS_LAG, Q_GPS_LAG_TICKS, Q_GPS_NOISE, Q_VEL_NOISE, Q_ALT_NOISE,
 Q_HDG_NOISE, Q_ATT_NOISE, Q_SP_DELAY, Q_JITTER) = range(len(_NAMES))
Q_DIM = len(_NAMES)
Q_INDEX = {n: k for k, n in enumerate(_NAMES)}

PROFILES = ("ardupilot", "px4")
DEFAULT_BANK_DEG = 45.0  # ArduPlane's LIM_ROLL_CD = 4500 where the mission sets no bank limit


def bank_limit_deg(m: Mission) -> float:
    """The vehicle's bank limit: the mission's ``max_bank_deg``, else ArduPlane's 45°."""
    return m.uav.max_bank_deg or DEFAULT_BANK_DEG


def lateral_accel_limit(m: Mission) -> float:
    """m/s²: the centripetal acceleration of a level turn at the bank limit, ``g·tan φ``."""
    return G * math.tan(math.radians(bank_limit_deg(m)))


def dryden_scales(alt_m: float) -> tuple[float, float]:
    """Low-altitude Dryden scale lengths ``(L_u, L_v)`` in metres at height ``alt_m``,
    MIL-HDBK-1797 (and MIL-F-8785C for ``L_u``): ``L_u = 2·L_v = h / (0.177 + 0.000823·h)^1.2``
    with ``h`` in feet (≥ 10 ft)."""
    h_ft = max(alt_m / 0.3048, 10.0)
    lu_ft = h_ft / (0.177 + 0.000823 * h_ft) ** 1.2
    return lu_ft * 0.3048, 0.5 * lu_ft * 0.3048


def nav_k(profile: str, period: float, damping: float) -> float:
    """``K`` of ``a = K · V · sin η``. ArduPlane's L1: ``a = 2V²/L1 · sin η`` with
    ``L1 = period·damping·V/π``, so ``K = 2π / (period·damping)``. PX4 (NPFG-like
    proportional course gain): ``K = 4π·damping / period``."""
    if profile == "px4":
        return 4.0 * math.pi * damping / period
    return 2.0 * math.pi / (period * damping)


def nav_params(m: Mission, profile: str) -> tuple[float, float]:
    """The mission's (period, damping) of the profile's lateral guidance (L1 or NPFG)."""
    r = m.uav.response or Response()
    return (r.npfg_period, r.npfg_damping) if profile == "px4" else (r.l1_period, r.l1_damping)


# what ``nominal`` turns off: wind (mean and gusts) and every sensor and link effect
_NOMINAL_ZERO = (Q_WIND_SPD, Q_GUST_SIG, Q_GPS_LAG, Q_GPS_NOISE, Q_VEL_NOISE, Q_ALT_NOISE,
                 Q_HDG_NOISE, Q_ATT_NOISE, Q_SP_DELAY, Q_JITTER)


def pack_ranges(m: Mission, profile: str = "ardupilot", physics_hz: float = 50.0,
                nominal: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """``(lo, hi)``, each ``[Q_DIM]``: a drawn row lies between them (equal where fixed).
    ``nominal``: calm air and perfect, instant sensing and link; the airframe keeps its
    response with the roll time constant at the middle of its range."""
    if profile not in PROFILES:
        raise ValueError(f"profile must be one of {', '.join(PROFILES)}, got {profile!r}")
    mpu = m.world.metres_per_unit
    r = m.uav.response or Response()
    w = m.world.wind or Wind()
    s = m.sensors or Sensors()
    lo, hi = np.zeros(Q_DIM), np.zeros(Q_DIM)

    def put(k: int, a: float, b: float | None = None) -> None:
        lo[k], hi[k] = a, a if b is None else b

    h = 1.0 / physics_hz
    put(Q_H, h)
    put(Q_G, G / mpu)
    tau = r.px4_roll_tau if profile == "px4" else r.roll_tau
    put(Q_ROLL_TAU, tau.min, tau.max)
    put(Q_ROLL_RMAX, math.radians(r.roll_rate_max_deg))
    put(Q_BANK_MAX, math.radians(bank_limit_deg(m)))
    put(Q_NAV_K, nav_k(profile, *nav_params(m, profile)))
    put(Q_HDG_P, math.radians(r.guided_p / 100.0))
    put(Q_V_TAU, r.airspeed_tau)
    put(Q_AMAX, m.uav.max_accel)
    put(Q_VMIN, m.uav.min_speed)
    put(Q_VMAX, m.uav.max_speed)
    put(Q_ALT_TAU, r.altitude_tau)
    put(Q_CLIMB, m.uav.max_climb_rate)
    put(Q_WIND_SPD, w.speed.min / mpu, w.speed.max / mpu)
    put(Q_WIND_DIR, math.radians(w.direction_deg.min), math.radians(w.direction_deg.max))
    put(Q_GUST_SIG, w.gusts.min / mpu, w.gusts.max / mpu)
    lu, lv = dryden_scales(m.world.altitude)
    put(Q_GUST_LU, lu / mpu)
    put(Q_GUST_LV, lv / mpu)
    put(Q_GPS_EVERY, max(1.0, round(physics_hz / s.gps_rate_hz)))
    put(Q_GPS_LAG, s.gps_lag_ms.min * 1e-3, s.gps_lag_ms.max * 1e-3)
    put(Q_GPS_NOISE, s.gps_noise_m.min / mpu, s.gps_noise_m.max / mpu)
    put(Q_VEL_NOISE, s.gps_vel_noise / mpu)
    put(Q_ALT_NOISE, s.alt_noise_m)
    put(Q_HDG_NOISE, math.radians(s.heading_noise_deg))
    put(Q_ATT_NOISE, math.radians(s.attitude_noise_deg))
    put(Q_SP_DELAY, s.setpoint_delay_ms.min * 1e-3, s.setpoint_delay_ms.max * 1e-3)
    put(Q_JITTER, s.decision_jitter_ms * 1e-3)
    if nominal:
        put(Q_ROLL_TAU, 0.5 * (tau.min + tau.max))
        for k in _NOMINAL_ZERO:
            put(k, 0.0)
    return lo, hi


def max_lag_ticks(hi: np.ndarray) -> int:
    """Ring-buffer depth the sensors need for the largest latency a row can draw."""
    return int(round(hi[Q_GPS_LAG] / hi[Q_H]))


@jit
def derive_row(q: np.ndarray) -> None:
    """Fill the derived columns of a row from its base columns (after a draw or an edit)."""
    q[Q_WIND_E] = -q[Q_WIND_SPD] * math.sin(q[Q_WIND_DIR])  # "from" → the way it blows
    q[Q_WIND_N] = -q[Q_WIND_SPD] * math.cos(q[Q_WIND_DIR])
    q[Q_GPS_LAG_TICKS] = round(q[Q_GPS_LAG] / q[Q_H])


@jit
def draw_row(key, lo: np.ndarray, hi: np.ndarray, q: np.ndarray) -> None:
    """One episode's row: each column uniform in ``[lo, hi]`` from ``key`` (counter = column)."""
    for k in range(q.shape[0]):
        q[k] = lo[k] if hi[k] == lo[k] else uniform(key, k, lo[k], hi[k])
    derive_row(q)
