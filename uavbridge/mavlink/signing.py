"""MAVLink 2 message signing: key loading and verification of inbound frames.

Verification is done here rather than by pymavlink's parser because its check records a
stream's timestamp *before* testing the signature, so one forged frame with a future
timestamp would lock out the real sender. Here the signature is checked first.
"""

from __future__ import annotations

import hashlib
import struct
import time
from pathlib import Path

from uavbridge.errors import UserError

_EPOCH_2015 = 1420070400  # signing timestamps count 10 µs units since 2015-01-01


class SigningError(UserError):
    pass


def load_key(path: str) -> bytes:
    """A key file holds 64 hex digits (the 32-byte key) or a passphrase (sha256 of it,
    as MAVProxy's ``signing setup`` does)."""
    try:
        text = Path(path).read_text(encoding="utf-8").strip()
    except (OSError, UnicodeDecodeError) as e:
        raise SigningError(f"{path}: cannot read signing key: {e}") from None
    if not text:
        raise SigningError(f"{path}: signing key file is empty")
    if len(text) == 64:
        try:
            return bytes.fromhex(text)
        except ValueError:
            pass
    return hashlib.sha256(text.encode()).digest()


def now_timestamp() -> int:
    return int((time.time() - _EPOCH_2015) * 100_000)


class Verifier:
    """Checks signed MAVLink 2 frames; keeps the last timestamp per (link, sys, comp)."""

    def __init__(self, key: bytes) -> None:
        self.key = key
        self.streams: dict[tuple[int, int, int], int] = {}

    def check(self, frame: bytes, sysid: int, compid: int) -> str | None:
        """None if the frame's signature is good and fresh, else the reason."""
        link_id = frame[-13]
        ts = int.from_bytes(frame[-12:-6], "little")
        sig = hashlib.sha256(self.key + frame[:-6]).digest()[:6]
        if sig != frame[-6:]:
            return "bad_signature"
        k = (link_id, sysid, compid)
        last = self.streams.get(k)
        if last is not None and ts <= last:
            return "replay"
        if last is None and ts + 60 * 100_000 < now_timestamp():
            return "replay"  # a new stream more than a minute old
        self.streams[k] = ts
        return None


def sign_outgoing(codec, key: bytes) -> None:
    """Make pymavlink's ``codec`` sign every frame it packs with ``key``."""
    codec.signing.secret_key = key
    codec.signing.sign_outgoing = True
    codec.signing.timestamp = now_timestamp()


def pack_timestamp(ts: int) -> bytes:
    return struct.pack("<Q", ts)[:6]
