"""``--log sitl.mcap``: vehicle and target states at 10 Hz of sim time, JSON in MCAP.

Log times are sim time (ns since start), so a log replays identically at any speedup.
"""

from __future__ import annotations

import json

from uavbridge.errors import UserError
from uavbridge.sim.vehicle import S_ALT, S_PSI, S_V, S_X, S_Y

_SCHEMA = {"type": "object", "properties": {
    "t": {"type": "number"}, "vehicles": {"type": "array"}, "targets": {"type": "array"}}}


class StateLog:
    def __init__(self, path: str, sitl) -> None:
        from mcap.writer import Writer

        try:
            self.f = open(path, "wb")
        except OSError as e:
            raise UserError(f"{path}: cannot write log: {e.strerror}") from None
        self.sitl = sitl
        self.w = Writer(self.f)
        self.w.start(profile="", library="uavbridge-sitl")
        sid = self.w.register_schema(name="uavbridge.sitl.State", encoding="jsonschema",
                                     data=json.dumps(_SCHEMA).encode())
        self.ch = self.w.register_channel(topic="/sitl/state", message_encoding="json", schema_id=sid)
        self.every = max(1, int(round(sitl.opt.tick_hz / 10)))

    def tick(self, tick: int) -> None:
        if tick % self.every:
            return
        s = self.sitl
        st = s.states
        veh = [{"sysid": ap.sysid, "x": st[i, S_X], "y": st[i, S_Y], "alt": st[i, S_ALT],
                "psi": st[i, S_PSI], "v": st[i, S_V], "mode": ap.mode.value, "armed": ap.armed,
                "crashed": ap.crashed}
               for i, ap in enumerate(s.aps)]
        tg = [[float(r[S_X]), float(r[S_Y])] for r in s.world.tgt]
        t_ns = int(round(s.clock.sim_time * 1e9))
        data = json.dumps({"t": s.clock.sim_time, "vehicles": veh, "targets": tg}).encode()
        self.w.add_message(self.ch, log_time=t_ns, data=data, publish_time=t_ns)

    def close(self) -> None:
        self.w.finish()
        self.f.close()
