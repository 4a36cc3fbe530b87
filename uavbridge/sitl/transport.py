"""UDP endpoints and frame validation.

One non-blocking socket per vehicle (and one for the target tracker), all on one
selector. Datagrams are split into MAVLink frames here; garbage, truncated frames, bad
CRCs, unknown message ids and signature failures are counted, never raised.
"""

from __future__ import annotations

import errno
import socket
import sys
from collections import Counter

from pymavlink.dialects.v20 import ardupilotmega as mav
from pymavlink.generator.mavcrc import x25crc

from uavbridge.errors import UserError

MAGIC_V2, MAGIC_V1 = 0xFD, 0xFE
_MSG_MAP = mav.mavlink_map


class BindError(UserError):
    pass


def split_frames(data: bytes, counters: Counter):
    """Yield ``(msgid, sysid, compid, signed, frame_bytes)`` of each valid frame in ``data``."""
    i, n = 0, len(data)
    while i < n:
        b = data[i]
        if b != MAGIC_V2 and b != MAGIC_V1:
            j = i + 1
            while j < n and data[j] != MAGIC_V2 and data[j] != MAGIC_V1:
                j += 1
            counters["rx_garbage"] += 1
            i = j
            continue
        if b == MAGIC_V2:
            if n - i < 10:
                counters["rx_truncated"] += 1
                return
            plen, incompat = data[i + 1], data[i + 2]
            if incompat & ~1:
                counters["rx_garbage"] += 1
                i += 1
                continue
            hdr = 10
            total = hdr + plen + 2 + (13 if incompat & 1 else 0)
            msgid = data[i + 7] | (data[i + 8] << 8) | (data[i + 9] << 16)
            sysid, compid = data[i + 5], data[i + 6]
        else:
            if n - i < 6:
                counters["rx_truncated"] += 1
                return
            plen, incompat, hdr = data[i + 1], 0, 6
            total = hdr + plen + 2
            msgid, sysid, compid = data[i + 5], data[i + 3], data[i + 4]
        if i + total > n:
            counters["rx_truncated"] += 1
            return
        cls = _MSG_MAP.get(msgid)
        if cls is None:
            counters["rx_unknown_msgid"] += 1
            i += total
            continue
        crc = data[i + hdr + plen] | (data[i + hdr + plen + 1] << 8)
        if x25crc(data[i + 1:i + hdr + plen] + bytes((cls.crc_extra,))).crc != crc:
            counters["rx_bad_crc"] += 1
            i += 1  # resync: the next magic byte may start a real frame
            continue
        yield msgid, sysid, compid, bool(incompat & 1), data[i:i + total]
        i += total


class UdpEndpoint:
    """A bound, non-blocking UDP socket with fixed destinations and learned peers."""

    MAX_PEERS = 8

    def __init__(self, name: str, bind: str, port: int, counters: Counter) -> None:
        self.name = name
        self.counters = counters
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 20)
            self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_SNDBUF, 1 << 20)
            self.sock.bind((bind, port))
        except OSError as e:
            self.sock.close()
            raise BindError(f"{name}: cannot bind UDP {bind}:{port}: {e.strerror}") from None
        self.sock.setblocking(False)
        self.addr = self.sock.getsockname()
        self.dests: list[tuple[str, int]] = []
        self.peers: dict[tuple[str, int], float] = {}  # learned address → last wall time heard
        self._warned: set[int] = set()

    def targets(self) -> list[tuple[str, int]]:
        if not self.peers:
            return self.dests
        return self.dests + [a for a in self.peers if a not in self.dests]

    def learn(self, addr: tuple[str, int], wall: float) -> None:
        if addr in self.peers or len(self.peers) < self.MAX_PEERS:
            self.peers[addr] = wall
        else:
            self.counters["peers_overflow"] += 1

    def expire(self, wall: float, ttl: float) -> None:
        for a in [a for a, t in self.peers.items() if wall - t > ttl]:
            del self.peers[a]

    def send(self, buf: bytes, addr: tuple[str, int]) -> None:
        try:
            self.sock.sendto(buf, addr)
            self.counters["tx_frames"] += 1
        except BlockingIOError:
            self.counters["tx_dropped_full"] += 1
        except OSError as e:  # e.g. ECONNREFUSED from an ICMP error: counted and reported once
            self.counters[f"tx_error_{errno.errorcode.get(e.errno, e.errno)}"] += 1
            if e.errno not in self._warned:
                self._warned.add(e.errno)
                print(f"sitl: {self.name}: send to {addr[0]}:{addr[1]}: {e.strerror} "
                      f"(counted, reported once)", file=sys.stderr)

    def broadcast(self, buf: bytes) -> None:
        for a in self.targets():
            self.send(buf, a)

    def recv_all(self, limit: int = 256) -> list[tuple[bytes, tuple[str, int]]]:
        out = []
        for _ in range(limit):
            try:
                data, addr = self.sock.recvfrom(65535)
            except BlockingIOError:
                break
            except OSError as e:
                self.counters[f"rx_error_{errno.errorcode.get(e.errno, e.errno)}"] += 1
                continue
            self.counters["rx_datagrams"] += 1
            out.append((data, addr))
        return out

    def close(self) -> None:
        self.sock.close()
