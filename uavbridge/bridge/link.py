"""UDP links to N vehicles: sockets, a MAVLink 2 codec per socket, signing, counters.

``--connect`` forms (vehicle i = MAVLink system i+1):
  ``udpin:HOST:PORT+``   one socket per vehicle, listening on PORT+i (the SITL's API ports,
                         PX4's 14540+i scheme; the default ``udpin:127.0.0.1:14540+``)
  ``udpin:HOST:PORT``    one socket for all vehicles (a GCS port such as 14550)
  ``udpout:HOST:PORT+``  send to PORT+i (the vehicles' own ports); replies come back
  ``URL,URL,…``          one pymavlink-style ``udpin:``/``udpout:`` URL per vehicle
Replies go to the address a vehicle was last heard from (or the udpout address).
"""

from __future__ import annotations

import selectors
import socket
import time
from dataclasses import dataclass, field

from pymavlink.dialects.v20 import ardupilotmega as mav

from uavbridge.errors import UserError
from uavbridge.mavlink.signing import sign_outgoing

RADIO_STATUS = mav.MAVLINK_MSG_ID_RADIO_STATUS  # radios inject it unsigned


class LinkError(UserError):
    pass


@dataclass
class VehicleStats:
    rx_msgs: int = 0
    rx_bytes: int = 0
    tx_msgs: int = 0
    tx_bytes: int = 0
    rx_bad: int = 0
    acks_ok: int = 0
    acks_failed: int = 0
    first_wall: float | None = None
    last_wall: float | None = None
    max_gap_s: float = 0.0
    lost_events: int = 0

    def heard(self, now: float, nbytes: int) -> None:
        if self.last_wall is not None:
            self.max_gap_s = max(self.max_gap_s, now - self.last_wall)
        else:
            self.first_wall = now
        self.last_wall = now
        self.rx_msgs += 1
        self.rx_bytes += nbytes


@dataclass
class _Sock:
    sock: socket.socket
    parser: object
    remote: tuple | None = None         # fixed destination (udpout)
    vehicles: list[int] = field(default_factory=list)


def _hostport(s: str, url: str) -> tuple[str, int]:
    host, _, port = s.rpartition(":")
    try:
        return host or "127.0.0.1", int(port)
    except ValueError:
        raise LinkError(f"--connect {url!r}: expected HOST:PORT") from None


def parse_connect(spec: str, n: int) -> list[tuple[str, str, int, list[int]]]:
    """→ [(kind 'in'|'out', host, port, [vehicle indices])]."""
    parts = [p.strip() for p in spec.split(",") if p.strip()]
    out = []

    def one(url: str) -> tuple[str, str, int, bool]:
        for pre, kind in (("udpin:", "in"), ("udpout:", "out"), ("udp:", "in")):
            if url.startswith(pre):
                rest = url[len(pre):]
                plus = rest.endswith("+")
                host, port = _hostport(rest.rstrip("+"), url)
                if not 0 <= port <= 65535 or (plus and port + n - 1 > 65535):
                    raise LinkError(f"--connect {url!r}: port out of range")
                return kind, host, port, plus
        raise LinkError(f"--connect {url!r}: expected udpin:HOST:PORT[+] or udpout:HOST:PORT[+]")

    if len(parts) == 1:
        kind, host, port, plus = one(parts[0])
        if plus:
            return [(kind, host, port + i, [i]) for i in range(n)]
        return [(kind, host, port, list(range(n)))]
    if len(parts) != n:
        raise LinkError(f"--connect lists {len(parts)} URLs for {n} vehicles")
    for i, url in enumerate(parts):
        kind, host, port, plus = one(url)
        if plus:
            raise LinkError(f"--connect {url!r}: a per-vehicle URL takes no '+'")
        out.append((kind, host, port, [i]))
    return out


