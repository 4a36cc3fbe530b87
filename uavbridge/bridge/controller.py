"""The flight: connect → heartbeats → profile → fence → pre-arm → arm → takeoff →
GUIDED/OFFBOARD → policy loop → LOITER/RTL → report.

The policy runs once per mission ``dt`` of *vehicle* time (the vehicles' ``time_boot_ms``),
so it flies the same schedule at any ``--speedup``: decision ``k`` is taken at vehicle time
``t0 + k·dt`` as soon as telemetry newer than that instant has arrived. Between decisions
the current setpoints are re-sent at ``rate`` Hz (wall clock: the autopilots' setpoint
timeouts are wall-clock). Step ``k`` is checked like the env checks it: hazards and the
formation on the world at ``t0 + k·dt``, the hold counter, success after ``hold_steps``.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
from pymavlink.dialects.v20 import ardupilotmega as mav

from uavbridge.bridge.fleet import Fleet
from uavbridge.bridge.geo import Geo
from uavbridge.bridge.link import Link
from uavbridge.bridge.policy import algo_metadata, critic2
from uavbridge.bridge.setpoints import for_profile
from uavbridge.bridge.worldview import WorldView
from uavbridge.errors import UserError
from uavbridge.mission import Mission
from uavbridge.sim.vehicle import S_PSI, S_V, S_X, S_Y, action_to_setpoint, pack_limits

AP_ARDU, AP_PX4 = mav.MAV_AUTOPILOT_ARDUPILOTMEGA, mav.MAV_AUTOPILOT_PX4
APM_GUIDED, APM_LOITER, APM_RTL = 15, 12, 11
PX4_OFFBOARD, PX4_AUTO, PX4_LOITER, PX4_RTL = 6, 4, 3, 5
FENCE_CIRCLE_EXCLUSION = 5004
SCENARIO_RESET = mav.MAV_CMD_USER_1  # the SITL's scenario reset (docs/sitl.md)
LOCKSTEP = mav.MAV_CMD_USER_2  # the SITL's lockstep grant (docs/sitl.md)


class FlightError(UserError):
    pass


@dataclass
class FlyOptions:
    connect: str = "udpin:127.0.0.1:14540+"
    profile: str = "auto"
    rate_hz: float = 10.0
    end_mode: str = "loiter"         # loiter | rtl
    heartbeat_timeout_s: float = 10.0
    takeoff_timeout_s: float = 120.0
    signing_key: bytes | None = None
    max_steps: int | None = None     # default: the mission's
    lost_after_s: float = 2.0
    kill_after_steps: int | None = None  # testing: stop sending at this step (simulates a crash)
    end_on_outcome: bool = True      # False (benchmarks): fly to the step limit regardless
    scenario: tuple[int, int, int] | None = None  # (episode i, of, seed): SITL scenario reset
    lockstep: bool = True            # with a scenario: hold the SITL's time at every decision


class Flight:
    def __init__(self, mission: Mission, act, policy_label: str, opt: FlyOptions,
                 log=None, progress=None, stop=None) -> None:
        self.m, self.act, self.label, self.opt = mission, act, policy_label, opt
        self.n = mission.uav.count
        self.geo = Geo.of(mission)
        self.view = WorldView(mission)
        self.fleet = Fleet(self.n, self.view.T, self.geo, opt.lost_after_s)
        self.lim = pack_limits(mission.uav, mission.world.metres_per_unit)
        self.log = log
        self.progress = progress
        self.stop = stop
        self.link: Link | None = None
        self.notes: list[str] = []
        self.latency_ms: list[float] = []
        self.sp = np.zeros((self.n, 3))
        self.profile = None
        self._last_hb = 0.0
        self.on_handover = None
        self.lockstep = False
        self.t_hold: float | None = None
        self.warm_up()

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
        self.act(v)
        v.uav[:] = 0.0
        v.uav_ok[:] = False
        v.tgt_ok[:] = False

    # -- plumbing --------------------------------------------------------------------------
    def pump(self, timeout: float) -> list:
        got = self.link.poll(timeout)
        for i, m, wall in got:
            self.fleet.ingest(i, m, wall)
        now = time.monotonic()
        if now - self._last_hb >= 1.0:
            self._last_hb = now
            self.link.heartbeat()
        if self.log is not None and self.log.pending and not got:
            self.log.drain(max_items=16)
        return got

    def wait(self, cond, timeout: float, what: str) -> None:
        end = time.monotonic() + timeout
        while not cond():
            if time.monotonic() > end:
                raise FlightError(f"timed out after {timeout:g}s waiting for {what}")
            self._check_stop()
            self.pump(0.02)

    def _check_stop(self) -> None:
        if self.stop is not None and self.stop.is_set():
            raise KeyboardInterrupt

    def command_ack(self, i: int, cmd: int, *p, timeout: float = 3.0, tries: int = 3) -> int:
        for _ in range(tries):
            self.fleet.acks.clear()
            self.link.command(i, cmd, *p)
            end = time.monotonic() + timeout / tries
            while time.monotonic() < end:
                self.pump(0.01)
                for (v, c, r) in self.fleet.acks:
                    if v == i and c == cmd:
                        return r
        raise FlightError(f"vehicle {i + 1}: no COMMAND_ACK for command {cmd} within {timeout:g}s")

    def command_all(self, cmd: int, *p, what: str, timeout: float = 5.0) -> None:
        """Send to every vehicle (retrying), wait for all ACKs; a refusal is an error."""
        pending = set(range(self.n))
        res: dict[int, int] = {}
        end = time.monotonic() + timeout
        last_send = 0.0
        while pending:
            now = time.monotonic()
            if now > end:
                raise FlightError(f"{what}: no COMMAND_ACK from vehicle(s) "
                                  f"{', '.join(str(i + 1) for i in sorted(pending))}")
            if now - last_send > 0.5:
                for i in pending:
                    self.link.command(i, cmd, *p)
                last_send = now
            self.pump(0.01)
            for (v, c, r) in self.fleet.acks:
                if c == cmd and v in pending:
                    pending.discard(v)
                    res[v] = r
            self.fleet.acks.clear()
        bad = {i: r for i, r in res.items() if r != mav.MAV_RESULT_ACCEPTED}
        if bad:
            i, r = sorted(bad.items())[0]
            name = mav.enums["MAV_RESULT"][r].name if r in mav.enums["MAV_RESULT"] else r
            texts = [t for (v, _, t) in self.fleet.texts if v == i]
            why = f" ({texts[-1]})" if texts else ""
            raise FlightError(f"{what}: vehicle {i + 1} answered {name}{why}")

    # -- phases ----------------------------------------------------------------------------
    def connect(self) -> None:
        self.link = Link(self.opt.connect, self.n, self.opt.signing_key)
        if self.log is not None:
            self.link.log = self.log.mavlink
        f = self.fleet
        self.wait(lambda: bool(np.isfinite(f.hb_wall).all()), self.opt.heartbeat_timeout_s,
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
        self.setpoints = for_profile(self.profile, self.link, self.geo.mpu)
        self.wait_world()

    def wait_world(self, after: float = -np.inf) -> None:
        """Positions of every vehicle and (≤ 5 s) the targets' tracker feed, newer than
        vehicle time ``after``."""
        f = self.fleet
        self.wait(lambda: bool((f.pos_t > after).all()), 5.0,
                  "GLOBAL_POSITION_INT from every vehicle")
        try:  # the tracker feed (ADSB_VEHICLE): every target once before the policy flies
            self.wait(lambda: bool((f.tgt_t > after).all()), 5.0, "the targets' ADSB_VEHICLE")
        except FlightError:
            self.notes.append(f"only {int(np.isfinite(f.tgt_t).sum())} of {self.view.T} targets "
                              f"heard before take-over (the others are absent until heard)")

    def reset_scenario(self) -> None:
        """SITL only: re-draw the world as episode i of the ``eval`` set and re-spawn the
        vehicles (one command to vehicle 1; the world is shared), then forget the old
        world's telemetry and wait for the new one's."""
        i, of, seed = self.opt.scenario
        what = (f"the scenario reset for episode {i} (MAV_CMD_USER_1, a `uavbridge sitl` command; "
                f"a real autopilot flies one episode per fly run, without --seed)")
        try:
            r = self.command_ack(0, SCENARIO_RESET, i, of, seed, 0, 0, 0, 0, timeout=3.0)
        except FlightError:
            raise FlightError(f"vehicle 1 did not answer {what}") from None
        if r != mav.MAV_RESULT_ACCEPTED:
            name = mav.enums["MAV_RESULT"][r].name if r in mav.enums["MAV_RESULT"] else r
            raise FlightError(f"vehicle 1 answered {name} to {what}")
        self.view.new_episode()
        f = self.fleet
        f.pos_t[:] = -np.inf  # samples from before the reset must not count
        f.tgt_t[:] = -np.inf
        self.wait_world(after=f.clock + 1e-3)

    def load_obstacles(self) -> None:
        """Obstacles: the fence exclusion circles vehicle 1 reports, cross-checked with the
        mission's fixed obstacles."""
        circles = self._download_fence(0)
        m = self.m
        if circles is None:
            circles = [(c.x, c.y, c.radius) for c in m.obstacles.fixed]
            self.notes.append("fence download failed: obstacles from the mission's fixed list only")
        for c in m.obstacles.fixed:
            if not any(math.hypot(c.x - x, c.y - y) < 0.01 and abs(c.radius - r) < 0.01
                       for x, y, r in circles):
                self.notes.append(f"mission obstacle at ({c.x}, {c.y}) is not in the vehicles' fence")
        if len(circles) > self.view.M:
            self.notes.append(f"fence has {len(circles)} exclusion circles, the mission at most "
                              f"{self.view.M}: extra ones ignored")
        self.obstacles = circles[: self.view.M]
        self.view.set_obstacles(self.obstacles)

    def _download_fence(self, i: int, timeout: float = 5.0):
        T_FENCE = mav.MAV_MISSION_TYPE_FENCE
        items: dict[int, object] = {}
        count = None
        end = time.monotonic() + timeout
        last = 0.0
        while time.monotonic() < end:
            now = time.monotonic()
            if now - last > 0.3:
                last = now
                if count is None:
                    self.link.send(i, mav.MAVLink_mission_request_list_message(i + 1, 1, T_FENCE))
                else:
                    for s in range(count):
                        if s not in items:
                            self.link.send(i, mav.MAVLink_mission_request_int_message(i + 1, 1, s, T_FENCE))
                            break
            for v, msg, _ in self.pump(0.01):
                if v != i:
                    continue
                t = msg.get_type()
                if t == "MISSION_COUNT" and msg.mission_type == T_FENCE and count is None:
                    count = msg.count
                    last = 0.0
                elif t == "MISSION_ITEM_INT" and msg.mission_type == T_FENCE:
                    items[msg.seq] = msg
                    last = 0.0
            if count is not None and len(items) >= count:
                self.link.send(i, mav.MAVLink_mission_ack_message(i + 1, 1, 0, T_FENCE))
                out = []
                for s in range(count):
                    it = items[s]
                    if it.command == FENCE_CIRCLE_EXCLUSION:
                        x, y = self.geo.from_e7(it.x, it.y)
                        out.append((x, y, it.param1 / self.geo.mpu))
                return out
        return None

    def airborne(self) -> np.ndarray:
        f = self.fleet
        return np.array([f.armed(i) and f.pos[i, 2] > 0.5 * self.m.world.altitude
                         for i in range(self.n)])

    def takeoff(self) -> None:
        f = self.fleet
        if self.airborne().all():
            return
        self.wait(lambda: bool(f.health_seen.all()), 5.0, "SYS_STATUS from every vehicle")
        bad = [i + 1 for i in range(self.n) if not f.health_ok[i]]
        if bad:
            raise FlightError(f"pre-arm check failing on vehicle(s) {', '.join(map(str, bad))}")
        self._handover_hook()  # on the ground nothing moves: speed up before the takeoff
        self.command_all(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1, what="arm")
        alt = self.m.world.altitude
        # PX4 reads COMMAND_LONG takeoff altitudes as AMSL, ArduPilot as relative to home
        p7 = alt + self.geo.alt0 if self.profile == "px4" else alt
        self.command_all(mav.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, math.nan, math.nan, math.nan, p7,
                         what="takeoff")
        self.wait(lambda: all(f.pos[i, 2] >= alt - 1.0 and not self.in_takeoff(i)
                              for i in range(self.n)), self.opt.takeoff_timeout_s,
                  f"all vehicles to reach {alt:g} m and complete the takeoff")

    def in_takeoff(self, i: int) -> bool:
        c = int(self.fleet.custom_mode[i])
        if self.profile == "px4":
            return (c >> 16) & 0xFF == PX4_AUTO and (c >> 24) & 0xFF == 2
        return c == 13

    def start_lockstep(self) -> None:
        """SITL only (with a scenario): stop the SITL's clock now (MAV_CMD_USER_2, param1 0)
        and wait for its snapshot — every vehicle and target at the hold time, which is the
        first decision's instant. From then on the SITL runs one decision period per grant
        and holds: each decision sees the world at exactly its instant, and its setpoints
        act from that instant on, as the env applies an action — at any --speedup and load."""
        r = self.command_ack(0, LOCKSTEP, 0, 0, 0, 0, 0, 0, 0, timeout=3.0)
        if r != mav.MAV_RESULT_ACCEPTED:
            self.notes.append("the SITL refused lockstep: free-running decisions")
            return
        f = self.fleet
        self.t_hold = f.ack_param2.get((0, LOCKSTEP), 0) * 1e-3
        self.lockstep = True
        self.wait(lambda: self._snapshot_in(self.t_hold), 5.0, "the SITL's lockstep snapshot")

    def _snapshot_in(self, t: float) -> bool:
        """Lockstep: every vehicle not lost and every target heard has a sample of time ≥ t."""
        f = self.fleet
        live = ~f.lost
        heard = np.isfinite(f.tgt_t)
        return bool((f.pos_t[live] >= t - 1e-6).all() and (f.tgt_t[heard] >= t - 1e-6).all())

    def grant(self, t: float) -> None:
        """Lockstep: let the SITL run until vehicle time ``t`` (no ACK awaited)."""
        self.link.command(0, LOCKSTEP, int(round(t * 1000)), 0, 0, 0, 0, 0, 0)

    def stop_lockstep(self) -> None:
        if not self.lockstep:
            return
        self.lockstep = False
        try:
            self.command_ack(0, LOCKSTEP, -1, 0, 0, 0, 0, 0, 0, timeout=2.0)
        except FlightError as e:
            self.notes.append(str(e))

    def hand_over(self) -> None:
        """GUIDED (ArduPilot) or OFFBOARD after streaming setpoints (PX4)."""
        f = self.fleet
        if self.opt.scenario is not None and self.opt.lockstep:
            self.start_lockstep()
        for i in range(self.n):  # hold the current course until the policy's first decision
            self.sp[i] = f.pos[i, 3], max(f.pos[i, 4], self.lim[0]), self.m.world.altitude
        if self.profile == "px4":
            end = time.monotonic() + 0.4
            while time.monotonic() < end:
                self.send_all()
                self.pump(0.05)
            self.command_all(mav.MAV_CMD_DO_SET_MODE, 1, PX4_OFFBOARD, 0, what="OFFBOARD")
        else:
            self.command_all(mav.MAV_CMD_DO_SET_MODE, 1, APM_GUIDED, what="GUIDED")
            if (np.abs(f.pos[:, 2] - self.m.world.altitude) > 2.0).any():
                self.command_all(mav.MAV_CMD_GUIDED_CHANGE_ALTITUDE, 0, 0, 0, 0, 0, 0,
                                 self.m.world.altitude, what="altitude")
        self.send_all()
        self._handover_hook()

    def _handover_hook(self) -> None:
        if self.on_handover is not None:
            hook, self.on_handover = self.on_handover, None
            hook()

    def send_all(self) -> None:
        for i in range(self.n):
            if not self.fleet.lost[i]:
                self.setpoints.send(i, *self.sp[i])
        self._last_send = time.monotonic()

    def end(self) -> None:
        if self.link is None or self.profile is None:
            return
        self.stop_lockstep()
        if self.opt.end_mode == "rtl":
            p = (1, APM_RTL) if self.profile != "px4" else (1, PX4_AUTO, PX4_RTL)
        else:
            p = (1, APM_LOITER) if self.profile != "px4" else (1, PX4_AUTO, PX4_LOITER)
        try:
            self.command_all(mav.MAV_CMD_DO_SET_MODE, *p, what=self.opt.end_mode.upper(), timeout=3.0)
        except FlightError as e:
            self.notes.append(str(e))

    # -- the control loop ------------------------------------------------------------------
    def control(self) -> dict:
        f, v, m = self.fleet, self.view, self.m
        dt = m.world.dt
        max_steps = self.opt.max_steps or m.world.max_steps
        resend = 1.0 / self.opt.rate_hz
        t0 = self.t_hold if self.lockstep else f.clock
        k, hold = 0, 0
        outcome = None
        min_sep, min_gap = math.inf, math.inf
        lost_seen: set[int] = set()
        collisions = 0
        self.t0 = t0
        self.ack_failures = 0
        while True:
            self._check_stop()
            now = time.monotonic()
            wait = max(0.0, min(resend - (now - self._last_send), 0.05))
            got = self.pump(wait)
            if f.acks:
                self.ack_failures += sum(1 for a in f.acks if a[2] != mav.MAV_RESULT_ACCEPTED)
                f.acks.clear()
            for i in f.update_lost():
                lost_seen.add(int(i))
                self.link.stats[i].lost_events += 1
                self.notes.append(f"vehicle {i + 1} lost (silent > {self.opt.lost_after_s:g} s) at step {k}")
            if f.lost.all():
                outcome = "lost"
                break
            t_k = t0 + k * dt
            if (self._snapshot_in(t_k) if self.lockstep else f.clock > t_k + 1e-6):
                rx_wall = max((w for _, _, w in got), default=time.monotonic())
                f.fill(t_k, v.uav, v.uav_ok, v.tgt, v.tgt_ok)
                v.geometry()
                if k > 0:
                    holds, col, out = v.check()
                    hold = hold + 1 if holds else 0
                    d, g = v.min_separation()
                    min_sep, min_gap = min(min_sep, d), min(min_gap, g)
                    collisions += int(col)
                    if hold >= m.task.hold_steps and not col and not out:
                        outcome = "success"
                    elif col:
                        outcome = "collision"
                    elif out:
                        outcome = "out_of_bounds"
                    elif k >= max_steps:
                        outcome = "timeout"
                obs = v.observe(hold)
                if outcome is not None and not self.opt.end_on_outcome and k < max_steps:
                    outcome = None
                if outcome is not None:
                    self._log_step(k, t_k, obs, None, hold, None, outcome)
                    break
                if self.opt.kill_after_steps is not None and k >= self.opt.kill_after_steps:
                    outcome = "killed"
                    break
                act = np.asarray(self.act(v), dtype=np.float32)
                for i in range(self.n):
                    if v.uav_ok[i]:
                        psi, spd = action_to_setpoint(float(act[i, 0]), float(act[i, 1]),
                                                      v.uav[i, S_PSI], self.lim)
                        self.sp[i] = psi, spd, m.world.altitude
                self.send_all()
                if self.lockstep:
                    self.grant(t_k + dt)
                lat = (time.monotonic() - rx_wall) * 1e3
                self.latency_ms.append(lat)
                self._log_step(k, t_k, obs, act, hold, lat, None)
                if self.progress:
                    self.progress(k)
                k += 1
            elif time.monotonic() - self._last_send >= resend:
                self.send_all()
        self.steps = k
        return dict(outcome=outcome, steps=k, handover_t=round(t0, 3), collisions=collisions,
                    min_separation_m=None if not math.isfinite(min_sep) else min_sep * self.geo.mpu,
                    min_obstacle_gap_m=None if not math.isfinite(min_gap) else min_gap * self.geo.mpu,
                    lost=sorted(i + 1 for i in lost_seen), setpoint_nacks=self.ack_failures)

    def _log_step(self, k, t, obs, act, hold, lat, outcome) -> None:
        if self.log is None:
            return
        v, wall = self.view, time.monotonic()
        ua, ta = self.fleet.ages(t)
        self.log.write("/bridge/step", {
            "k": k, "t_vehicle": t - self.t0, "hold": hold, "outcome": outcome,
            "uav": v.uav[:, [S_X, S_Y, S_PSI, S_V]].round(6).tolist(), "uav_ok": v.uav_ok.tolist(),
            "tgt": v.tgt[:, [S_X, S_Y, S_PSI, S_V]].round(6).tolist(), "tgt_ok": v.tgt_ok.tolist(),
            "age_uav_s": [round(float(a), 4) if math.isfinite(a) else None for a in ua],
            "age_tgt_s": [round(float(a), 4) if math.isfinite(a) else None for a in ta],
            "obs": obs.round(6).tolist(), "force": v.force.round(5).tolist(),
            "action": None if act is None else act.round(6).tolist(),
            "setpoint": [[round(math.degrees(0.5 * math.pi - s[0]) % 360, 3), round(s[1] * self.geo.mpu, 3)]
                         for s in self.sp],
            "latency_ms": lat}, wall)
        if act is not None:  # Critic2 of the action sent, on the APF force of this world
            q = critic2(v.force, act)
            ok = v.uav_ok
            self.log.write("/bridge/critic", {
                "k": k, "t_vehicle": t - self.t0,
                "force": [[round(float(x), 6) for x in v.force[i]] if ok[i] else None for i in range(self.n)],
                "force_norm": [round(float(np.hypot(*v.force[i])), 6) if ok[i] else None for i in range(self.n)],
                "q_f": [round(float(q[i]), 6) if ok[i] else None for i in range(self.n)]}, wall)
        for i in range(self.n):
            if v.uav_ok[i]:
                lat_, lon_ = self.geo.to_latlon(v.uav[i, S_X], v.uav[i, S_Y])
                self.log.fix(f"/vehicle/{i + 1}/fix", lat_, lon_, self.geo.alt0 + self.fleet.pos[i, 2], wall)
        for j in range(v.T):
            if v.tgt_ok[j]:
                lat_, lon_ = self.geo.to_latlon(v.tgt[j, S_X], v.tgt[j, S_Y])
                self.log.fix(f"/target/{j}/fix", lat_, lon_, self.geo.alt0, wall)
        self.log.scene(self._scene(), wall)
        self.log.maybe_flush()

    def _scene(self) -> list[dict]:
        v, s, alt = self.view, self.geo.mpu, self.m.world.altitude
        q = {"x": 0, "y": 0, "z": 0, "w": 1}

        def pose(x, y, z=0.0):
            return {"position": {"x": x * s, "y": y * s, "z": z}, "orientation": q}
        ents = [{"id": "obstacles", "cylinders": [
            {"pose": pose(x, y, alt / 2), "size": {"x": 2 * r * s, "y": 2 * r * s, "z": alt},
             "bottom_scale": 1, "top_scale": 1, "color": {"r": 0.5, "g": 0.5, "b": 0.5, "a": 0.6}}
            for x, y, r in self.obstacles]}]
        d = 2 * self.m.uav.radius * s
        ents.append({"id": "uavs", "spheres": [
            {"pose": pose(v.uav[i, S_X], v.uav[i, S_Y], alt), "size": {"x": d, "y": d, "z": d},
             "color": {"r": 0.1, "g": 0.4, "b": 1.0, "a": 1.0}} for i in range(self.n) if v.uav_ok[i]]})
        ro = self.m.task.ring.outer * 2 * s
        ents.append({"id": "targets", "spheres": [
            {"pose": pose(v.tgt[j, S_X], v.tgt[j, S_Y]), "size": {"x": d, "y": d, "z": d},
             "color": {"r": 1.0, "g": 0.2, "b": 0.1, "a": 1.0}} for j in range(v.T) if v.tgt_ok[j]],
            "cylinders": [{"pose": pose(v.tgt[j, S_X], v.tgt[j, S_Y], alt), "size": {"x": ro, "y": ro, "z": 1.0},
                           "bottom_scale": 1, "top_scale": 1, "color": {"r": 0.2, "g": 0.8, "b": 0.2, "a": 0.2}}
                          for j in range(v.T) if v.tgt_ok[j]]})
        return ents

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
                self.log.write("/bridge/meta", self.meta())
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
                stats = self.link_stats()
                self.link.close()
            else:
                stats = []
        lat = np.array(self.latency_ms) if self.latency_ms else None
        report = {
            "mission": self.m.name, "policy": self.label, "profile": self.profile,
            "vehicles": self.n, "success": res.get("outcome") == "success", **res,
            "step_cost": res.get("steps") if res.get("outcome") == "success" else None,
            "latency_ms": None if lat is None else {
                "p50": round(float(np.percentile(lat, 50)), 3),
                "p99": round(float(np.percentile(lat, 99)), 3),
                "max": round(float(lat.max()), 3), "n": int(len(lat))},
            "links": stats, "notes": self.notes, "wall_s": round(time.monotonic() - t_start, 3),
            "end_mode": self.opt.end_mode}
        if interrupted:
            report["interrupted"] = True
        if self.log is not None:
            self.log.write("/bridge/report", report)
        return report

    def meta(self) -> dict:
        m = self.m
        b = m.world.bounds
        return {"mission": m.name, "mission_hash": m.content_hash, "vehicles": self.n,
                "targets": self.view.T, "profile": self.profile, "policy": self.label,
                "bounds": [b.x.min, b.x.max, b.y.min, b.y.max], "dt": m.world.dt,
                "ring": [m.task.ring.inner, m.task.ring.outer], "uav_radius": m.uav.radius,
                "metres_per_unit": m.world.metres_per_unit,
                "origin": [m.world.origin.lat, m.world.origin.lon, m.world.origin.alt],
                "obstacles": [list(c) for c in self.obstacles],
                "episode": None if self.opt.scenario is None else dict(zip(("index", "of", "seed"), self.opt.scenario)),
                "mission_json": m.model_dump(mode="json")}

    def link_stats(self) -> list[dict]:
        out = []
        now = time.monotonic()
        for i, s in enumerate(self.link.stats):
            out.append({"sysid": i + 1, "rx_msgs": s.rx_msgs, "tx_msgs": s.tx_msgs,
                        "rx_bytes": s.rx_bytes, "tx_bytes": s.tx_bytes,
                        "max_gap_s": round(s.max_gap_s, 3),
                        "silent_s": None if s.last_wall is None else round(now - s.last_wall, 3),
                        "lost": bool(self.fleet.lost[i]) or s.lost_events > 0})
        return out
