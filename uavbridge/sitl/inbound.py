"""The SITL's inbound side: one handler per MAVLink message it answers.

Handlers see a :class:`~uavbridge.sitl.context.HandlerContext`, not the server; commands
(COMMAND_LONG / COMMAND_INT) go on to :mod:`uavbridge.sitl.commands`.
"""

from __future__ import annotations

import math

from pymavlink.dialects.v20 import ardupilotmega as mav

from uavbridge.sim.vehicle import S_ALT, S_PSI, S_X, S_Y
from uavbridge.sitl import commands, telemetry as tm
from uavbridge.sitl.autopilot import Setpoint
from uavbridge.sitl.context import HandlerContext
from uavbridge.mavlink.geo import body_to_ned
from uavbridge.mavlink.modes import Mode

M = mav
PARAMS_PER_TICK = 8
# MAVFTP opcodes and NAK error codes (mavlink.io "File Transfer Protocol"; not in the XML)
FTP_TERMINATE_SESSION, FTP_RESET_SESSIONS, FTP_ACK, FTP_NAK = 1, 2, 128, 129
FTP_PATH_OPS = {3, 4, 6, 8, 9, 10, 11, 12, 13, 14}  # list, open, create, remove, mkdir, rmdir, truncate, …
FTP_SESSION_OPS = {5, 7, 15}                        # read, write, burst read
FTP_ERR_INVALID_SESSION, FTP_ERR_UNKNOWN_COMMAND, FTP_ERR_FILE_NOT_FOUND = 4, 7, 10


