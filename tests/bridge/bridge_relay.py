"""A lossy UDP relay between a SITL (per-vehicle endpoints) and the bridge (one port):
drop probability, uniform jitter, and per-vehicle muting (a lost vehicle)."""

from __future__ import annotations

import heapq
import random
import selectors
import socket
import threading
import time


class Relay:
    def __init__(self, bridge_port: int, loss: float = 0.0, jitter_s: float = 0.0,
                 seed: int = 0) -> None:
        self.bridge = ("127.0.0.1", bridge_port)
        self.loss, self.jitter = loss, jitter_s
        self.rng = random.Random(seed)
        self.muted: set[int] = set()
        self.sock_in = self._sock()
        self.port = self.sock_in.getsockname()[1]
        self.queue: list = []

    def attach(self, sitl_addrs: list[tuple], tracker_addr: tuple) -> None:
        self.sitl_addrs = sitl_addrs
        self.socks = [self._sock() for _ in sitl_addrs]
        self.by_addr = {a: i for i, a in enumerate(sitl_addrs)}
        self.by_addr[tracker_addr] = -1
        self.queue: list = []
        self.stop = threading.Event()
        self.dropped = self.forwarded = 0
        self.th = threading.Thread(target=self._run, daemon=True)

    @staticmethod
    def _sock() -> socket.socket:
        s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        s.bind(("127.0.0.1", 0))
        s.setblocking(False)
        return s

    def _push(self, sock, data, addr, vehicle) -> None:
        if vehicle in self.muted or self.rng.random() < self.loss:
            self.dropped += 1
            return
        due = time.monotonic() + (self.rng.uniform(0, self.jitter) if self.jitter else 0.0)
        heapq.heappush(self.queue, (due, id(data), sock, data, addr))

    def _run(self) -> None:
        sel = selectors.DefaultSelector()
        sel.register(self.sock_in, selectors.EVENT_READ, -2)
        for i, s in enumerate(self.socks):
            sel.register(s, selectors.EVENT_READ, i)
        while not self.stop.is_set():
            now = time.monotonic()
            while self.queue and self.queue[0][0] <= now:
                _, _, sock, data, addr = heapq.heappop(self.queue)
                try:
                    sock.sendto(data, addr)
                    self.forwarded += 1
                except OSError:
                    pass
            wait = min(0.01, max(0.0, self.queue[0][0] - now)) if self.queue else 0.01
            for key, _ in sel.select(wait):
                s = key.fileobj
                while True:
                    try:
                        data, addr = s.recvfrom(65535)
                    except (BlockingIOError, OSError):
                        break
                    if key.data == -2:  # from the SITL
                        i = self.by_addr.get(addr)
                        if i is None:
                            continue
                        self._push(self.socks[max(i, 0)], data, self.bridge, i)
                    else:               # from the bridge, for vehicle key.data
                        i = key.data
                        self._push(self.sock_in, data, self.sitl_addrs[i], i)
        sel.close()

    def __enter__(self) -> Relay:
        self.th.start()
        return self

    def __exit__(self, *exc) -> None:
        self.stop.set()
        self.th.join(5)
        for s in [self.sock_in, *self.socks]:
            s.close()
