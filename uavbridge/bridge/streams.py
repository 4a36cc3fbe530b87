"""Ask every vehicle for the telemetry the policy reads, at the rate the decisions need.

An autopilot's unasked rates are its own (the SITL sends VFR_HUD at 2 Hz, ArduPlane's
``SRn_*`` defaults can be 1–4 Hz on a radio link), and the shield reads the airspeed of
VFR_HUD: at 2 Hz in gusts it lags the env's, which reads the vehicle now. Each stream is
first read back (MAV_CMD_GET_MESSAGE_INTERVAL → MESSAGE_INTERVAL) and set
(MAV_CMD_SET_MESSAGE_INTERVAL) only where it is off or slower, so a stream already as fast
keeps its phase; the read-back after a set decides whether it took. A vehicle that refuses or does not answer keeps its rate and the flight
goes on: the reply is a note, not an error.
"""

from __future__ import annotations

import time

from pymavlink.dialects.v20 import ardupilotmega as mav

from uavbridge.bridge.commander import Commander, result_name

STREAMS = (mav.MAVLINK_MSG_ID_GLOBAL_POSITION_INT, mav.MAVLINK_MSG_ID_ATTITUDE,
           mav.MAVLINK_MSG_ID_VFR_HUD)
"""What the observation and the shield read: position and velocity, bank and yaw rate,
airspeed."""


def _name(msgid: int) -> str:
    return mav.mavlink_map[msgid].msgname


def request_streams(cmd: Commander, rate_hz: float, timeout: float = 2.0) -> list[str]:
    """Every vehicle's :data:`STREAMS` at ``rate_hz`` or faster; → notes on what could not
    be set. Takes at most ``timeout`` s to read the rates back and as long to set them."""
    f, n = cmd.fleet, cmd.n
    want_us = 1e6 / rate_hz
    keys = [(i, m) for m in STREAMS for i in range(n)]
    for key in keys:
        f.intervals.pop(key, None)
    _until(cmd, timeout, lambda: [k for k in keys if k not in f.intervals],
           lambda i, m: cmd.link.command(i, mav.MAV_CMD_GET_MESSAGE_INTERVAL, m))
    def fast(k) -> bool:
        return 0 < f.intervals.get(k, -1) <= want_us * 1.01
    slow = [k for k in keys if not fast(k)]
    refused: dict[int, int] = {}  # vehicle → the result of a SET it did not accept

    def pending():
        for (v, c, r) in f.acks:
            if c == mav.MAV_CMD_SET_MESSAGE_INTERVAL and r != mav.MAV_RESULT_ACCEPTED:
                refused[v] = r
        f.acks.clear()
        return [k for k in slow if not fast(k)]

    def set_and_read(i, m):
        cmd.link.command(i, mav.MAV_CMD_SET_MESSAGE_INTERVAL, m, want_us)
        cmd.link.command(i, mav.MAV_CMD_GET_MESSAGE_INTERVAL, m)  # the read-back decides

    f.acks.clear()
    _until(cmd, timeout, pending, set_and_read)
    notes = []
    for i, m in pending():
        why = result_name(refused[i]) if i in refused else "no answer"
        notes.append(f"vehicle {i + 1}: {_name(m)} at {rate_hz:g} Hz not set ({why}); "
                     f"flying on its own rate")
    return notes


def _until(cmd: Commander, timeout: float, pending, send, every: float = 0.5) -> None:
    """Send to each ``pending()`` key, again every ``every`` s (a lossy link), until none is
    left or ``timeout`` s."""
    end = time.monotonic() + timeout
    last = -float("inf")
    while (left := pending()) and time.monotonic() < end:
        if time.monotonic() - last >= every:
            for i, m in left:
                send(i, m)
            last = time.monotonic()
        cmd.check_stop()
        cmd.pump(0.01)
