"""The env's realistic vehicle: ``sim/fleet.py``'s per-vehicle pieces, batched over envs.

Per decision (``world.dt``) each vehicle flies its setpoint through guidance and the
kinematic airframe (:func:`~uavbridge.sim.fleet.vehicle_fly_with`) in ``CF_NSUB`` physics
sub-steps; the setpoint of this decision reaches it after the link delay (``Q_SP_DELAY`` +
a uniform jitter up to ``Q_JITTER``, rounded to a sub-step) and the previous one is flown
until then. Gusts advance once per decision (their time constants are ~10 s; the
Gauss–Markov stages are exact for any step).

The observation is built from what the bridge would see at the decision instant
(``bridge/fleet.py``: GLOBAL_POSITION_INT as the SITL fills it from ``sim/sensors.py``):
position and ground velocity of the latest GPS fix — fixes every ``1/gps_rate_hz``,
staggered by ``CF_STAGGER`` per vehicle as the SITL's physics ticks stagger them, each
reporting the true state ``Q_GPS_LAG`` earlier (interpolated in a ring buffer of the
sub-steps) plus noise — the nose's heading plus heading noise, and the groundspeed of the
fix as speed (``hypot(vn, ve)``, what the bridge puts in ``S_V``). Targets are truth, as
the SITL's tracker sends them. Noise is counter-based (``noise.gauss``): a fix's noise is
the same whenever it is read.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from uavbridge.mission import Mission
from uavbridge.sim.airframe import A_PHI, A_VGX, A_VGY, AF_DIM
from uavbridge.sim.fleet import vehicle_constants, vehicle_fly_with, vehicle_reset, world_draw
from uavbridge.sim.guidance import guided_law
from uavbridge.sim.jit import jit
from uavbridge.sim.noise import STREAM_SENSORS, STREAM_WIND, gauss, stream_key
from uavbridge.sim.realism_params import (
    Q_ALT_NOISE,
    Q_DIM,
    Q_GPS_LAG,
    Q_GPS_NOISE,
    Q_HDG_NOISE,
    Q_JITTER,
    Q_SP_DELAY,
    Q_VEL_NOISE,
    Q_WIND_E,
    Q_WIND_N,
    pack_ranges,
)
from uavbridge.sim.rng import uniform
from uavbridge.sim.shield import (
    KN_DIM, KN_PHI, KN_PSI_SP, KN_V_SP, KN_VAIR, KN_VX, KN_VY, KN_WE, KN_WN, ideal_model,
    realistic_model,
)
from uavbridge.sim.vehicle import S_ALT, S_PSI, S_V, S_W, S_X, S_Y, STATE_DIM, wrap_angle
from uavbridge.sim.wind import WS_DIM, WS_E, WS_N, wind_advance

FIDELITIES = ("real", "env")
SUBSTEPS = 10
"""Physics sub-steps per 0.5 s decision (20 Hz); ``tests/test_env_realism.py`` measures
the state error against the SITL's 50 Hz."""
SITL_TICK_S = 0.02  # the SITL's physics step: its GPS fixes are staggered by one per vehicle

(CF_ON, CF_NSUB, CF_H, CF_LAW, CF_ACCEL, CF_GPS_PERIOD, CF_STAGGER, CF_ALT, CF_GROUND) = range(9)
CF_DIM = 9
_H_X, _H_Y, _H_VX, _H_VY = range(4)  # ring-buffer columns
_HDG_COUNTER = 1 << 40  # heading-noise counters, clear of the fixes' 4·fix + 0…3
_JITTER_COUNTER = 1 << 41


class Real(NamedTuple):
    """The realistic vehicles of ``E`` envs × ``N`` UAVs (a 1-env stub when off)."""

    af: np.ndarray      # [E, N, AF_DIM] true rows (airframe.py layout)
    Q: np.ndarray       # [E, Q_DIM] the world's realism row (realism_params.py)
    WS: np.ndarray      # [E, N, WS_DIM] gust states
    keys: np.ndarray    # [E, N, 2] uint64 wind / sensor streams
    hist: np.ndarray    # [E, N, K, 4] x, y, ground velocity of the last K sub-steps
    sensed: np.ndarray  # [E, N, STATE_DIM] what the bridge would see (the obs' input)
    prev: np.ndarray    # [E, N, 2] the setpoint (heading, speed) flown until the new one lands
    lo: np.ndarray      # [Q_DIM] draw ranges
    hi: np.ndarray
    cfg: np.ndarray     # [CF_DIM]
    kin: np.ndarray     # [E, N, shield.KN_DIM] the shield's view beyond the sensed row
    sq: np.ndarray      # [Q_DIM] the shield's vehicle row (shield.realistic_model)
    sk: np.ndarray      # [shield.SK_DIM] its configuration (zeros: the ideal step)


