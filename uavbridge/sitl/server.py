"""The SITL server: N autopilots, one selector loop, one fixed-step sim clock.

Per tick (sim time ``1/tick_hz``): inbound frames received since the last tick are
handled in arrival order, guidance produces every vehicle's setpoint, ``step_batch``
advances all flying vehicles at once, targets move once per mission ``dt``, slow checks
(failsafes, battery) run at 10 Hz, then due telemetry goes out. Inbound traffic only
changes state at tick boundaries, so a command sequence keyed to sim time gives the same
trajectory at any ``--speedup``.
"""

from __future__ import annotations

import math
import selectors
import sys
import threading
import time
from collections import Counter, deque

import numpy as np
from pymavlink.dialects.v20 import ardupilotmega as mav

from uavbridge.errors import MissionError
from uavbridge.mission import load_mission
from uavbridge.sim.vehicle import L_VMIN, S_ALT, S_V, S_X, S_Y, pack_limits
from uavbridge.sitl import telemetry as tm
from uavbridge.mavlink.codec import FastFrame
from uavbridge.sitl.messages import Messages
from uavbridge.sitl.autopilot import Autopilot
from uavbridge.sitl.clock import SimClock
from uavbridge.sitl.faults import FaultLog
from uavbridge.sitl.fence import fence_from_items
from uavbridge.mavlink.geo import Geo
from uavbridge.sitl.context import HandlerContext
from uavbridge.sitl.inbound import Inbound
from uavbridge.sitl.lockstep import Lockstep
from uavbridge.sitl.mission_proto import T_FENCE, MissionProtocol, default_fence
from uavbridge.mavlink.modes import Mode, Profile
from uavbridge.sitl.outbound import Outbound
from uavbridge.sitl.options import SitlOptions, check_options
from uavbridge.sitl.params import ParamTable
from uavbridge.sitl.physics import Physics
from uavbridge.mavlink.signing import Verifier, now_timestamp, sign_outgoing
from uavbridge.sitl.transport import UdpEndpoint, split_frames
from uavbridge.sitl.truth import TruthLog
from uavbridge.sitl.world import World

M = mav
RADIO_STATUS = mav.MAVLINK_MSG_ID_RADIO_STATUS  # radios inject it unsigned
MAV_COMP_ID_ADSB = mav.MAV_COMP_ID_ADSB
PEER_TTL_S = 30.0


FREEZE_S = 30.0  # a scenario reset holds the world still at most this long (wall s)


