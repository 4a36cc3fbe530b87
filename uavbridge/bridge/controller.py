"""The flight, phase by phase: connect → heartbeats → profile → fence → pre-arm → arm →
takeoff → GUIDED/OFFBOARD → policy loop (:mod:`~uavbridge.bridge.control_loop`) →
LOITER/RTL → report.

Plumbing lives beside it: the links and ACKs (``commander``), the fence download
(``fence_client``), the SITL's scenario reset and lockstep (``sitl_control``), the
per-step log and scene (``steplog``), the report (``report``).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from pymavlink.dialects.v20 import ardupilotmega as mav

from uavbridge.bridge.commander import Commander, FlightError
from uavbridge.bridge.control_loop import ControlLoop
from uavbridge.bridge.fence_client import download_fence, fence_obstacles
from uavbridge.bridge.fleet import Fleet
from uavbridge.bridge.link import Link
from uavbridge.bridge.policy import algo_metadata
from uavbridge.bridge.report import flight_meta, latency_summary, link_stats
from uavbridge.bridge.setpoints import SetpointStream, for_profile
from uavbridge.bridge.sitl_control import Lockstep, reset_scenario
from uavbridge.bridge.steplog import StepLog
from uavbridge.bridge.streams import request_streams
from uavbridge.bridge.worldview import WorldView
from uavbridge.mavlink.geo import Geo
from uavbridge.mavlink.modes import Mode, Profile
from uavbridge.mission import Mission
from uavbridge.sim.env import world_lead
from uavbridge.sim.outcome import episode_outcome
from uavbridge.sim.realism_params import lateral_accel_limit
from uavbridge.sim.vehicle import S_X, pack_limits

__all__ = ["Flight", "FlightError", "FlyOptions"]

AP_ARDU, AP_PX4 = mav.MAV_AUTOPILOT_ARDUPILOTMEGA, mav.MAV_AUTOPILOT_PX4


@dataclass
class FlyOptions:
    connect: str = "udpin:127.0.0.1:14540+"
    profile: str = "auto"
    rate_hz: float = 10.0
    telemetry_hz: float = 10.0       # positions, attitude, airspeed asked at least this fast (streams.py)
    end_mode: str = "loiter"         # loiter | rtl
    heartbeat_timeout_s: float = 10.0
    takeoff_timeout_s: float = 120.0
    signing_key: bytes | None = None
    max_steps: int | None = None     # default: the mission's
    lost_after_s: float = 2.0
    command_timeout_s: float = 5.0   # a command's (and the fence download's) wait for answers
    kill_after_steps: int | None = None  # testing: stop sending at this step (simulates a crash)
    end_on_outcome: bool = True      # False (benchmarks): fly to the step limit regardless
    scenario: tuple[int, int, int] | None = None  # (episode i, of, seed): SITL scenario reset
    lockstep: bool = True            # with a scenario: hold the SITL's time at every decision
    shield: bool = True              # the safety shield between policy and setpoints
    lead: float | None = None        # s the observation is led by; None: as eval (obs_lead)
    speed: str = "ground"            # the action's speed: over the ground or the airspeed (eval's --speed)
    truth: Callable | None = None    # a harness's SitlThread.truth_at: judge each step on the truth


class Flight:
    def __init__(self, mission: Mission, act, policy_label: str, opt: FlyOptions,
                 log=None, progress=None, stop=None) -> None:
        self.m, self.act, self.label, self.opt = mission, act, policy_label, opt
        self.n = mission.uav.count
        self.geo = Geo.of(mission)
        self.view = WorldView(mission)
        self.fleet = Fleet(self.n, self.view.T, self.geo, opt.lost_after_s)
        self.cmd = Commander(self.n, self.fleet, stop, opt.command_timeout_s)
        self.env_twin = False  # the SITL said it flies the env step (scenario reset)
        self.lockstep = Lockstep(self.cmd)
        self.stream = SetpointStream(self.n, self.fleet)
        self.lim = pack_limits(mission.uav, mission.world.metres_per_unit)
        self.log = log
        self.progress = progress
        self.notes: list[str] = []
        self.latency_ms: list[float] = []
        self.profile: str | None = None
        self.obstacles: list = []
        self.on_handover = None
        self.warm_up()

    @property
    def log(self):
        return self.cmd.log

    @log.setter
    def log(self, log) -> None:  # fly sets it after construction
        self.cmd.log = log

    @property
    def link(self) -> Link | None:
        return self.cmd.link

    def warm_up(self) -> None:
        """Compile (or load from cache) the world kernels and run the policy once, before
        any vehicle is waiting on us."""
        v = self.view
        v.uav_ok[:] = True
        v.tgt_ok[:] = True
        v.uav[:, S_X] = np.linspace(-0.5, 0.5, self.n)
        v.geometry()
        v.check()
        v.observe(0)
        v.shield(np.zeros((self.n, 2)), np.zeros(self.n))  # ~10 s to compile on a fresh install
        self.act(v)
        episode_outcome(0, self.m.task.hold_steps, False, False, 0,
                        self.opt.max_steps or self.m.world.max_steps)  # this call's signature
        v.uav[:] = 0.0
        v.uav_ok[:] = False
        v.tgt_ok[:] = False

    # -- phases ----------------------------------------------------------------------------
    def connect(self) -> None:
        self.cmd.link = link = Link(self.opt.connect, self.n, self.opt.signing_key)
        if self.log is not None:
            link.log = self.log.mavlink
        f = self.fleet
        self.cmd.wait(lambda: bool(np.isfinite(f.hb_wall).all()), self.opt.heartbeat_timeout_s,
                      f"HEARTBEAT from all {self.n} vehicles (heard "
                      f"{int(np.isfinite(f.hb_wall).sum())}; --connect {self.opt.connect})")
        aps = set(int(a) for a in f.autopilot)
        detected = "px4" if aps == {AP_PX4} else "ardupilot" if aps == {AP_ARDU} else None
        if self.opt.profile == "auto":
            if detected is None:
                raise FlightError(f"cannot detect the autopilot profile: HEARTBEAT autopilot "
                                  f"types {sorted(aps)} (pass --profile)")
            self.profile = detected
        else:
            self.profile = self.opt.profile
            if detected and detected != self.profile:
                self.notes.append(f"--profile {self.profile} but HEARTBEAT says {detected}")
        self.modes = Profile(self.profile)
        self.stream.wire = for_profile(self.profile, link, self.geo.mpu,
                                       lateral_accel_limit(self.m))
        self.notes += request_streams(self.cmd, self.opt.telemetry_hz)
        self.wait_world()

    def wait_world(self, after: float = -np.inf) -> None:
        """Positions of every vehicle and (≤ 5 s) the targets' tracker feed, newer than
        vehicle time ``after``."""
        f = self.fleet
        self.cmd.wait(lambda: bool((f.pos_t > after).all()), 5.0,
                      "GLOBAL_POSITION_INT from every vehicle")
        try:  # the tracker feed (ADSB_VEHICLE): every target once before the policy flies
            self.cmd.wait(lambda: bool((f.tgt_t > after).all()), 5.0, "the targets' ADSB_VEHICLE")
        except FlightError:
            self.notes.append(f"only {int(np.isfinite(f.tgt_t).sum())} of {self.view.T} targets "
                              f"heard before take-over (the others are absent until heard)")

    def reset_scenario(self) -> None:
        """SITL only: the world of episode i of the ``eval`` set; then forget the old
        world's telemetry and wait for the new one's."""
        self.env_twin = reset_scenario(self.cmd, self.opt.scenario)
        self.view.new_episode()
        f = self.fleet
        f.pos_t[:] = -np.inf  # samples from before the reset must not count
        f.tgt_t[:] = -np.inf
        self.wait_world(after=f.clock + 1e-3)

    def load_obstacles(self) -> None:
        """Obstacles: the fence exclusion circles vehicle 1 reports, cross-checked with the
        mission's fixed obstacles."""
        circles = download_fence(self.cmd, self.geo, 0)
        self.obstacles = fence_obstacles(self.m, circles, self.view.M, self.notes)
        self.view.set_obstacles(self.obstacles)

    def airborne(self) -> np.ndarray:
        f = self.fleet
        return np.array([f.armed(i) and f.pos[i, 2] > 0.5 * self.m.world.altitude
                         for i in range(self.n)])

    def takeoff(self) -> None:
        f, cmd = self.fleet, self.cmd
        if self.airborne().all():
            return
        cmd.wait(lambda: bool(f.health_seen.all()), 5.0, "SYS_STATUS from every vehicle")
        bad = [i + 1 for i in range(self.n) if not f.health_ok[i]]
        if bad:
            raise FlightError(f"pre-arm check failing on vehicle(s) {', '.join(map(str, bad))}")
        self._handover_hook()  # on the ground nothing moves: speed up before the takeoff
        cmd.command_all(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1, what="arm")
        alt = self.m.world.altitude
        # PX4 reads COMMAND_LONG takeoff altitudes as AMSL, ArduPilot as relative to home
        p7 = alt + self.geo.alt0 if self.profile == "px4" else alt
        nan = float("nan")
        cmd.command_all(mav.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, nan, nan, nan, p7, what="takeoff")
        cmd.wait(lambda: all(f.pos[i, 2] >= alt - 1.0 and not self.in_takeoff(i)
                             for i in range(self.n)), self.opt.takeoff_timeout_s,
                 f"all vehicles to reach {alt:g} m and complete the takeoff")

    def in_takeoff(self, i: int) -> bool:
        return self.modes.decode(int(self.fleet.custom_mode[i])) is Mode.TAKEOFF

    def hand_over(self) -> None:
        """GUIDED (ArduPilot) or OFFBOARD after streaming setpoints (PX4)."""
        f, cmd, alt = self.fleet, self.cmd, self.m.world.altitude
        if self.opt.scenario is not None and self.opt.lockstep:
            if not self.lockstep.start():
                self.notes.append("the SITL refused lockstep: free-running decisions")
        for i in range(self.n):  # hold the current course until the policy's first decision
            self.stream.sp[i] = f.pos[i, 3], max(f.pos[i, 4], self.lim[0]), alt
        if self.profile == "px4":
            end = time.monotonic() + 0.4
            while time.monotonic() < end:
                self.stream.send_all()
                cmd.pump(0.05)
            cmd.command_all(mav.MAV_CMD_DO_SET_MODE, *self.modes.set_mode_params(Mode.OFFBOARD),
                            what="OFFBOARD")
        else:
            cmd.command_all(mav.MAV_CMD_DO_SET_MODE, *self.modes.set_mode_params(Mode.GUIDED),
                            what="GUIDED")
            if (np.abs(f.pos[:, 2] - alt) > 2.0).any():
                cmd.command_all(mav.MAV_CMD_GUIDED_CHANGE_ALTITUDE, 0, 0, 0, 0, 0, 0, alt,
                                what="altitude")
        self.stream.send_all()
        self._handover_hook()

    def _handover_hook(self) -> None:
        if self.on_handover is not None:
            hook, self.on_handover = self.on_handover, None
            hook()

    def end(self) -> None:
        if self.link is None or self.profile is None:
            return
        self.lockstep.stop(self.notes)
        mode = Mode.RTL if self.opt.end_mode == "rtl" else Mode.LOITER
        try:
            self.cmd.command_all(mav.MAV_CMD_DO_SET_MODE, *self.modes.set_mode_params(mode),
                                 what=self.opt.end_mode.upper(),
                                 timeout=min(3.0, self.opt.command_timeout_s))
        except FlightError as e:
            self.notes.append(str(e))

    def control(self) -> dict:
        o = self.opt
        # the shield predicts the vehicle that flies: the env twin's step, else an autopilot
        self.view.set_vehicle_model(None if self.env_twin else self.profile)
        # the lead eval gives the same world: none for the env step, else the mission's
        # delays and this autopilot's response lag
        self.view.set_lead(world_lead(self.m, "env" if self.env_twin else "real", False, o.lead,
                                      self.profile))
        loop = ControlLoop(self.cmd, self.view, self.m, self.act, self.lim, self.stream,
                           self.lockstep, shield=o.shield, rate_hz=o.rate_hz,
                           ground_speed=o.speed == "ground" and not self.env_twin,
                           max_steps=o.max_steps or self.m.world.max_steps,
                           lost_after_s=o.lost_after_s, end_on_outcome=o.end_on_outcome,
                           kill_after_steps=o.kill_after_steps,
                           log_step=lambda *a: self._log_step(*a), progress=self.progress,
                           notes=self.notes, truth=o.truth)
        loop.latency_ms = self.latency_ms
        self._loop = loop
        try:
            return loop.run()
        finally:
            self.steps = loop.steps

    @property
    def t0(self) -> float | None:
        """Vehicle time of decision 0 (the hand-over); None before the control loop."""
        return None if self._loop is None else self._loop.t0

    def _log_step(self, k, t, obs, act, hold, lat, outcome) -> None:
        if self.log is None:
            return
        if self._steplog is None or self._steplog.log is not self.log:
            self._steplog = StepLog(self.log, self.m, self.view, self.fleet, self.geo)
        self._steplog.obstacles = self.obstacles
        self._steplog.write(k, t, self._loop.t0, obs, act, hold, lat, outcome, self.stream.sp,
                            self.view.shield_active if self._loop.shield_on else None)

    _steplog: StepLog | None = None
    _loop: ControlLoop | None = None

    # -- everything ------------------------------------------------------------------------
    def run(self) -> dict:
        t_start = time.monotonic()
        res: dict = {"outcome": None}
        interrupted = False
        try:
            self.connect()
            if self.opt.scenario is not None:
                self.reset_scenario()
            self.load_obstacles()
            if self.log is not None:
                self.log.write("/bridge/meta", flight_meta(self.m, self.view.T, self.profile, self.label,
                                                           self.obstacles, self.opt.scenario))
                self.log.metadata("uavbridge.policy", {"label": self.label,
                                                       **algo_metadata(getattr(self.act, "meta", None))})
            self.takeoff()
            self.hand_over()
            res = self.control()
        except KeyboardInterrupt:
            interrupted = True
            res = {"outcome": "interrupted", "steps": getattr(self, "steps", 0)}
        finally:
            if res.get("outcome") != "killed":
                self.end()
            if self.link is not None:
                stats = link_stats(self.link, self.fleet.lost)
                self.link.close()
            else:
                stats = []
        report = {
            "mission": self.m.name, "policy": self.label, "profile": self.profile,
            "vehicles": self.n, "success": res.get("outcome") == "success", **res,
            "step_cost": res.get("steps") if res.get("outcome") == "success" else None,
            "latency_ms": latency_summary(self.latency_ms),
            "links": stats, "notes": self.notes, "wall_s": round(time.monotonic() - t_start, 3),
            "end_mode": self.opt.end_mode}
        if interrupted:
            report["interrupted"] = True
        if self.log is not None:
            self.log.write("/bridge/report", report)
        return report
