"""A minimal GCS on pymavlink's codec for the SITL tests (own name: no clash with other
conftest modules when the whole suite runs)."""

from __future__ import annotations

import contextlib
import socket
import threading
import time

from pymavlink.dialects.v20 import ardupilotmega as mav

from uavbridge.sitl.options import SitlOptions
from uavbridge.sitl.server import Sitl
from uavbridge.sitl.thread import free_udp_port


class Gcs:
    """A minimal GCS on the pymavlink codec: one UDP socket, bounded waits."""

    def __init__(self, sysid: int = 255, key: bytes | None = None) -> None:
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4 << 20)  # fast runs burst
        self.sock.bind(("127.0.0.1", 0))
        self.sock.settimeout(0.05)
        self.port = self.sock.getsockname()[1]
        self.mav = mav.MAVLink(None, srcSystem=sysid, srcComponent=190)
        self.rx = mav.MAVLink(None)
        self.rx.robust_parsing = True
        if key:
            self.mav.signing.secret_key = key
            self.mav.signing.sign_outgoing = True
            from uavbridge.mavlink.signing import now_timestamp
            self.mav.signing.timestamp = now_timestamp()
        self.sitl: Sitl | None = None
        self._from: set | None = None  # the SITL's socket addresses, once it is set
        self.raw: list[bytes] = []

    def send(self, i: int, msg) -> bytes:
        buf = msg.pack(self.mav)
        self.sock.sendto(buf, self.sitl.endpoints[i].addr)
        return buf

    def send_all(self, msg) -> bytes:
        """One datagram to every vehicle's socket, as QGC and MAVProxy (udpin) send."""
        buf = msg.pack(self.mav)
        for ep in self.sitl.endpoints:
            self.sock.sendto(buf, ep.addr)
        return buf

    def send_raw(self, i: int, buf: bytes) -> None:
        self.sock.sendto(buf, self.sitl.endpoints[i].addr)

    def recv(self):
        try:
            data, addr = self.sock.recvfrom(65535)
        except (socket.timeout, BlockingIOError):
            return []
        if self.sitl is not None and addr not in self._sources():
            return []  # not this test's SITL: a vehicle with the same sysid elsewhere
        self.raw.append(data) if len(self.raw) < 200 else None
        return [m for m in (self.rx.parse_buffer(data) or []) if m.get_type() != "BAD_DATA"]

    def wait(self, mtype: str, sysid: int | None = None, cond=None, timeout: float = 5.0):
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            for m in self.recv():
                if m.get_type() == mtype and (sysid is None or m.get_srcSystem() == sysid) \
                        and (cond is None or cond(m)):
                    return m
        raise TimeoutError(f"no {mtype} from sysid {sysid} within {timeout}s")

    def collect(self, seconds: float):
        end, out = time.monotonic() + seconds, []
        while time.monotonic() < end:
            out += self.recv()
        return out

    def command(self, i: int, cmd: int, *params, timeout: float = 5.0, use_int: bool = False,
                frame: int = mav.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT):
        p = list(params) + [0.0] * (7 - len(params))
        if use_int:
            msg = mav.MAVLink_command_int_message(i + 1, 1, frame, cmd, 0, 0, p[0], p[1], p[2], p[3],
                                                  int(p[4]), int(p[5]), p[6])
        else:
            msg = mav.MAVLink_command_long_message(i + 1, 1, cmd, 0, *p)
        self.send(i, msg)
        return self.wait("COMMAND_ACK", i + 1, lambda m: m.command == cmd, timeout).result

    def set_param(self, i: int, name: str, value: float, ptype=mav.MAV_PARAM_TYPE_REAL32):
        self.send(i, mav.MAVLink_param_set_message(i + 1, 1, name.encode(), value, ptype))
        return self.wait("PARAM_VALUE", i + 1, lambda m: m.param_id == name)

    def _sources(self) -> set:
        if self._from is None:
            self._from = {ep.addr for ep in self.sitl.endpoints} | {self.sitl.tracker.addr}
        return self._from

    def close(self) -> None:
        self.sock.close()


def arm_and_takeoff(gcs: Gcs, i: int = 0, alt: float = 30.0) -> None:
    assert gcs.command(i, mav.MAV_CMD_COMPONENT_ARM_DISARM, 1) == mav.MAV_RESULT_ACCEPTED
    assert gcs.command(i, mav.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, alt) == mav.MAV_RESULT_ACCEPTED
    gcs.wait("GLOBAL_POSITION_INT", i + 1, lambda m: m.relative_alt > (alt - 1) * 1000, timeout=20)


@contextlib.contextmanager
def running_sitl(**kw):
    """A SITL in a thread streaming to a free GCS port, for a real client listening there;
    yields (sitl, port) and stops it on exit."""
    port = free_udp_port()
    # calm air unless asked: the realistic defaults draw wind and gusts per episode
    sitl = Sitl(SitlOptions(**{"gcs_port": port, "api_port_base": 0, "local_port_base": 0,
                               "tracker_port": 0, "wind": 0.0, "gusts": 0.0, **kw}))
    sitl.open()
    stop = threading.Event()
    th = threading.Thread(target=sitl.run, args=(stop,), daemon=True)
    th.start()
    try:
        yield sitl, port
    finally:
        stop.set()
        th.join(5)
        sitl.close()
        assert not th.is_alive()


REL = mav.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT


def mission_item(seq, cmd, lat=0.0, lon=0.0, alt=0.0, p1=0.0, frame=REL, mtype=0, sysid=1):
    return mav.MAVLink_mission_item_int_message(sysid, 1, seq, frame, cmd, 0, 1, p1, 0, 0, 0,
                                                int(lat * 1e7), int(lon * 1e7), alt, mtype)


def upload(gcs: Gcs, items, mtype: int = 0, i: int = 0) -> int:
    """Upload ``items`` to vehicle ``i``; the MISSION_ACK type."""
    gcs.send(i, mav.MAVLink_mission_count_message(i + 1, 1, len(items), mtype))
    while True:
        m = gcs.wait("MISSION_REQUEST_INT", i + 1, None, 5) if items else None
        if m is None:
            break
        gcs.send(i, items[m.seq])
        if m.seq == len(items) - 1:
            break
    return gcs.wait("MISSION_ACK", i + 1, lambda m: m.mission_type == mtype).type
