"""Inner loops of a fixed-wing autopilot for the 6-DOF airframe, vectorized over vehicles.

They fly the demands of lateral guidance (``guidance.guide``: bank, airspeed, altitude) the
way ArduPlane's lower layers do, in a simplified form:

- roll: bank error → aileron (PI), with roll-rate damping (``AP_RollController``'s P, I, D);
- pitch (TECS-like): altitude error → a climb-rate demand within the climb / sink limits;
  pitch demand = the demanded flight-path angle + a PI on the climb-rate error (its
  integral learns the angle of attack of level flight); pitch error → elevator (PI, with
  pitch-rate damping);
- throttle: PI on the airspeed error plus a feed-forward for the demanded climb;
- yaw: a washed-out yaw-rate damper on the rudder (turn coordination is left to the
  airframe's weathercock stability, as on a plane without a rudder loop).

At low airspeed the bank demand is limited as ArduPlane's ``STALL_PREVENTION`` does.
Surface effectiveness scales with dynamic pressure, so the surface gains are scheduled
with ``(v_ref / V)²``. Integrators do not wind up while their output is saturated.
Commands are normalized (-1..1, throttle 0..1) with the airframe's sign conventions
(+elevator nose down, +aileron right wing down, +rudder nose left).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np

from uavbridge.sim.jit import jit


@dataclass(frozen=True)
class LoopGains:
    """Gains and limits; surface gains are per radian of error at ``v_ref``."""

    v_ref: float = 20.0          # m/s, where the surface gains below hold
    k_roll: float = 1.2          # aileron per rad of bank error
    k_roll_rate: float = 0.12    # aileron per rad/s of roll rate
    ki_roll: float = 0.5         # its integral (propeller torque, asymmetries), 1/s
    k_alt: float = 0.35          # climb-rate demand per metre of altitude error, 1/s
    climb_max: float = 4.0       # m/s (TECS_CLMB_MAX)
    sink_max: float = 4.0        # m/s (TECS_SINK_MAX)
    k_climb: float = 0.6         # pitch demand per (m/s of climb-rate error / V), rad/rad
    ki_climb: float = 0.3        # its integral, 1/s
    pitch_min: float = -0.26     # rad (TECS_PITCH_MIN, -15°)
    pitch_max: float = 0.35      # rad (TECS_PITCH_MAX, 20°)
    k_pitch: float = 2.0         # elevator per rad of pitch error
    ki_pitch: float = 2.0        # its integral, 1/s
    k_pitch_rate: float = 0.5    # elevator per rad/s of pitch rate
    k_speed: float = 0.10        # throttle per m/s of airspeed error
    ki_speed: float = 0.03       # its integral, 1/s
    k_thr_climb: float = 0.05    # throttle per m/s of demanded climb
    thr_min: float = 0.05        # keeps the propeller turning (THR_MIN)
    k_yaw_damp: float = 0.3      # rudder per rad/s of washed-out yaw rate
    yaw_washout_s: float = 1.0   # s: steady turns keep their yaw rate
    bank_max: float = 1.05       # rad: the airframe's structural bank limit
    # ArduPlane's STALL_PREVENTION: the bank limit keeps the load factor 1/cos(bank) under
    # (V / stall_speed)², and is never below bank_floor
    stall_speed: float = 18.0    # m/s: the airframe's 1 g minimum (its ARSPD_FBW_MIN)
    bank_floor: float = 0.436    # rad (25°)


# Indices into the packed gains (LoopGains' fields, in order: compiled code takes one array).
(G_VREF, G_KROLL, G_KROLL_RATE, G_KIROLL, G_KALT, G_CLIMB_MAX, G_SINK_MAX, G_KCLIMB,
 G_KICLIMB, G_PITCH_MIN, G_PITCH_MAX, G_KPITCH, G_KIPITCH, G_KPITCH_RATE, G_KSPEED,
 G_KISPEED, G_KTHR_CLIMB, G_THR_MIN, G_KYAW, G_YAW_WASHOUT, G_BANK_MAX, G_VSTALL,
 G_BANK_FLOOR) = range(23)
# Columns of the integrator state.
I_ROLL, I_CLIMB, I_PITCH, I_SPEED, I_RLP = range(5)


def pack_gains(g: LoopGains) -> np.ndarray:
    out = np.array([getattr(g, f.name) for f in fields(g)], float)
    assert out.shape == (G_BANK_FLOOR + 1,)
    return out


@jit(inline="always")
def _clip(x, lo, hi):
    return min(max(x, lo), hi)


@jit(inline="always")
def _free(raw, sat, err):
    """Anti-windup: integrate unless the output is saturated and ``err`` (the sign of the
    integrator's change) would push it further."""
    return raw == sat or (raw > sat) != (err > 0.0)


@jit
def loops_batch(phi, theta, p, q, r, vt, alt, hdot, dem, G, I, h, out, active):
    """One control step for every active vehicle: state arrays (SI) and ``dem[N, 3]`` →
    ``out[N, 4]`` (aileron, elevator, rudder, throttle); ``I[N, 5]`` integrates in place."""
    for i in range(phi.shape[0]):
        if not active[i]:
            continue
        v = max(vt[i], 1.0)
        sched = _clip((G[G_VREF] / v) ** 2, 0.3, 3.0)
        n_max = max((v / G[G_VSTALL]) ** 2, 1.0)
        lim = _clip(math.acos(1.0 / n_max), G[G_BANK_FLOOR], G[G_BANK_MAX])
        e_phi = _clip(dem[i, 0], -lim, lim) - phi[i]
        raw = sched * (G[G_KROLL] * e_phi - G[G_KROLL_RATE] * p[i]) + I[i, I_ROLL]
        u = _clip(raw, -1.0, 1.0)
        if _free(raw, u, e_phi):
            I[i, I_ROLL] += sched * G[G_KIROLL] * e_phi * h
        out[i, 0] = u

        hdot_d = _clip(G[G_KALT] * (dem[i, 2] - alt[i]), -G[G_SINK_MAX], G[G_CLIMB_MAX])
        e_gamma = (hdot_d - hdot[i]) / v
        raw = hdot_d / v + G[G_KCLIMB] * e_gamma + I[i, I_CLIMB]
        theta_d = _clip(raw, G[G_PITCH_MIN], G[G_PITCH_MAX])
        if _free(raw, theta_d, e_gamma):
            I[i, I_CLIMB] += G[G_KICLIMB] * e_gamma * h

        e_theta = theta_d - theta[i]
        # nose up is negative elevator: the integrator moves against e_theta
        raw = -sched * (G[G_KPITCH] * e_theta - G[G_KPITCH_RATE] * q[i]) + I[i, I_PITCH]
        u = _clip(raw, -1.0, 1.0)
        if _free(raw, u, -e_theta):
            I[i, I_PITCH] -= sched * G[G_KIPITCH] * e_theta * h
        out[i, 1] = u

        I[i, I_RLP] += h / G[G_YAW_WASHOUT] * (r[i] - I[i, I_RLP])
        out[i, 2] = _clip(sched * G[G_KYAW] * (r[i] - I[i, I_RLP]), -1.0, 1.0)

        e_v = dem[i, 1] - vt[i]
        raw = I[i, I_SPEED] + G[G_KSPEED] * e_v + G[G_KTHR_CLIMB] * hdot_d
        u = _clip(raw, G[G_THR_MIN], 1.0)
        if _free(raw, u, e_v):
            I[i, I_SPEED] = _clip(I[i, I_SPEED] + G[G_KISPEED] * e_v * h, 0.0, 1.0)
        out[i, 3] = u


class InnerLoops:
    """Integrator state for ``n`` vehicles and one control step."""

    def __init__(self, n: int, gains: LoopGains | None = None) -> None:
        self.g = gains or LoopGains()
        self._G = pack_gains(self.g)
        self.integ = np.zeros((n, 5))

    def reset(self, i: int, alpha_trim: float, elevator_trim: float,
              throttle_trim: float) -> None:
        """Integrators of vehicle ``i`` from trim guesses: the angle of attack of level
        flight (rad), the elevator and the throttle that hold it."""
        self.integ[i] = 0.0
        self.integ[i, I_CLIMB] = alpha_trim
        self.integ[i, I_PITCH] = elevator_trim
        self.integ[i, I_SPEED] = throttle_trim

    def step(self, s: dict, demands: np.ndarray, h: float, out: np.ndarray,
             active: np.ndarray) -> None:
        """``s``: state arrays by name (``JsbsimFleet``'s columns, SI units);
        ``demands[N, 3]`` = bank (rad, + right), airspeed (m/s), altitude (m);
        ``out[N, 4]`` ← aileron, elevator, rudder, throttle. Only ``active`` rows are
        computed."""
        loops_batch(s["phi"], s["theta"], s["p"], s["q"], s["r"], s["vt"], s["alt"],
                    s["hdot"], demands, self._G, self.integ, h, out, active)


def warm() -> None:
    """Compile ``loops_batch`` for the argument layout ``JsbsimFleet`` passes (its state
    columns are strided views of one array)."""
    for n in (1, 2):  # a one-row column types as contiguous, a longer one as strided
        si = np.zeros((n, 9))
        loops = InnerLoops(n)
        loops_batch(*[si[:, k] for k in range(8)], np.zeros((n, 3)), loops._G, loops.integ,
                    0.01, np.zeros((n, 4)), np.ones(n, bool))
