"""``sitl --live [PORT]``: every vehicle's and target's position, live, as ``foxglove.
LocationFix`` on ``/vehicle/<sysid>/fix`` and ``/target/<j>/fix`` (the flight log's topics),
at 10 Hz of sim time, over the Foxglove WebSocket protocol (``uavbridge/live.py``). The
SITL's own truth, so it can be watched with or without a bridge flying."""

from __future__ import annotations

from uavbridge.live import LiveServer
from uavbridge.sim.vehicle import S_ALT, S_X, S_Y


class LiveState:
    def __init__(self, server: LiveServer, sitl) -> None:
        import foxglove.channels as fc
        import foxglove.messages as fm
        self.server, self.sitl, self._fm = server, sitl, fm
        self._make = lambda topic, ctx: fc.LocationFixChannel(topic, context=ctx)
        self.every = max(1, int(round(sitl.opt.tick_hz / 10)))
        # advertised up front (LiveServer.json_channel says why)
        for topic in self.topics():
            server.channel(topic, self._make)

    def topics(self) -> list[str]:
        return ([f"/vehicle/{ap.sysid}/fix" for ap in self.sitl.aps]
                + [f"/target/{j}/fix" for j in range(len(self.sitl.world.tgt))])

    def _fix(self, topic: str, lat: float, lon: float, alt: float, t_ns: int) -> None:
        fm = self._fm
        msg = fm.LocationFix(timestamp=fm.Timestamp(t_ns // 10**9, t_ns % 10**9), frame_id=topic,
                             latitude=float(lat), longitude=float(lon), altitude=float(alt))
        self.server.channel(topic, self._make).log(msg, log_time=t_ns)

    def tick(self, tick: int) -> None:
        if tick % self.every:
            return
        s, g = self.sitl, self.sitl.geo
        t_ns = int(round(s.clock.sim_time * 1e9))
        for i, ap in enumerate(s.aps):
            lat, lon = g.to_latlon(s.states[i, S_X], s.states[i, S_Y])
            self._fix(f"/vehicle/{ap.sysid}/fix", lat, lon, g.alt0 + s.states[i, S_ALT], t_ns)
        for j, r in enumerate(s.world.tgt):
            lat, lon = g.to_latlon(r[S_X], r[S_Y])
            self._fix(f"/target/{j}/fix", lat, lon, g.alt0, t_ns)

    def close(self) -> None:
        self.server.close()