class Link:
    """All sockets of one flight. ``poll(timeout)`` → list of (vehicle index or -1, msg, wall)."""

    def __init__(self, spec: str, n: int, key: bytes | None = None, sysid: int = 255,
                 compid: int = 190) -> None:
        self.n = n
        self.key = key
        self.sel = selectors.DefaultSelector()
        self.socks: list[_Sock] = []
        self.peer: list[tuple | None] = [None] * n
        self.sock_of: list[_Sock | None] = [None] * n
        self.stats = [VehicleStats() for _ in range(n)]
        self.other_rx = 0          # frames from systems that are not vehicles (tracker, ...)
        self.rx_rejected = 0       # bad CRC / bad signature / garbage
        self.tx = mav.MAVLink(None, srcSystem=sysid, srcComponent=compid)
        if key:
            sign_outgoing(self.tx, key)
        try:
            for kind, host, port, vs in parse_connect(spec, n):
                s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
                s.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 20)
                try:
                    s.bind((host, port) if kind == "in" else ("127.0.0.1" if host.startswith("127.") else "", 0))
                except OSError as e:
                    s.close()
                    raise LinkError(f"cannot listen on {host}:{port}: {e.strerror}") from None
                s.setblocking(False)
                p = mav.MAVLink(None)
                p.robust_parsing = True
                if key:
                    p.signing.secret_key = key
                    p.signing.allow_unsigned_callback = lambda m, msgid: msgid == RADIO_STATUS
                ent = _Sock(s, p, (host, port) if kind == "out" else None, vs)
                self.socks.append(ent)
                self.sel.register(s, selectors.EVENT_READ, ent)
                for i in vs:
                    self.sock_of[i] = ent
                    self.peer[i] = ent.remote
        except Exception:
            self.close()
            raise
        self.log = None  # callable(direction, vehicle, msg, raw bytes, wall) or None

    def ports(self) -> list[int]:
        return [e.sock.getsockname()[1] for e in self.socks]

    def close(self) -> None:
        for e in self.socks:
            try:
                self.sel.unregister(e.sock)
            except Exception:
                pass
            e.sock.close()
        self.socks = []
        self.sel.close()

    # -- receive ---------------------------------------------------------------------------
    def poll(self, timeout: float) -> list[tuple[int, object, float]]:
        out = []
        for key, _ in self.sel.select(max(timeout, 0.0)):
            ent: _Sock = key.data
            while True:
                try:
                    data, addr = ent.sock.recvfrom(65535)
                except (BlockingIOError, InterruptedError):
                    break
                except OSError:
                    break
                now = time.monotonic()
                try:
                    msgs = ent.parser.parse_buffer(data) or []
                except Exception:
                    self.rx_rejected += 1
                    continue
                for m in msgs:
                    if m.get_type() == "BAD_DATA":
                        self.rx_rejected += 1
                        continue
                    sid = m.get_srcSystem()
                    i = sid - 1
                    if 0 <= i < self.n and m.get_srcComponent() == 1 and i in ent.vehicles:
                        if ent.remote is None:
                            self.peer[i] = addr
                        self.stats[i].heard(now, len(m.get_msgbuf()))
                        out.append((i, m, now))
                    else:
                        self.other_rx += 1
                        out.append((-1, m, now))
                    if self.log is not None:
                        self.log("in", i if 0 <= i < self.n else -1, m, bytes(m.get_msgbuf()), now)
        return out

    # -- send ------------------------------------------------------------------------------
    def send(self, i: int, msg) -> bool:
        addr, ent = self.peer[i], self.sock_of[i]
        if addr is None or ent is None:
            return False
        buf = msg.pack(self.tx)
        self.tx.seq = (self.tx.seq + 1) & 0xFF
        try:
            ent.sock.sendto(buf, addr)
        except OSError:
            return False
        st = self.stats[i]
        st.tx_msgs += 1
        st.tx_bytes += len(buf)
        if self.log is not None:
            self.log("out", i, msg, buf, time.monotonic())
        return True

    def command(self, i: int, cmd: int, *p: float) -> bool:
        q = list(p) + [0.0] * (7 - len(p))
        return self.send(i, mav.MAVLink_command_long_message(i + 1, 1, cmd, 0, *q))

    def heartbeat(self) -> None:
        msg = mav.MAVLink_heartbeat_message(mav.MAV_TYPE_GCS, mav.MAV_AUTOPILOT_INVALID, 0, 0,
                                            mav.MAV_STATE_ACTIVE, 3)
        for i in range(self.n):
            self.send(i, msg)