class Inbound:
    """Message handlers; ``dispatch`` routes a decoded frame to one of them."""

    def __init__(self, ctx: HandlerContext) -> None:
        self.ctx = ctx
        self._handlers = self._build_handlers()

    def dispatch(self, i: int, msg, addr, wall: float) -> None:
        # QGC and MAVProxy (udpin) send every datagram to every vehicle that streams to
        # them: a vehicle takes only what is addressed to it (target 0: to all), so a
        # command is handled, and answered, exactly once.
        ts = getattr(msg, "target_system", None)
        tc = getattr(msg, "target_component", None)
        if (ts is not None and ts not in (0, i + 1)) or \
                (tc is not None and tc not in (0, 1) and msg.id != M.MAVLINK_MSG_ID_COMMAND_ACK):
            self.ctx.counters["rx_not_for_us"] += 1
            return
        h = self._handlers.get(msg.id)
        if h is None:
            self.ctx.counters["rx_ignored"] += 1
            return
        h(i, msg, addr, wall)

    def _build_handlers(self):
        mp = self.ctx.missions
        return {
            M.MAVLINK_MSG_ID_HEARTBEAT: self._on_heartbeat,
            M.MAVLINK_MSG_ID_COMMAND_LONG: lambda i, m, a, w: self._on_command(i, m, a, False),
            M.MAVLINK_MSG_ID_COMMAND_INT: lambda i, m, a, w: self._on_command(i, m, a, True),
            M.MAVLINK_MSG_ID_SET_MODE: self._on_set_mode,
            M.MAVLINK_MSG_ID_PARAM_REQUEST_LIST: lambda i, m, a, w: self.ctx.param_queue.append([i, 0, a]),
            M.MAVLINK_MSG_ID_PARAM_REQUEST_READ: self._on_param_read,
            M.MAVLINK_MSG_ID_PARAM_SET: self._on_param_set,
            M.MAVLINK_MSG_ID_MISSION_COUNT: lambda i, m, a, w: mp[i].on_count(m, a, w),
            M.MAVLINK_MSG_ID_MISSION_ITEM_INT: lambda i, m, a, w: mp[i].on_item(m, a, w, True),
            M.MAVLINK_MSG_ID_MISSION_ITEM: lambda i, m, a, w: mp[i].on_item(m, a, w, False),
            M.MAVLINK_MSG_ID_MISSION_REQUEST_LIST: lambda i, m, a, w: mp[i].on_request_list(m, a),
            M.MAVLINK_MSG_ID_MISSION_REQUEST_INT: lambda i, m, a, w: mp[i].on_request(m, a, True),
            M.MAVLINK_MSG_ID_MISSION_REQUEST: lambda i, m, a, w: mp[i].on_request(m, a, False),
            M.MAVLINK_MSG_ID_MISSION_CLEAR_ALL: lambda i, m, a, w: mp[i].on_clear_all(m, a),
            M.MAVLINK_MSG_ID_MISSION_SET_CURRENT: self._on_set_current,
            M.MAVLINK_MSG_ID_MISSION_ACK: lambda i, m, a, w: None,
            M.MAVLINK_MSG_ID_REQUEST_DATA_STREAM: self._on_data_stream,
            M.MAVLINK_MSG_ID_SET_POSITION_TARGET_LOCAL_NED: self._on_target_local,
            M.MAVLINK_MSG_ID_SET_POSITION_TARGET_GLOBAL_INT: self._on_target_global,
            M.MAVLINK_MSG_ID_FILE_TRANSFER_PROTOCOL: self._on_ftp,
            M.MAVLINK_MSG_ID_TIMESYNC: self._on_timesync,
        }

    def _on_heartbeat(self, i, m, addr, wall) -> None:
        """A GCS heartbeat counts for every vehicle that talks to that GCS address (not
        every GCS sends its heartbeat to each vehicle)."""
        if m.type != M.MAV_TYPE_GCS:
            return
        self.ctx.aps[i].gcs_last_wall = wall
        for ep, ap in zip(self.ctx.endpoints, self.ctx.aps):
            if addr in ep.peers or addr in ep.dests:
                ap.gcs_last_wall = wall

    def _on_command(self, i, m, addr, is_int: bool) -> None:
        c = commands.Cmd(m, is_int, self.ctx)
        result = commands.handle(self.ctx, i, c, addr)
        if result != commands.ACCEPTED and result != commands.UNSUPPORTED:
            self.ctx.counters["cmd_refused"] += 1
        self.ctx.reply(i, M.MAVLink_command_ack_message(m.command, result, 0, c.result_param2,
                                                    m.get_srcSystem(), m.get_srcComponent()), addr)

    def _on_set_mode(self, i, m, addr, wall) -> None:
        ok = m.base_mode & M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
        result = commands.request_mode(self.ctx, i, self.ctx.profile.decode(m.custom_mode)) if ok else commands.DENIED
        self.ctx.reply(i, M.MAVLink_command_ack_message(M.MAVLINK_MSG_ID_SET_MODE, result, 0, 0,
                                                    m.get_srcSystem(), m.get_srcComponent()), addr)

    def _on_param_read(self, i, m, addr, wall) -> None:
        pt = self.ctx.aps[i].params
        if m.param_index >= 0:
            if m.param_index >= len(pt):
                self.ctx.counters["param_unknown"] += 1
                return
            k = m.param_index
        else:
            p = pt.lookup(m.param_id)
            if p is None:
                self.ctx.counters["param_unknown"] += 1
                return
            k = pt.index[p.name]
        self.ctx.reply(i, self._param_msg(i, k), addr)

    def _on_param_set(self, i, m, addr, wall) -> None:
        pt = self.ctx.aps[i].params
        p = pt.set(m.param_id, m.param_value, m.param_type)
        if p is None:
            self.ctx.counters["param_unknown"] += 1
            return
        self.ctx.control.param_changed(i, p.name, p.value)
        self.ctx.broadcast(i, self._param_msg(i, pt.index[p.name]))

    def _param_msg(self, i: int, k: int):
        pt = self.ctx.aps[i].params
        p = pt.params[k]
        return M.MAVLink_param_value_message(p.name.encode(), pt.encode(p), p.type, len(pt), k)

    def send_params(self) -> None:
        """Answer PARAM_REQUEST_LIST a few per tick so a GCS socket is not flooded."""
        budget = PARAMS_PER_TICK * 4
        while self.ctx.param_queue and budget > 0:
            job = self.ctx.param_queue[0]
            i, k, addr = job
            pt = self.ctx.aps[i].params
            for _ in range(PARAMS_PER_TICK):
                if k >= len(pt):
                    break
                self.ctx.reply(i, self._param_msg(i, k), addr)
                k += 1
                budget -= 1
            job[1] = k
            if k >= len(pt):
                self.ctx.param_queue.popleft()
            else:
                self.ctx.param_queue.rotate(-1)

    def _on_set_current(self, i, m, addr, wall) -> None:
        if self.ctx.missions[i].set_current(m.seq):
            self.ctx.broadcast(i, self.ctx.build(tm.MISSION_CURRENT, i))
        else:
            self.ctx.aps[i].say(M.MAV_SEVERITY_WARNING, f"Mission: no item {m.seq}")

    def _on_data_stream(self, i, m, addr, wall) -> None:
        ids = tm.DATA_STREAMS.get(m.req_stream_id)
        if ids is None:
            return
        us = 1e6 / m.req_message_rate if (m.start_stop and m.req_message_rate > 0) else -1
        for msgid in ids:
            self.ctx.sched.set_interval_us(i, msgid, us, self.ctx.clock.tick)

    # -- streamed setpoints ------------------------------------------------------------------
    def _setpoint(self, i: int, sp: Setpoint, wall: float) -> None:
        ap = self.ctx.aps[i]
        ap.sp_wall = (ap.sp_wall + [wall])[-2:]
        if ap.mode is Mode.GUIDED and not self.ctx.profile.is_px4:
            ap.heading_hold = None
        ap.sp = sp

    def _on_target_local(self, i, m, addr, wall) -> None:
        mask, f = m.type_mask, m.coordinate_frame
        if f == M.MAV_FRAME_LOCAL_OFFSET_NED and not self.ctx.profile.is_px4 and not mask & 0b100:
            return self._change_alt(i, -m.z)
        if f not in (M.MAV_FRAME_LOCAL_NED, M.MAV_FRAME_LOCAL_OFFSET_NED, M.MAV_FRAME_BODY_NED,
                     M.MAV_FRAME_BODY_OFFSET_NED, M.MAV_FRAME_BODY_FRD):
            self.ctx.counters["setpoint_bad_frame"] += 1
            return
        s = self.ctx.states[i]
        vel = pos = None
        if not mask & 0b111000:
            vn, ve = m.vx, m.vy
            if f in (M.MAV_FRAME_BODY_NED, M.MAV_FRAME_BODY_OFFSET_NED, M.MAV_FRAME_BODY_FRD):
                vn, ve = body_to_ned(s[S_PSI], m.vx, m.vy)
            vel = (vn, ve, m.vz if not mask & 0b100000 else 0.0)
        if not mask & 0b011:
            if f == M.MAV_FRAME_LOCAL_NED:
                x, y = m.y / self.ctx.geo.mpu, m.x / self.ctx.geo.mpu
            else:
                x, y = s[S_X] + m.y / self.ctx.geo.mpu, s[S_Y] + m.x / self.ctx.geo.mpu
            alt = None if mask & 0b100 else (-m.z if f == M.MAV_FRAME_LOCAL_NED else s[S_ALT] - m.z)
            pos = (float(x), float(y), alt)
        if vel is None and pos is None:
            self.ctx.counters["setpoint_ignored"] += 1
            return
        self._setpoint(i, Setpoint(vel=vel, pos=pos), wall)

    def _change_alt(self, i: int, dz: float) -> None:
        """ArduPlane reads a LOCAL_OFFSET_NED target (QGC's change altitude) in GUIDED as a
        one-shot altitude change, not a setpoint stream: no setpoint timeout follows."""
        ap = self.ctx.aps[i]
        if ap.mode is not Mode.GUIDED or not math.isfinite(dz):
            self.ctx.counters["setpoint_ignored"] += 1
            return
        ap.alt_target += dz
        ap.say(M.MAV_SEVERITY_INFO, f"Change alt to {ap.alt_target:.1f}")

    def _on_target_global(self, i, m, addr, wall) -> None:
        mask, f = m.type_mask, m.coordinate_frame
        vel = pos = None
        if not mask & 0b111000:
            vel = (m.vx, m.vy, m.vz if not mask & 0b100000 else 0.0)
        if not mask & 0b011:
            x, y = self.ctx.geo.from_latlon_e7(m.lat_int, m.lon_int)
            amsl = f in (M.MAV_FRAME_GLOBAL, M.MAV_FRAME_GLOBAL_INT)
            alt = None if mask & 0b100 else (m.alt - self.ctx.geo.alt0 if amsl else m.alt)
            pos = (x, y, alt)
        if vel is None and pos is None:
            self.ctx.counters["setpoint_ignored"] += 1
            return
        self._setpoint(i, Setpoint(vel=vel, pos=pos), wall)

    def _on_ftp(self, i, m, addr, wall) -> None:
        """MAVFTP without a file system: every path is FileNotFound — the one refusal on
        which QGC (``@PARAM/param.pck``) and MAVProxy fall back to PARAM_* at once; reads
        and writes answer InvalidSession (no FTP session is ever open); resets are ACKed."""
        p = bytes(m.payload)
        seq, op = int.from_bytes(p[0:2], "little"), p[3]
        payload = bytearray(251)
        payload[0:2] = ((seq + 1) & 0xFFFF).to_bytes(2, "little")
        payload[2] = p[2]       # the FTP session id
        payload[5] = op         # req_opcode
        if op in (FTP_TERMINATE_SESSION, FTP_RESET_SESSIONS):
            payload[3] = FTP_ACK
        else:
            payload[3], payload[4] = FTP_NAK, 1
            payload[12] = (FTP_ERR_FILE_NOT_FOUND if op in FTP_PATH_OPS else
                           FTP_ERR_INVALID_SESSION if op in FTP_SESSION_OPS else FTP_ERR_UNKNOWN_COMMAND)
        self.ctx.reply(i, M.MAVLink_file_transfer_protocol_message(0, m.get_srcSystem(), m.get_srcComponent(),
                                                              list(payload)), addr)

    def _on_timesync(self, i, m, addr, wall) -> None:
        if m.tc1 == 0:
            now_ns = int(self.ctx.clock.sim_time * 1e9)
            self.ctx.reply(i, M.MAVLink_timesync_message(now_ns, m.ts1), addr)
