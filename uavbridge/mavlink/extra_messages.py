"""Common-dialect messages pymavlink's ardupilotmega dialect lacks, built like its generated
classes so ``pack`` (signing, sequence) works unchanged. Fields and CRC extra: common.xml."""

from __future__ import annotations

import struct

from pymavlink.dialects.v20 import ardupilotmega as mav

MAVLINK_MSG_ID_PROTOCOL_VERSION = 300


class MAVLink_protocol_version_message(mav.MAVLink_message):
    """PROTOCOL_VERSION (300): version, min_version, max_version (×100: 2.0 is 200), then the
    first 8 bytes of the spec's and the library's git hashes (zeros: unknown)."""

    id = MAVLINK_MSG_ID_PROTOCOL_VERSION
    msgname = "PROTOCOL_VERSION"
    fieldnames = ["version", "min_version", "max_version", "spec_version_hash", "library_version_hash"]
    ordered_fieldnames = fieldnames
    crc_extra = 217
    unpacker = struct.Struct("<HHH8s8s")

    def __init__(self, version: int, min_version: int, max_version: int,
                 spec_version_hash: bytes = bytes(8), library_version_hash: bytes = bytes(8)) -> None:
        mav.MAVLink_message.__init__(self, self.id, self.msgname)
        self._fieldnames = self.fieldnames
        self.version, self.min_version, self.max_version = version, min_version, max_version
        self.spec_version_hash = bytes(spec_version_hash)
        self.library_version_hash = bytes(library_version_hash)

    def pack(self, mav_codec, force_mavlink1: bool = False) -> bytes:
        payload = self.unpacker.pack(self.version, self.min_version, self.max_version,
                                     self.spec_version_hash, self.library_version_hash)
        return self._pack(mav_codec, self.crc_extra, payload, force_mavlink1=force_mavlink1)
