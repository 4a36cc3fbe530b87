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
import traceback
from collections import Counter, deque

import numpy as np
from pymavlink.dialects.v20 import ardupilotmega as mav

from uavbridge.errors import UserError
from uavbridge.mission import load_mission
from uavbridge.sim.vehicle import L_VMIN, S_ALT, S_V, S_X, S_Y, pack_limits, step_batch
from uavbridge.sitl import telemetry as tm
from uavbridge.sitl.codec import FastFrame, pack
from uavbridge.sitl.messages import Messages
from uavbridge.sitl.autopilot import Autopilot, MissionItem
from uavbridge.sitl.clock import SimClock
from uavbridge.sitl.fence import CIRC_EX, POLY_IN, fence_from_items
from uavbridge.sitl.geo import Geo
from uavbridge.sitl.inbound import Inbound
from uavbridge.sitl.mission_proto import T_FENCE, MissionProtocol
from uavbridge.sitl.modes import Mode, Profile
from uavbridge.sitl.options import SitlOptions
from uavbridge.sitl.params import ParamTable
from uavbridge.sitl.response import EnvStepResponse
from uavbridge.sitl.signing import Verifier, now_timestamp
from uavbridge.sitl.transport import UdpEndpoint, split_frames
from uavbridge.sitl.world import World

M = mav
RADIO_STATUS = 109
MAV_COMP_ID_ADSB = 156
PEER_TTL_S = 30.0


class OptionError(UserError):
    pass


def _check_options(o: SitlOptions) -> None:
    if o.n < 1:
        raise OptionError(f"--n must be ≥ 1, got {o.n}")
    if not (o.speedup > 0 and math.isfinite(o.speedup)):
        raise OptionError(f"--speedup must be > 0, got {o.speedup}")
    if o.profile not in ("ardupilot", "px4"):
        raise OptionError(f"--profile must be ardupilot or px4, got {o.profile!r}")
    if o.guided_response not in ("env", "direct"):
        raise OptionError(f"--guided-response must be env or direct, got {o.guided_response!r}")
    if o.start not in ("ground", "air"):
        raise OptionError(f"--start must be ground or air, got {o.start!r}")
    if o.seed is not None and o.seed < 0:
        raise OptionError(f"--seed must be ≥ 0, got {o.seed}")
    for name, base, span in (("--gcs-port", o.gcs_port, 1), ("--api-port-base", o.api_port_base, o.n),
                             ("--port-base", o.local_port_base, o.n), ("--tracker-port", o.tracker_port, 1)):
        if base and not 1 <= base <= 65536 - span:
            raise OptionError(f"{name} {base}: ports {base}…{base + span - 1} must lie in 1…65535")
    if o.n > 253:
        raise OptionError(f"--n {o.n}: MAVLink system ids end at 255; at most 253 vehicles "
                          f"(+ the target tracker, + a GCS at 255)")
    if o.tracker_sysid is None:
        o.tracker_sysid = 200 if o.n < 200 else o.n + 1
    if not 1 <= o.tracker_sysid <= 254 or o.tracker_sysid <= o.n:
        raise OptionError(f"--tracker-sysid {o.tracker_sysid} collides with vehicle sysids 1…{o.n}")


FREEZE_S = 30.0  # a scenario reset holds the world still at most this long (wall s)
LOCKSTEP_TIMEOUT_S = 5.0  # a lockstep hold without a new grant ends after this (wall s)


