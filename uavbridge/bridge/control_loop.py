"""The policy loop: one decision per mission ``dt`` of vehicle time, checked as the env
checks a step.

Decision ``k`` is taken at vehicle time ``t0 + k·dt`` as soon as telemetry newer than that
instant has arrived (with lockstep: once the SITL's snapshot of that instant is in).
Between decisions the current setpoints are re-sent at ``rate`` Hz (wall clock: the
autopilots' setpoint timeouts are wall-clock). Step ``k`` is checked like the env checks
it: hazards and the formation on the world at ``t0 + k·dt`` — the telemetry's, or with
``truth`` (an in-process SITL's true states, ``sitl/truth.py``) the true world, as the env
judges — the hold counter, and :func:`~uavbridge.sim.outcome.episode_outcome`. The
setpoints pass the env's safety shield (``sim/shield.py``, unless ``shield=False``) on the
telemetry's world, with each vehicle's data age.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable

import numpy as np
from pymavlink.dialects.v20 import ardupilotmega as mav

from uavbridge.bridge.commander import Commander
from uavbridge.bridge.setpoints import SetpointStream
from uavbridge.bridge.sitl_control import Lockstep
from uavbridge.bridge.worldview import WorldView
from uavbridge.mission import Mission
from uavbridge.sim.outcome import OUTCOME_NAMES, episode_outcome
from uavbridge.sim.rollout import shield_figures
from uavbridge.sim.shield import KN_WE, KN_WN
from uavbridge.sim.vehicle import L_VMAX, L_VMIN, S_PSI, action_to_setpoint
from uavbridge.sim.wind_triangle import airspeed_for


class ControlLoop:
    def __init__(self, cmd: Commander, view: WorldView, mission: Mission, act, lim,
                 stream: SetpointStream, lockstep: Lockstep, *, shield: bool = True,
                 ground_speed: bool = False, rate_hz: float, max_steps: int,
                 lost_after_s: float, end_on_outcome: bool, kill_after_steps: int | None,
                 log_step: Callable, progress: Callable | None, notes: list[str],
                 truth: Callable | None = None) -> None:
        self.cmd, self.view, self.m, self.act, self.lim = cmd, view, mission, act, lim
        self.stream, self.lockstep = stream, lockstep
        self.rate_hz, self.max_steps, self.lost_after_s = rate_hz, max_steps, lost_after_s
        self.end_on_outcome, self.kill_after_steps = end_on_outcome, kill_after_steps
        self.log_step, self.progress, self.notes = log_step, progress, notes
        self.latency_ms: list[float] = []
        self.t0 = 0.0
        self.steps = 0
        self.ack_failures = 0
        self.shield_on = shield
        self.truth = truth  # vehicle time → true (vehicles, targets) or None
        self.truth_missed = 0  # decisions judged on telemetry, the truth not held
        self.ground_speed = ground_speed  # the action's speed over the ground (wind_triangle)
        self.cmd_sp = np.zeros((view.N, 2))  # this decision's setpoints (heading, speed)
        # the shield's tally: UAV-decisions, interventions, Σ|Δψ|, Σ|Δv|
        self.shield_n, self.shield_k, self.shield_dpsi, self.shield_dv = 0, 0, 0.0, 0.0

    def run(self) -> dict:
        cmd, v, m, stream, ls = self.cmd, self.view, self.m, self.stream, self.lockstep
        f = cmd.fleet
        dt = m.world.dt
        max_steps = self.max_steps
        resend = 1.0 / self.rate_hz
        t0 = ls.t_hold if ls.active else f.clock
        k, hold = 0, 0
        outcome = None
        min_sep, min_gap = math.inf, math.inf
        lost_seen: set[int] = set()
        collisions = 0
        self.t0 = t0
        while True:
            cmd.check_stop()
            now = time.monotonic()
            wait = max(0.0, min(resend - (now - stream.last_send), 0.05))
            got = cmd.pump(wait)
            if f.acks:
                self.ack_failures += sum(1 for a in f.acks if a[2] != mav.MAV_RESULT_ACCEPTED)
                f.acks.clear()
            for i in f.update_lost():
                lost_seen.add(int(i))
                cmd.link.stats[i].lost_events += 1
                self.notes.append(f"vehicle {i + 1} lost (silent > {self.lost_after_s:g} s) at step {k}")
            if f.lost.all():
                outcome = "lost"
                break
            t_k = t0 + k * dt
            if (ls.snapshot_in(t_k) if ls.active else f.clock > t_k + 1e-6):
                rx_wall = max((w for _, _, w in got), default=time.monotonic())
                f.fill(t_k, v.uav, v.uav_ok, v.tgt, v.tgt_ok)
                f.fill_kin(v.kin, stream.sp)  # the lead's and the shield's, before new setpoints
                truth = None
                if self.truth is not None and k > 0:
                    truth = self.truth(t_k)
                    self.truth_missed += truth is None
                if truth is None:
                    v.geometry()
                if k > 0:
                    holds, col, out, d, g = v.judge(truth)
                    hold = hold + 1 if holds else 0
                    min_sep, min_gap = min(min_sep, d), min(min_gap, g)
                    collisions += int(col)
                    outcome = OUTCOME_NAMES[episode_outcome(hold, m.task.hold_steps, col, out,
                                                            k, max_steps)]
                obs = v.observe(hold)
                if outcome is not None and not self.end_on_outcome and k < max_steps:
                    outcome = None
                if outcome is not None:
                    self.log_step(k, t_k, obs, None, hold, None, outcome)
                    break
                if self.kill_after_steps is not None and k >= self.kill_after_steps:
                    outcome = "killed"
                    break
                act = np.asarray(self.act(v), dtype=np.float32)
                self.setpoints(act, f.ages(t_k)[0])
                stream.send_all()
                if ls.active:
                    ls.grant(t_k + dt)
                lat = (time.monotonic() - rx_wall) * 1e3
                self.latency_ms.append(lat)
                self.log_step(k, t_k, obs, act, hold, lat, None)
                if self.progress:
                    self.progress(k)
                k += 1
            elif time.monotonic() - stream.last_send >= resend:
                stream.send_all()
        self.steps = k
        mpu = m.world.metres_per_unit
        return dict(outcome=outcome, steps=k, handover_t=round(t0, 3), collisions=collisions,
                    min_separation_m=None if not math.isfinite(min_sep) else min_sep * mpu,
                    min_obstacle_gap_m=None if not math.isfinite(min_gap) else min_gap * mpu,
                    lost=sorted(i + 1 for i in lost_seen), setpoint_nacks=self.ack_failures,
                    judged="telemetry" if self.truth is None else "truth",
                    truth_missed=self.truth_missed,
                    shield=self.shield_on, shield_decisions=self.shield_n,
                    shield_interventions=self.shield_k, shield_dpsi_sum=self.shield_dpsi,
                    shield_dv_sum=self.shield_dv,
                    **shield_figures(self.shield_n, self.shield_k, self.shield_dpsi,
                                     self.shield_dv, mpu))

    def setpoints(self, act: np.ndarray, age: np.ndarray) -> None:
        """The policy's actions → every present vehicle's setpoint (its speed through the
        wind triangle when :attr:`ground_speed`, as the env's ``kernels._setpoints``), through
        the shield."""
        v, sp, lim = self.view, self.cmd_sp, self.lim
        for i in range(v.N):
            if not v.uav_ok[i]:
                sp[i] = 0.0, 0.0
                continue
            psi, spd = action_to_setpoint(float(act[i, 0]), float(act[i, 1]), v.uav[i, S_PSI], lim)
            if self.ground_speed:
                k = v.kin[i]
                spd = airspeed_for(psi, spd, k[KN_WE], k[KN_WN], lim[L_VMIN], lim[L_VMAX])
            sp[i] = psi, spd
        if self.shield_on:
            on = v.shield(sp, age)[v.uav_ok]
            self.shield_n += on.size
            self.shield_k += int(on.sum())
            self.shield_dpsi += float(v.shield_dpsi[v.uav_ok].sum())
            self.shield_dv += float(v.shield_dv[v.uav_ok].sum())
        for i in range(v.N):
            if v.uav_ok[i]:
                self.stream.sp[i] = sp[i, 0], sp[i, 1], self.m.world.altitude
