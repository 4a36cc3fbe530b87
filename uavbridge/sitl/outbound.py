"""What the vehicles send: replies, broadcasts, announcements of state changes, the due
telemetry streams of a tick, one-shot answers, and the lockstep snapshot."""

from __future__ import annotations

from pymavlink.dialects.v20 import ardupilotmega as mav

from uavbridge.mavlink.codec import pack
from uavbridge.sitl import telemetry as tm
from uavbridge.sitl.autopilot import Autopilot
from uavbridge.sitl.faults import FaultLog
from uavbridge.sitl.messages import Messages
from uavbridge.sitl.transport import UdpEndpoint

M = mav


class Outbound:
    def __init__(self, endpoints: list[UdpEndpoint], codecs: list, msgs: Messages,
                 aps: list[Autopilot], sched: tm.Scheduler, fast: dict | None,
                 pending_oneshot: list, faults: FaultLog) -> None:
        self.endpoints, self.codecs, self.msgs, self.aps = endpoints, codecs, msgs, aps
        self.sched, self.fast, self.pending_oneshot = sched, fast, pending_oneshot
        self.faults = faults
        self._last_hb_state = [(ap.mode, ap.armed) for ap in aps]

    def reply(self, i: int, msg, addr) -> None:
        self.endpoints[i].send(pack(self.codecs[i], msg), addr)

    def broadcast(self, i: int, msg) -> None:
        self.endpoints[i].broadcast(pack(self.codecs[i], msg))

    def announce(self) -> None:
        """STATUSTEXT for events; extra HEARTBEAT on mode/arm changes; mission progress; home."""
        build = self.msgs.build
        for i, ap in enumerate(self.aps):
            if ap.events:
                for sev, text in ap.events:
                    self.broadcast(i, M.MAVLink_statustext_message(sev, text.encode(), 0, 0))
                ap.events.clear()
            state = (ap.mode, ap.armed)
            if state != self._last_hb_state[i]:
                self._last_hb_state[i] = state
                self.broadcast(i, build(tm.HEARTBEAT, i))
            if ap.mission_changed:
                ap.mission_changed = False
                if ap.reached >= 0:
                    self.broadcast(i, M.MAVLink_mission_item_reached_message(ap.reached))
                    ap.reached = -1
                self.broadcast(i, build(tm.MISSION_CURRENT, i))
            if ap.home_changed:
                ap.home_changed = False
                self.broadcast(i, build(tm.HOME_POSITION, i))

    def _stream(self, i: int, msgid: int) -> None:
        fast = self.fast
        if fast is not None and msgid in fast:
            self.endpoints[i].broadcast(self.msgs.fast_frame(fast[msgid], msgid, i))
        else:
            self.broadcast(i, self.msgs.build(msgid, i))

    def telemetry(self, tick: int) -> None:
        """The streams due at ``tick``, then the one-shot answers asked for since the last."""
        ii, kk = self.sched.pop_due(tick)
        streams = tm.STREAMS
        for i, k in zip(ii.tolist(), kk.tolist()):
            msgid = streams[k]
            if msgid == tm.HOME_POSITION and not self.aps[i].home_set:
                continue
            self._stream(i, msgid)
        if self.pending_oneshot:
            jobs = list(self.pending_oneshot)
            self.pending_oneshot.clear()  # the handlers append to this very list
            for i, msgid, addr in jobs:
                try:  # a requested answer that fails to build is a handler fault, not a crash
                    self.reply(i, self.msgs.build(msgid, i), addr)
                except Exception as e:
                    cls = M.mavlink_map.get(msgid)
                    self.faults.record(f"answering {cls.msgname if cls else msgid}", e)

    def snapshot(self, tick: int) -> None:
        """Lockstep: every vehicle's position and attitude and every target, all of ``tick``."""
        for i in range(len(self.aps)):
            for msgid in (tm.GLOBAL_POSITION_INT, tm.ATTITUDE):
                self._stream(i, msgid)
        self.msgs.send_targets(tick)