class Sitl(Inbound):
    def __init__(self, opt: SitlOptions) -> None:
        _check_options(opt)
        self.opt = opt
        self.mission = mission = load_mission(opt.mission)
        seed = mission.seed if opt.seed is None else opt.seed
        n = self.n = opt.n
        w = mission.world
        self.mpu = w.metres_per_unit
        self.geo = Geo(w.origin.lat, w.origin.lon, w.origin.alt, self.mpu)
        self.seed = seed
        self.world = World(mission, n, seed)
        self.episode: tuple[int, int, int] | None = None  # (i, of, seed) after a scenario reset
        self.frozen_until: float | None = None  # wall time; the world holds still until then
        self.hold_tick: int | None = None  # lockstep: sim time stands at this tick (MAV_CMD_USER_2)
        self._hold_wall: float | None = None  # wall time the current hold began
        self._snap_tick = -1
        self.lim = pack_limits(mission.uav, self.mpu)
        self.profile = Profile(opt.profile)
        self.clock = SimClock(opt.tick_hz, opt.speedup)
        self.dt = self.clock.dt
        self.states = self.world.uav0.copy()
        self.setpoints = np.zeros((n, 3))
        self.flying = np.zeros(n, dtype=np.bool_)
        self.response = (EnvStepResponse(n, self.lim, w.dt, self.dt) if opt.guided_response == "env"
                         else None)
        self.counters: Counter = Counter()
        vmin, vmax = mission.uav.min_speed * self.mpu, mission.uav.max_speed * self.mpu
        cruise = 0.5 * (vmin + vmax)
        turn_r = cruise / math.radians(mission.uav.max_turn_rate_deg)
        loiter_r = max(2.0 * turn_r, 40.0)
        wp_r = max(1.5 * turn_r, 20.0)
        fence_items = self._default_fence()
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
        key = opt.signing_key
        self.codecs = []
        for i in range(n + 1):  # the last one is the tracker
            sysid, comp = (i + 1, 1) if i < n else (opt.tracker_sysid, MAV_COMP_ID_ADSB)
            c = mav.MAVLink(None, srcSystem=sysid, srcComponent=comp)
            if key:
                c.signing.secret_key = key
                c.signing.sign_outgoing = True
                c.signing.timestamp = now_timestamp()
            self.codecs.append(c)
        self.decoder = mav.MAVLink(None)  # stateless decode of validated frames
        self.verifier = Verifier(key) if key else None
        self.sched = tm.Scheduler(n, opt.tick_hz, tm.default_rates(opt.position_rate_hz))
        self.D = np.zeros((n, tm.D_DIM))
        self._dtick = -1
        self._fast = None if key else {tm.GLOBAL_POSITION_INT: FastFrame(M.MAVLink_global_position_int_message),
                                       tm.ATTITUDE: FastFrame(M.MAVLink_attitude_message)}
        self.pending_oneshot: list[tuple[int, int, tuple]] = []
        self.param_queue: deque = deque()
        self.inbox: list[tuple[int, bytes, tuple]] = []
        self.endpoints: list[UdpEndpoint] = []
        self.tracker: UdpEndpoint | None = None
        self._last_hb_state = [(ap.mode, ap.armed) for ap in self.aps]
        self._next_target_t = w.dt
        self._target_every = self.sched.ticks(opt.target_rate_hz)
        self._wall_1hz = 0.0
        self._errors_reported: set[str] = set()
        self.unix0 = time.time()
        self.started = threading.Event()
        self._handlers = self._build_handlers()
        self.msgs = Messages(self)
        # Compile (or load from numba's cache) the kernels now, not on the first tick a
        # client is already waiting on.
        step_batch(self.states[:0], self.setpoints[:0], self.lim, self.dt)
        if self.response is not None:
            self.response.before(self.states[:0], self.setpoints[:0])
            self.response.after(self.states[:0])
        self.msgs._d()
        self._log = None

    @staticmethod
    def _spawn_air(ap: Autopilot, s: np.ndarray) -> None:
        """Armed and loitering at ``s`` (the spawn state), home below it."""
        ap.armed = ap.flying = True
        ap.set_home(float(s[S_X]), float(s[S_Y]), 0.0)
        ap.set_mode(Mode.LOITER, s)

    # -- scenario control (SITL only: MAV_CMD_USER_1, docs/sitl.md) ----------------------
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
        fence = self._default_fence()
        for i, ap in enumerate(self.aps):
            s = self.states[i]
            ap.items[T_FENCE] = list(fence)
            ap.fence = fence_from_items(fence, lambda it: self.geo.from_latlon_e7(it.x, it.y),
                                        self.mpu)[0]
            ap.speed_override = None
            # a fresh vehicle, as an episode starts in the env: full battery, no failsafe
            # latched (else a long `fly --episodes N` runs the battery low mid-episode: RTL)
            ap.consumed_mah = 0.0
            ap.batt_fs = ap.fence_fs = ap.gcs_fs = False
            self._spawn_air(ap, s)
            ap.say(mav.MAV_SEVERITY_INFO, f"Scenario: episode {episode} of {of}, seed {seed}")
            self.flying[i] = True
        self.prev_alt[:] = self.states[:, S_ALT]
        if self.response is not None:
            self.response.reset()
        if self._held_now():  # a new episode ends any lockstep of the last one
            self._release()
        self.hold_tick = None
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
    def lockstep_grant(self, until_ms: int) -> int:
        """Run until vehicle time ``until_ms`` (0 or the past: hold at the current tick), then
        hold sim time — telemetry, physics, targets — until the next grant; → the hold time
        (ms). Inbound traffic is served while held (ACKs, modes, setpoints)."""
        tick = max(self.clock.tick, int(round(until_ms * 1e-3 / self.dt))) if until_ms else self.clock.tick
        if self.hold_tick is not None and tick > self.hold_tick and self._held_now():
            self._release()
        self.hold_tick = tick
        return int(round(tick * self.dt * 1000))

    def lockstep_off(self, why: str) -> None:
        if self.hold_tick is not None and self._held_now():
            self._release()
        self.hold_tick = None
        self.counters[f"lockstep_off_{why}"] += 1

    def _held_now(self) -> bool:
        return self.hold_tick is not None and self.clock.tick >= self.hold_tick

    def _release(self) -> None:
        """Leave a hold: re-anchor the pacing at the current tick (no sprint to catch up)."""
        c = self.clock
        c.t0 = time.monotonic() - c.tick * c.dt / c.speedup
        self._hold_wall = None

    def _held(self, wall: float) -> bool:
        """Lockstep: is sim time standing at the granted tick? Sends the snapshot (every
        vehicle's position and attitude and every target, all of this tick) on arrival."""
        if not self._held_now():
            return False
        if self._hold_wall is None:
            self._hold_wall = wall
        if self._snap_tick != self.clock.tick:
            self._snap_tick = self.clock.tick
            self._snapshot()
        if wall - self._hold_wall > LOCKSTEP_TIMEOUT_S:
            for ap in self.aps:
                ap.say(mav.MAV_SEVERITY_WARNING, "Lockstep: no grant, free-running")
            self._announce()
            self.lockstep_off("timeout")
            return False
        return True

    def _snapshot(self) -> None:
        fast = self._fast
        for i in range(self.n):
            for msgid in (tm.GLOBAL_POSITION_INT, tm.ATTITUDE):
                if fast is not None:
                    self.endpoints[i].broadcast(self.msgs.fast_frame(fast[msgid], msgid, i))
                else:
                    self.broadcast(i, self.msgs.build(msgid, i))
        self.msgs.send_targets(self.clock.tick)

    # -- world → fence ------------------------------------------------------------------
    def _default_fence(self) -> list[MissionItem]:
        """World bounds as an inclusion polygon, obstacles as exclusion circles."""
        b = self.mission.world.bounds
        items = []
        corners = [(b.x.min, b.y.min), (b.x.max, b.y.min), (b.x.max, b.y.max), (b.x.min, b.y.max)]
        for x, y in corners:
            lat, lon = self.geo.to_latlon(x, y)
            items.append(MissionItem(len(items), M.MAV_FRAME_GLOBAL, POLY_IN, 0, 1, 4, 0, 0, 0,
                                     int(round(lat * 1e7)), int(round(lon * 1e7)), 0.0, T_FENCE))
        for x, y, r in self.world.obstacles():
            lat, lon = self.geo.to_latlon(x, y)
            items.append(MissionItem(len(items), M.MAV_FRAME_GLOBAL, CIRC_EX, 0, 1, r * self.mpu, 0, 0, 0,
                                     int(round(lat * 1e7)), int(round(lon * 1e7)), 0.0, T_FENCE))
        return items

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

    def close(self) -> None:
        for ep in self.endpoints + ([self.tracker] if self.tracker else []):
            ep.close()
        self.endpoints, self.tracker = [], None
        if getattr(self, "sel", None) is not None:
            self.sel.close()
            self.sel = None
        if self._log is not None:
            self._log.close()
            self._log = None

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
            if self._held_now():  # lockstep: time stands; serve inbound until the next grant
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
        held = self._held_now()
        if self.inbox:
            inbox, self.inbox = self.inbox, []
            for idx, data, addr in inbox:
                self._ingest(idx, data, addr, wall)
        if held and not self._held_now():
            # released by a grant: whatever the client sent before it (the setpoints of this
            # decision, to other vehicles' sockets) is in the socket buffers by now
            for key, _ in self.sel.select(0):
                self._recv(key.data)
            inbox, self.inbox = self.inbox, []
            for idx, data, addr in inbox:
                self._ingest(idx, data, addr, wall)
        if self._held(wall):
            self._announce()
            for i in range(self.n):
                self.missions[i].tick(wall)
            if self.param_queue:
                self._send_params()
            return
        st, sp, t = self.states, self.setpoints, self.clock.sim_time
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
            psi, v, alt = ap.guidance(s, t, self.geo)
            sp[i, 0], sp[i, 1], sp[i, 2] = psi, v, alt
        self.prev_alt[:] = st[:, S_ALT]
        grounded = ~self.flying
        rs = self.response
        if rs is not None and not frozen:
            for i, ap in enumerate(self.aps):
                rs.mask[i] = self.flying[i] and ap.client_velocity
            rs.before(st, sp)
        if frozen:
            pass
        elif grounded.any():
            keep = st[grounded].copy()
            step_batch(st, sp, self.lim, self.dt)
            st[grounded] = keep
        else:
            step_batch(st, sp, self.lim, self.dt)
        if rs is not None and not frozen:
            rs.after(st)
        self.clock.tick += 1
        tick = self.clock.tick
        if not frozen and self.clock.sim_time >= self._next_target_t - 1e-9:
            self.world.move_targets()
            self._next_target_t += self.mission.world.dt
        # 10 Hz slow checks, staggered by vehicle index
        phase = tick % 5
        for i in range(phase, self.n, 5):
            self.aps[i].slow_update(st[i], 5 * self.dt, wall)
            self.missions[i].tick(wall)
        self._announce()
        self._telemetry(tick)
        if self.param_queue:
            self._send_params()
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
                self._dispatch(idx, msg, addr, wall)
            except Exception as e:  # a bug must not take N vehicles down; loud and counted
                cnt["handler_error"] += 1
                name = msg.get_type()
                if name not in self._errors_reported:
                    self._errors_reported.add(name)
                    print(f"sitl: vehicle {idx + 1}: error handling {name}: {e!r}", file=sys.stderr)
                    traceback.print_exc()

    # -- outbound ----------------------------------------------------------------------------
    def reply(self, i: int, msg, addr) -> None:
        self.endpoints[i].send(pack(self.codecs[i], msg), addr)

    def broadcast(self, i: int, msg) -> None:
        self.endpoints[i].broadcast(pack(self.codecs[i], msg))

    def _announce(self) -> None:
        """STATUSTEXT for events; extra HEARTBEAT on mode/arm changes; mission progress; home."""
        for i, ap in enumerate(self.aps):
            if ap.events:
                for sev, text in ap.events:
                    self.broadcast(i, M.MAVLink_statustext_message(sev, text.encode(), 0, 0))
                ap.events.clear()
            state = (ap.mode, ap.armed)
            if state != self._last_hb_state[i]:
                self._last_hb_state[i] = state
                self.broadcast(i, self.msgs.build(tm.HEARTBEAT, i))
            if ap.mission_changed:
                ap.mission_changed = False
                if ap.reached >= 0:
                    self.broadcast(i, M.MAVLink_mission_item_reached_message(ap.reached))
                    ap.reached = -1
                self._send_mission_current(i)
            if ap.home_changed:
                ap.home_changed = False
                self.broadcast(i, self.msgs.build(tm.HOME_POSITION, i))

    def _send_mission_current(self, i: int) -> None:
        self.broadcast(i, self.msgs.build(tm.MISSION_CURRENT, i))

    def _telemetry(self, tick: int) -> None:
        ii, kk = self.sched.pop_due(tick)
        streams, fast = tm.STREAMS, self._fast
        for i, k in zip(ii.tolist(), kk.tolist()):
            msgid = streams[k]
            if msgid == tm.HOME_POSITION and not self.aps[i].home_set:
                continue
            if fast is not None and msgid in fast:
                self.endpoints[i].broadcast(self.msgs.fast_frame(fast[msgid], msgid, i))
                continue
            self.broadcast(i, self.msgs.build(msgid, i))
        if self.pending_oneshot:
            jobs, self.pending_oneshot = self.pending_oneshot, []
            for i, msgid, addr in jobs:
                self.reply(i, self.msgs.build(msgid, i), addr)