def alloc_real(m: Mission, E: int, N: int, on: bool, profile: str = "ardupilot",
               nominal: bool = False, substeps: int = SUBSTEPS, speed: str = "ground") -> Real:
    """Arrays and configuration for ``on`` (else a stub the kernels never touch).
    ``speed``: what the policy's speed means (``sim/wind_triangle.py``)."""
    dt = m.world.dt
    lo, hi = pack_ranges(m, profile, substeps / dt, nominal)
    cfg = np.zeros(CF_DIM)
    h = dt / substeps
    period = 1.0 / (m.sensors.gps_rate_hz if m.sensors else 5.0)
    cfg[CF_ON], cfg[CF_NSUB], cfg[CF_H] = float(on), substeps, h
    cfg[CF_LAW], cfg[CF_ACCEL] = guided_law(m, profile)
    cfg[CF_GPS_PERIOD], cfg[CF_STAGGER], cfg[CF_ALT] = period, SITL_TICK_S, m.world.altitude
    cfg[CF_GROUND] = float(speed == "ground")
    if nominal:  # perfect sensing: a fix of every sub-step, the decision instant's
        cfg[CF_GPS_PERIOD], cfg[CF_STAGGER] = h, 0.0
    depth = int(math.ceil((period + hi[Q_GPS_LAG]) / h)) + 3
    sq, sk = realistic_model(m, profile, nominal, cfg[CF_GPS_PERIOD]) if on else ideal_model()
    if not on:
        E, depth = 1, 1
    return Real(np.zeros((E, N, AF_DIM)), np.zeros((E, Q_DIM)), np.zeros((E, N, WS_DIM)),
                np.zeros((E, N, 2), np.uint64), np.zeros((E, N, depth, 4)),
                np.zeros((E, N, STATE_DIM)), np.zeros((E, N, 2)), lo, hi, cfg,
                np.zeros((E, N, KN_DIM)), sq, sk)


@jit(inline="always")
def real_reset(e, key, uav, rl):
    """A new episode of env ``e`` (episode key ``key``, the SITL's ``RealisticFleet.reset``
    key): draw the world's row, start every vehicle of ``uav`` (its spawned true states)
    level in its wind, fill its sensor history and sensed row."""
    q = rl.Q[e]
    wkey = world_draw(key, rl.lo, rl.hi, q)
    for i in range(uav.shape[0]):
        rl.keys[e, i, 0] = stream_key(wkey, i, STREAM_WIND)
        rl.keys[e, i, 1] = stream_key(wkey, i, STREAM_SENSORS)
        s = rl.af[e, i]
        vehicle_reset(s, uav[i, S_X], uav[i, S_Y], uav[i, S_ALT], uav[i, S_PSI], uav[i, S_V],
                      q, rl.WS[e, i], rl.keys[e, i, 0])
        hist = rl.hist[e, i]
        for k in range(hist.shape[0]):
            hist[k, _H_X], hist[k, _H_Y] = s[S_X], s[S_Y]
            hist[k, _H_VX], hist[k, _H_VY] = s[A_VGX], s[A_VGY]
        rl.prev[e, i, 0], rl.prev[e, i, 1] = s[S_PSI], s[S_V]
    real_sense(e, 0, rl)


