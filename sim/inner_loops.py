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

from dataclasses import dataclass

import numpy as np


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


class InnerLoops:
    """Integrator state for ``n`` vehicles and one control step."""

    def __init__(self, n: int, gains: LoopGains | None = None) -> None:
        self.g = gains or LoopGains()
        self.i_roll = np.zeros(n)    # aileron
        self.i_climb = np.zeros(n)   # rad of pitch
        self.i_pitch = np.zeros(n)   # elevator
        self.i_speed = np.zeros(n)   # throttle
        self.r_lp = np.zeros(n)      # low-passed yaw rate (the washout's state)

    def reset(self, i: int, alpha_trim: float, elevator_trim: float,
              throttle_trim: float) -> None:
        self.i_roll[i] = 0.0
        self.i_climb[i] = alpha_trim
        self.i_pitch[i] = elevator_trim
        self.i_speed[i] = throttle_trim
        self.r_lp[i] = 0.0

    def step(self, s: np.ndarray, demands: np.ndarray, h: float, out: np.ndarray,
             active: np.ndarray) -> None:
        """``s``: state arrays by name (``JsbsimFleet``'s columns, SI units);
        ``demands[N, 3]`` = bank (rad, + right), airspeed (m/s), altitude (m);
        ``out[N, 4]`` ← aileron, elevator, rudder, throttle. Only ``active`` rows integrate."""
        g = self.g
        phi, theta, p, q, r = s["phi"], s["theta"], s["p"], s["q"], s["r"]
        v = np.maximum(s["vt"], 1.0)
        alt, hdot, alpha = s["alt"], s["hdot"], s["alpha"]
        sched = np.clip((g.v_ref / v) ** 2, 0.3, 3.0)
        n_max = np.maximum((v / g.stall_speed) ** 2, 1.0)
        bank_lim = np.clip(np.arccos(1.0 / n_max), g.bank_floor, g.bank_max)
        bank_d = np.clip(demands[:, 0], -bank_lim, bank_lim)

        e_phi = bank_d - phi
        ail_raw = sched * (g.k_roll * e_phi - g.k_roll_rate * p) + self.i_roll
        ail = np.clip(ail_raw, -1.0, 1.0)
        free = active & ((ail_raw == ail) | (np.sign(ail_raw) != np.sign(e_phi)))
        self.i_roll += np.where(free, sched * g.ki_roll * e_phi * h, 0.0)
        out[:, 0] = ail

        hdot_d = np.clip(g.k_alt * (demands[:, 2] - alt), -g.sink_max, g.climb_max)
        e_gamma = (hdot_d - hdot) / v
        theta_raw = hdot_d / v + g.k_climb * e_gamma + self.i_climb
        theta_d = np.clip(theta_raw, g.pitch_min, g.pitch_max)
        unwinding = np.sign(e_gamma) != np.sign(theta_raw - theta_d)
        free = active & ((theta_raw == theta_d) | unwinding)
        self.i_climb += np.where(free, g.ki_climb * e_gamma * h, 0.0)

        e_theta = theta_d - theta
        # nose up is negative elevator
        elev_raw = -sched * (g.k_pitch * e_theta - g.k_pitch_rate * q) + self.i_pitch
        elev = np.clip(elev_raw, -1.0, 1.0)
        free = active & ((elev_raw == elev) | (np.sign(elev_raw) == np.sign(e_theta)))
        self.i_pitch -= np.where(free, sched * g.ki_pitch * e_theta * h, 0.0)
        out[:, 1] = elev

        a = h / g.yaw_washout_s
        self.r_lp += np.where(active, a * (r - self.r_lp), 0.0)
        out[:, 2] = np.clip(sched * g.k_yaw_damp * (r - self.r_lp), -1.0, 1.0)

        e_v = demands[:, 1] - s["vt"]
        thr_raw = self.i_speed + g.k_speed * e_v + g.k_thr_climb * hdot_d
        thr = np.clip(thr_raw, g.thr_min, 1.0)
        free = active & ((thr_raw == thr) | (np.sign(e_v) != np.sign(thr_raw - thr)))
        self.i_speed += np.where(free, g.ki_speed * e_v * h, 0.0)
        np.clip(self.i_speed, 0.0, 1.0, out=self.i_speed)
        out[:, 3] = thr