class Sitl:
    def __init__(self, opt: SitlOptions) -> None:
        check_options(opt)
        self.opt = opt
        self.mission = mission = load_mission(opt.mission)
        if mission.uav.model != "fixed_wing":
            raise MissionError(f"{mission.name}: uav.model {mission.uav.model} missions are env "
                               "only (the SITL flies fixed wings); use sim, train or eval")
        seed = mission.seed if opt.seed is None else opt.seed
        n = self.n = opt.n
        w = mission.world
        self.mpu = w.metres_per_unit
        self.geo = Geo(w.origin.lat, w.origin.lon, w.origin.alt, self.mpu)
        self.seed = seed
        self.world = World(mission, n, seed)
        self.episode: tuple[int, int, int] | None = None  # (i, of, seed) after a scenario reset
        self.frozen_until: float | None = None  # wall time; the world holds still until then
        self.lim = pack_limits(mission.uav, self.mpu)
        self.profile = Profile(opt.profile)
        self.clock = SimClock(opt.tick_hz, opt.speedup)
        self.dt = self.clock.dt
        self.phys = Physics(opt, mission, n, self.lim, self.dt, seed, self.geo)
        self.truth: TruthLog | None = None  # kept only for a harness that asks (keep_truth)
        self.states = self.phys.states    # true states, [n, STATE_DIM] (a view, live)
        self.sensed = self.phys.sensed    # what the autopilot and telemetry see
        self.states[:] = self.world.uav0
        self.setpoints = np.zeros((n, 3))
        self.flying = np.zeros(n, dtype=np.bool_)
        self.response = self.phys.response
        self.counters: Counter = Counter()
        vmin, vmax = mission.uav.min_speed * self.mpu, mission.uav.max_speed * self.mpu
        cruise = 0.5 * (vmin + vmax)
        turn_r = cruise / math.radians(mission.uav.max_turn_rate_deg)
        loiter_r = max(2.0 * turn_r, 40.0)
        wp_r = max(1.5 * turn_r, 20.0)
        fence_items = default_fence(self.mission.world.bounds, self.world.obstacles(), self.geo, self.mpu)
        self.aps: list[Autopilot] = []
        self.missions: list[MissionProtocol] = []
        for i in range(n):
            ap = Autopilot(idx=i, sysid=i + 1, profile=self.profile,
                           params=ParamTable(opt.profile, i + 1, vmin, vmax, loiter_r, wp_r),
                           lim=self.lim, mpu=self.mpu, alt0=w.origin.alt, tick_dt=self.dt, geo=self.geo)
            ap.items[T_FENCE] = list(fence_items)
            ap.fence = fence_from_items(fence_items, lambda it: self.geo.from_latlon_e7(it.x, it.y),
                                        self.mpu)[0]
            s = self.states[i]
            if opt.start == "air":
                self._spawn_air(ap, s)
                ap.events.clear()
            else:
                s[S_ALT] = 0.0
                s[S_V] = self.lim[L_VMIN]
                ap.set_home(float(s[S_X]), float(s[S_Y]), 0.0)
            self.flying[i] = ap.flying
            self.aps.append(ap)
            self.missions.append(MissionProtocol(ap, lambda msg, addr, i=i: self.reply(i, msg, addr),
                                                 self.geo))
        self.prev_alt = self.states[:, S_ALT].copy()
        self.phys.settle(self.prev_alt)
        for i, ap in enumerate(self.aps):
            ap.params.add_values(self.phys.param_values(i))
        key = opt.signing_key
        self.codecs = []
        for i in range(n + 1):  # the last one is the tracker
            sysid, comp = (i + 1, 1) if i < n else (opt.tracker_sysid, MAV_COMP_ID_ADSB)
            c = mav.MAVLink(None, srcSystem=sysid, srcComponent=comp)
            if key:
                sign_outgoing(c, key)
            self.codecs.append(c)
        self.decoder = mav.MAVLink(None)  # stateless decode of validated frames
        self.verifier = Verifier(key) if key else None
        self.sched = tm.Scheduler(n, opt.tick_hz, tm.default_rates(opt.position_rate_hz, opt.profile == "px4"))
        self.D = np.zeros((n, tm.D_DIM))
        self._dtick = -1
        self._fast = None if key else {tm.GLOBAL_POSITION_INT: FastFrame(M.MAVLink_global_position_int_message),
                                       tm.ATTITUDE: FastFrame(M.MAVLink_attitude_message)}
        self.pending_oneshot: list[tuple[int, int, tuple]] = []
        self.param_queue: deque = deque()
        self.inbox: list[tuple[int, bytes, tuple]] = []
        self.endpoints: list[UdpEndpoint] = []
        self.tracker: UdpEndpoint | None = None
        self._next_target_t = w.dt
        self._target_every = self.sched.ticks(opt.target_rate_hz)
        self._wall_1hz = 0.0
        self.faults = FaultLog(self.counters)
        self.unix0 = time.time()
        self.started = threading.Event()
        self.msgs = Messages(self)
        self.out = Outbound(self.endpoints, self.codecs, self.msgs, self.aps, self.sched,
                            self._fast, self.pending_oneshot, self.faults)
        self.reply, self.broadcast = self.out.reply, self.out.broadcast
        self.ctx = HandlerContext(
            n=n, aps=self.aps, states=self.sensed, missions=self.missions, endpoints=self.endpoints,
            profile=self.profile, geo=self.geo, clock=self.clock, sched=self.sched,
            counters=self.counters, param_queue=self.param_queue, pending_oneshot=self.pending_oneshot,
            reply=self.reply, broadcast=self.broadcast, build=self.msgs.build, control=self)
        self.inbound = Inbound(self.ctx)
        self.lock = Lockstep(self.clock, self.counters, self.aps, self.out)
        # Compile (or load from numba's cache) the kernels now, not on the first tick a
        # client is already waiting on.
        self.phys.warm(self.setpoints)
        self.msgs._d()
        self._log = None
        self._live = None

    @staticmethod
    def _spawn_air(ap: Autopilot, s: np.ndarray) -> None:
        """Armed and loitering at ``s`` (the spawn state), home below it."""
        ap.armed = ap.flying = True
        ap.set_home(float(s[S_X]), float(s[S_Y]), 0.0)
        ap.set_mode(Mode.LOITER, s)

    # -- scenario control (SITL only: MAV_CMD_USER_1, docs/sitl.md) ----------------------
    def flies_env_step(self) -> bool:
        """The env twin (``--fidelity env``), not the realistic vehicle."""
        return not self.phys.real

    def reset_episode(self, episode: int, of: int, seed: int | None = None,
                      freeze_s: float = FREEZE_S) -> None:
        """Re-draw the world as episode ``episode`` of ``eval --episodes of --seed seed``
        (default: ``--seed``) and re-spawn every vehicle airborne at its spawn point in
        LOITER, as the env starts an episode. The world (vehicles and targets) then holds
        still — telemetry flowing — until every vehicle is in GUIDED / OFFBOARD (the
        bridge's hand-over) or ``freeze_s`` wall seconds have passed."""
        from uavbridge.sim.rollout import episode_slot
        seed = self.seed if seed is None else seed
        e, r = episode_slot(episode, of)
        self.world = World(self.mission, self.n, seed, env=e, episode=r)
        self.states[:] = self.world.uav0
        fence = default_fence(self.mission.world.bounds, self.world.obstacles(), self.geo, self.mpu)
        for i, ap in enumerate(self.aps):
            s = self.states[i]
            ap.items[T_FENCE] = list(fence)
            ap.fence = fence_from_items(fence, lambda it: self.geo.from_latlon_e7(it.x, it.y),
                                        self.mpu)[0]
            ap.speed_override = None
            # a fresh vehicle, as an episode starts in the env: full battery, no failsafe
            # latched (else a long `fly --episodes N` runs the battery low mid-episode: RTL)
            ap.consumed_mah = 0.0
            ap.batt_fs = ap.fence_fs = ap.gcs_fs = ap.crashed = False
            self._spawn_air(ap, s)
            ap.say(mav.MAV_SEVERITY_INFO, f"Scenario: episode {episode} of {of}, seed {seed}")
            self.flying[i] = True
        self.prev_alt[:] = self.states[:, S_ALT]
        self.phys.settle(self.prev_alt, env=e, episode=r)
        for i, ap in enumerate(self.aps):
            ap.params.add_values(self.phys.param_values(i))
        self.lock.end()  # a new episode ends any lockstep of the last one
        self.episode = (episode, of, seed)
        self.frozen_until = time.monotonic() + freeze_s

    def _frozen(self, wall: float) -> bool:
        if self.frozen_until is None:
            return False
        if wall > self.frozen_until or all(ap.mode in (Mode.GUIDED, Mode.OFFBOARD) for ap in self.aps):
            self.frozen_until = None
            self._next_target_t = self.clock.sim_time + self.mission.world.dt
            return False
        return True

    # -- lockstep (SITL only: MAV_CMD_USER_2, docs/sitl.md) -------------------------------
    def keep_truth(self) -> None:
        """Log the true states every tick from now on (``sitl/truth.py``), for an in-process
        harness that judges flights on them; off by default, as nothing over MAVLink reads it."""
        if self.truth is None:
            self.truth = TruthLog(self.n, len(self.world.tgt), self.dt)

    def lockstep_grant(self, until_ms: int) -> int:
        return self.lock.grant(until_ms)

    def lockstep_off(self, why: str) -> None:
        self.lock.off(why)

    def _crashed(self, i: int) -> None:
        """A JSBSim vehicle diverged or hit the ground: it is down, and says so once (the
        other vehicles fly on)."""
        ap = self.aps[i]
        ap.flying = ap.armed = False
        ap.crashed = True
        ap.say(M.MAV_SEVERITY_CRITICAL, "Crash: the airframe diverged or hit the ground")
        self.counters["crashed"] += 1
        print(f"sitl: vehicle {i + 1} crashed (JSBSim airframe); the others fly on",
              file=sys.stderr)

    def param_changed(self, i: int, name: str, value: float) -> None:
        """PARAM_SET: a realism parameter (``sitl/realism.py``) changes vehicle ``i``'s
        simulation now; the table then shows the value the simulation took."""
        if self.phys.set_param(i, name, value):
            self.aps[i].params.add_values(self.phys.param_values(i))

    @property
    def hold_tick(self) -> int | None:
        return self.lock.hold_tick

    # -- sockets ---------------------------------------------------------------------------
    def open(self) -> None:
        o = self.opt
        self.sel = selectors.DefaultSelector()
        try:
            for i in range(self.n):
                port = o.local_port_base + i if o.local_port_base else 0
                ep = UdpEndpoint(f"vehicle {i + 1}", o.bind, port, self.counters)
                self.endpoints.append(ep)
                if o.gcs_port:
                    ep.dests.append((o.bind if o.bind != "0.0.0.0" else "127.0.0.1", o.gcs_port))
                if o.api_port_base:
                    ep.dests.append((o.bind if o.bind != "0.0.0.0" else "127.0.0.1", o.api_port_base + i))
                self.sel.register(ep.sock, selectors.EVENT_READ, i)
            self.tracker = UdpEndpoint("tracker", o.bind, o.tracker_port, self.counters)
            self.tracker.dests = sorted({d for ep in self.endpoints for d in ep.dests})
            self.sel.register(self.tracker.sock, selectors.EVENT_READ, -1)
        except Exception:
            self.close()
            raise
        if o.log:
            from uavbridge.sitl.log import StateLog
            self._log = StateLog(o.log, self)
        if o.live is not None:
            from uavbridge.live import LiveServer
            from uavbridge.sitl.live import LiveState
            self._live = LiveState(LiveServer(o.live, o.live_host), self)

    @property
    def live_port(self) -> int | None:
        """The port ``--live`` serves on (None without it)."""
        return None if self._live is None else self._live.server.port

    def close(self) -> None:
        for ep in self.endpoints + ([self.tracker] if self.tracker else []):
            ep.close()
        self.endpoints.clear()  # the same list the handlers and the outbound side hold
        self.tracker = None
        if getattr(self, "sel", None) is not None:
            self.sel.close()
            self.sel = None
        if self._log is not None:
            self._log.close()
            self._log = None
        if self._live is not None:
            self._live.close()
            self._live = None

    def table(self) -> str:
        o = self.opt
        rows = [f"uavbridge sitl · mission {self.mission.name} · profile {o.profile} · {self.n} vehicles"
                f" · speedup {o.speedup:g} · signing {'on' if o.signing_key else 'off'}",
                f"{'vehicle':>7}  {'sysid':>5}  {'listens on':<21}  streams to"]
        for i, ep in enumerate(self.endpoints):
            dests = ", ".join(f"{a}:{p}" for a, p in ep.dests) or "(learned peers only)"
            rows.append(f"{i:>7}  {i + 1:>5}  {ep.addr[0]}:{ep.addr[1]:<11}  {dests}")
        if self.tracker:
            rows.append(f"targets: {self.world.tgt.shape[0]} as ADSB_VEHICLE from sysid "
                        f"{o.tracker_sysid} (listens {self.tracker.addr[0]}:{self.tracker.addr[1]})")
        rows.append(f"obstacles: {len(self.world.obstacles())} fence exclusion circles (MISSION_TYPE_FENCE)")
        d = self.phys.describe()
        rows.append(f"fidelity {d['fidelity']} ({d['model']}) · {d['weather']}")
        return "\n".join(rows)

    # -- main loop --------------------------------------------------------------------------
    def run(self, stop: threading.Event | None = None, max_sim_s: float | None = None) -> None:
        """Serve until ``stop`` is set (or ``max_sim_s`` of sim time); sockets must be open."""
        stop = stop or threading.Event()
        clock = self.clock
        clock.t0 = time.monotonic() - clock.tick * clock.dt / clock.speedup  # resume, no jump
        self.started.set()
        sel = self.sel
        while not stop.is_set():
            if max_sim_s is not None and clock.sim_time >= max_sim_s:
                break
            if self.lock.held_now():  # lockstep: time stands; serve inbound until the next grant
                for key, _ in sel.select(0.005):
                    self._recv(key.data)
                self.step()
                continue
            wait = clock.wait_s(time.monotonic())
            if wait > 1e-3:  # epoll sleeps in whole ms: a tick up to 1 ms early never drifts
                for key, _ in sel.select(min(wait, 0.05)):
                    self._recv(key.data)
                continue
            for key, _ in sel.select(0):
                self._recv(key.data)
            self.step()

    def _recv(self, idx: int) -> None:
        ep = self.tracker if idx < 0 else self.endpoints[idx]
        for data, addr in ep.recv_all():
            self.inbox.append((idx, data, addr))

    def step(self) -> None:
        """One tick of sim time."""
        wall = time.monotonic()
        held = self.lock.held_now()
        if self.inbox:
            inbox, self.inbox = self.inbox, []
            for idx, data, addr in inbox:
                self._ingest(idx, data, addr, wall)
        if held and not self.lock.held_now():
            # released by a grant: whatever the client sent before it (the setpoints of this
            # decision, to other vehicles' sockets) is in the socket buffers by now
            for key, _ in self.sel.select(0):
                self._recv(key.data)
            inbox, self.inbox = self.inbox, []
            for idx, data, addr in inbox:
                self._ingest(idx, data, addr, wall)
        if self.lock.held(wall):
            self.out.announce()
            for i in range(self.n):
                self.missions[i].tick(wall)
            if self.param_queue:
                self.inbound.send_params()
            return
        st, sp, t = self.sensed, self.setpoints, self.clock.sim_time
        phys, px4 = self.phys, self.profile.is_px4
        frozen = self._frozen(wall)
        for i, ap in enumerate(self.aps if not frozen else ()):
            s = st[i]
            if not ap.flying:
                if ap.armed and (ap.mode is Mode.TAKEOFF or (ap.mode is Mode.AUTO and ap.has_nav)):
                    ap.flying = True
                    ap.say(M.MAV_SEVERITY_INFO, "Takeoff started")
                else:
                    self.flying[i] = False
                    continue
            self.flying[i] = True
            psi, v, alt = ap.guidance(s, t, self.geo)  # navigates on what it senses
            sp[i, 0], sp[i, 1], sp[i, 2] = psi, v, alt
            hold = ap.heading_hold is not None and ap.mode is Mode.GUIDED and not px4
            phys.guided_hold(i, hold, ap.heading_on_course, ap.heading_accel)
        self.prev_alt[:] = self.states[:, S_ALT]
        client = np.fromiter((ap.client_velocity for ap in self.aps), np.bool_, self.n)
        self.phys.step(sp, self.flying, client, frozen, self.prev_alt)
        for i in phys.new_crashes():
            self._crashed(i)
        self.clock.tick += 1
        tick = self.clock.tick
        if not frozen and self.clock.sim_time >= self._next_target_t - 1e-9:
            self.world.move_targets()
            self._next_target_t += self.mission.world.dt
        if self.truth is not None:
            self.truth.record(tick, self.states, self.world.tgt)
        # 10 Hz slow checks, staggered by vehicle index
        phase = tick % 5
        for i in range(phase, self.n, 5):
            self.aps[i].slow_update(st[i], 5 * self.dt, wall)
            self.missions[i].tick(wall)
        self.out.announce()
        self.out.telemetry(tick)
        if self.param_queue:
            self.inbound.send_params()
        if self._target_every and tick % self._target_every == 0:
            self.msgs.send_targets(tick)
        if wall - self._wall_1hz >= 1.0:
            self._wall_1hz = wall
            ts = now_timestamp()
            for c in self.codecs:
                if c.signing.secret_key:
                    c.signing.timestamp = max(c.signing.timestamp, ts)
            for ep in self.endpoints:
                ep.expire(wall, PEER_TTL_S)
        if self._log is not None:
            self._log.tick(tick)
        if self._live is not None:
            self._live.tick(tick)

    # -- inbound ----------------------------------------------------------------------------
    def _ingest(self, idx: int, data: bytes, addr: tuple, wall: float) -> None:
        cnt = self.counters
        for msgid, sysid, compid, signed, frame in split_frames(data, cnt):
            if self.verifier is not None:
                if signed:
                    why = self.verifier.check(frame, sysid, compid)
                    if why:
                        cnt[f"rx_{why}"] += 1
                        continue
                elif msgid != RADIO_STATUS:
                    cnt["rx_unsigned_rejected"] += 1
                    continue
            try:
                msg = self.decoder.decode(bytearray(frame))
            except Exception:  # a frame that passed CRC but does not decode: counted
                cnt["rx_decode_error"] += 1
                continue
            cnt["rx_frames"] += 1
            if idx < 0:
                continue  # the tracker only talks
            ep = self.endpoints[idx]
            if addr not in ep.dests:
                ep.learn(addr, wall)
            try:
                self.inbound.dispatch(idx, msg, addr, wall)
            except Exception as e:  # a bug must not take N vehicles down; loud and counted
                self.faults.record(f"handling {msg.get_type()}", e)