@jit(inline="always")
def real_fly(e, step, uav, cmd, rl):
    """Decision ``step`` (0-based) of env ``e``: every vehicle flies ``cmd[N, 2]`` (heading,
    speed) for one decision; ``uav`` (true, STATE_DIM) is read first (so an edited state is
    flown on) and written back."""
    cfg, q = rl.cfg, rl.Q[e]
    n, h = int(cfg[CF_NSUB]), cfg[CF_H]
    law, accel, alt = int(cfg[CF_LAW]), cfg[CF_ACCEL], cfg[CF_ALT]
    delay = q[Q_SP_DELAY]
    if q[Q_JITTER] > 0.0:
        delay += uniform(rl.keys[e, 0, 1], _JITTER_COUNTER + step, 0.0, q[Q_JITTER])
    k_new = int(round(delay / h))
    t0 = step * n
    consts = vehicle_constants(q, law, accel)  # the world's row: fixed over the decision
    for i in range(uav.shape[0]):
        s, ws, hist = rl.af[e, i], rl.WS[e, i], rl.hist[e, i]
        for d in range(STATE_DIM):
            s[d] = uav[i, d]
        wind_advance(ws, q, s[S_V], rl.keys[e, i, 0], step + 1, n * h)
        K = hist.shape[0]
        for k in range(n):
            if k < k_new:
                c, v = rl.prev[e, i, 0], rl.prev[e, i, 1]
            else:
                c, v = cmd[i, 0], cmd[i, 1]
            vehicle_fly_with(s, c, v, alt, law, q, ws[WS_E], ws[WS_N], consts)
            slot = (t0 + k + 1) % K
            hist[slot, _H_X], hist[slot, _H_Y] = s[S_X], s[S_Y]
            hist[slot, _H_VX], hist[slot, _H_VY] = s[A_VGX], s[A_VGY]
        rl.prev[e, i, 0], rl.prev[e, i, 1] = cmd[i, 0], cmd[i, 1]
        for d in range(STATE_DIM):
            uav[i, d] = s[d]


@jit(inline="always")
def real_sense(e, tick, rl):
    """The sensed rows of env ``e`` at sub-step ``tick`` (the decision instant)."""
    cfg, q = rl.cfg, rl.Q[e]
    h, period = cfg[CF_H], cfg[CF_GPS_PERIOD]
    t = tick * h
    for i in range(rl.af.shape[1]):
        s, hist, out, skey = rl.af[e, i], rl.hist[e, i], rl.sensed[e, i], rl.keys[e, i, 1]
        K = hist.shape[0]
        stagger = (i * cfg[CF_STAGGER]) % period
        fix = int(math.floor((t + stagger) / period + 1e-9))  # the latest fix, its source time
        u = max(max((fix * period - stagger - q[Q_GPS_LAG]) / h, 0.0), tick - K + 2.0)
        j = min(int(math.floor(u)), tick)
        f = u - j
        a, b = hist[j % K], hist[(j + 1) % K]
        x, y = a[_H_X], a[_H_Y]
        vx, vy = a[_H_VX], a[_H_VY]
        if f > 0.0:
            x += f * (b[_H_X] - x)
            y += f * (b[_H_Y] - y)
            vx += f * (b[_H_VX] - vx)
            vy += f * (b[_H_VY] - vy)
        if q[Q_GPS_NOISE] > 0.0:
            x += q[Q_GPS_NOISE] * gauss(skey, 4 * fix)
            y += q[Q_GPS_NOISE] * gauss(skey, 4 * fix + 1)
        if q[Q_VEL_NOISE] > 0.0:
            vx += q[Q_VEL_NOISE] * gauss(skey, 4 * fix + 2)
            vy += q[Q_VEL_NOISE] * gauss(skey, 4 * fix + 3)
        psi = s[S_PSI]
        if q[Q_HDG_NOISE] > 0.0:
            psi = wrap_angle(psi + q[Q_HDG_NOISE] * gauss(skey, _HDG_COUNTER + tick))
        alt = s[S_ALT]
        if q[Q_ALT_NOISE] > 0.0:
            alt += q[Q_ALT_NOISE] * gauss(skey, _HDG_COUNTER + _HDG_COUNTER + tick)
        out[S_X], out[S_Y], out[S_ALT], out[S_PSI] = x, y, alt, psi
        out[S_V] = math.sqrt(vx * vx + vy * vy)
        out[S_W] = 0.0
        # the shield's: the fix's ground velocity; airspeed and bank as VFR_HUD and ATTITUDE
        # report them (current); the setpoint the vehicle flies now
        kn = rl.kin[e, i]
        kn[KN_VX], kn[KN_VY], kn[KN_VAIR], kn[KN_PHI] = vx, vy, s[S_V], s[A_PHI]
        kn[KN_PSI_SP], kn[KN_V_SP] = rl.prev[e, i, 0], rl.prev[e, i, 1]
        # the autopilot's wind estimate, as the SITL's WIND / WIND_COV report it: the mean
        kn[KN_WE], kn[KN_WN] = q[Q_WIND_E], q[Q_WIND_N]
