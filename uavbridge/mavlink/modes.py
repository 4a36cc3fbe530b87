"""Flight modes and how each autopilot profile encodes them in HEARTBEAT.custom_mode.

ArduPlane numbers its modes (pymavlink's ``PLANE_MODE_*``). PX4 packs a main mode into
byte 2 and a sub mode into byte 3 of custom_mode (``px4_custom_mode.h``; pymavlink has no
enum for them). The one table of both, for the SITL (encode what it flies) and the bridge
(command a mode, read one back).

The stick modes of QGC's fixed-wing menu (ArduPlane STABILIZE … AUTOTUNE, PX4 Stabilized,
Acro, Altitude, Position) fly hands-off here: no RC input ever arrives, so each holds its
entry heading, cruise speed and entry altitude (``WINGS_LEVEL``). Where both autopilots
have the same behaviour one member stands for both: FBWB is PX4's Altitude, CRUISE its
Position, STABILIZE its Stabilized.
"""

from __future__ import annotations

import enum

from pymavlink.dialects.v20 import ardupilotmega as mav


class Mode(enum.Enum):
    MANUAL = "MANUAL"
    TAKEOFF = "TAKEOFF"
    AUTO = "AUTO"        # fly the uploaded mission
    LOITER = "LOITER"    # circle a point
    RTL = "RTL"          # fly home (or to the nearest rally point) and circle there
    GUIDED = "GUIDED"    # ArduPlane guided: circle a commanded point, or hold heading/speed
    OFFBOARD = "OFFBOARD"  # streamed SET_POSITION_TARGET_* setpoints
    CIRCLE = "CIRCLE"    # ArduPlane CIRCLE: circles where it was when the mode was entered
    STABILIZE = "STABILIZE"  # the hands-off stick modes: wings level, heading/speed/alt held
    TRAINING = "TRAINING"
    ACRO = "ACRO"
    FBWA = "FBWA"
    FBWB = "FBWB"
    CRUISE = "CRUISE"
    AUTOTUNE = "AUTOTUNE"


WINGS_LEVEL = frozenset({Mode.STABILIZE, Mode.TRAINING, Mode.ACRO, Mode.FBWA, Mode.FBWB,
                         Mode.CRUISE, Mode.AUTOTUNE})


APM_MODES = {Mode.MANUAL: mav.PLANE_MODE_MANUAL, Mode.AUTO: mav.PLANE_MODE_AUTO,
             Mode.RTL: mav.PLANE_MODE_RTL, Mode.LOITER: mav.PLANE_MODE_LOITER,
             Mode.TAKEOFF: mav.PLANE_MODE_TAKEOFF, Mode.GUIDED: mav.PLANE_MODE_GUIDED,
             Mode.CIRCLE: mav.PLANE_MODE_CIRCLE, Mode.STABILIZE: mav.PLANE_MODE_STABILIZE,
             Mode.TRAINING: mav.PLANE_MODE_TRAINING, Mode.ACRO: mav.PLANE_MODE_ACRO,
             Mode.FBWA: mav.PLANE_MODE_FLY_BY_WIRE_A, Mode.FBWB: mav.PLANE_MODE_FLY_BY_WIRE_B,
             Mode.CRUISE: mav.PLANE_MODE_CRUISE, Mode.AUTOTUNE: mav.PLANE_MODE_AUTOTUNE}
_APM_DECODE = {v: k for k, v in APM_MODES.items()}

# PX4 main modes and AUTO sub modes (px4_custom_mode.h).
PX4_MAIN_MANUAL, PX4_MAIN_ALTCTL, PX4_MAIN_POSCTL, PX4_MAIN_AUTO = 1, 2, 3, 4
PX4_MAIN_ACRO, PX4_MAIN_OFFBOARD, PX4_MAIN_STABILIZED = 5, 6, 7
PX4_SUB_TAKEOFF, PX4_SUB_LOITER, PX4_SUB_MISSION, PX4_SUB_RTL = 2, 3, 4, 5
PX4_MODES = {
    Mode.MANUAL: (PX4_MAIN_MANUAL, 0),
    Mode.TAKEOFF: (PX4_MAIN_AUTO, PX4_SUB_TAKEOFF),
    Mode.AUTO: (PX4_MAIN_AUTO, PX4_SUB_MISSION),
    Mode.LOITER: (PX4_MAIN_AUTO, PX4_SUB_LOITER),
    Mode.RTL: (PX4_MAIN_AUTO, PX4_SUB_RTL),
    Mode.GUIDED: (PX4_MAIN_AUTO, PX4_SUB_LOITER),  # PX4 shows a reposition as HOLD
    Mode.OFFBOARD: (PX4_MAIN_OFFBOARD, 0),
    Mode.STABILIZE: (PX4_MAIN_STABILIZED, 0),
    Mode.ACRO: (PX4_MAIN_ACRO, 0),
    Mode.FBWB: (PX4_MAIN_ALTCTL, 0),   # PX4 Altitude
    Mode.CRUISE: (PX4_MAIN_POSCTL, 0),  # PX4 Position
}
_PX4_DECODE = {v: k for k, v in PX4_MODES.items() if k is not Mode.GUIDED}  # GUIDED shows as HOLD
_PX4_NAMES = {Mode.AUTO: "MISSION", Mode.LOITER: "HOLD", Mode.GUIDED: "HOLD", Mode.RTL: "RETURN",
              Mode.STABILIZE: "STABILIZED", Mode.FBWB: "ALTCTL", Mode.CRUISE: "POSCTL"}

_F = mav
_BASE_FLAGS = {
    Mode.MANUAL: _F.MAV_MODE_FLAG_MANUAL_INPUT_ENABLED,
    Mode.TAKEOFF: _F.MAV_MODE_FLAG_AUTO_ENABLED | _F.MAV_MODE_FLAG_STABILIZE_ENABLED,
    Mode.AUTO: _F.MAV_MODE_FLAG_AUTO_ENABLED | _F.MAV_MODE_FLAG_GUIDED_ENABLED
    | _F.MAV_MODE_FLAG_STABILIZE_ENABLED,
    Mode.LOITER: _F.MAV_MODE_FLAG_AUTO_ENABLED | _F.MAV_MODE_FLAG_STABILIZE_ENABLED,
    Mode.RTL: _F.MAV_MODE_FLAG_AUTO_ENABLED | _F.MAV_MODE_FLAG_STABILIZE_ENABLED,
    Mode.GUIDED: _F.MAV_MODE_FLAG_GUIDED_ENABLED | _F.MAV_MODE_FLAG_STABILIZE_ENABLED,
    Mode.OFFBOARD: _F.MAV_MODE_FLAG_GUIDED_ENABLED | _F.MAV_MODE_FLAG_STABILIZE_ENABLED,
    Mode.CIRCLE: _F.MAV_MODE_FLAG_AUTO_ENABLED | _F.MAV_MODE_FLAG_STABILIZE_ENABLED,
    Mode.TRAINING: _F.MAV_MODE_FLAG_MANUAL_INPUT_ENABLED,
    Mode.ACRO: _F.MAV_MODE_FLAG_MANUAL_INPUT_ENABLED,
    **{m: _F.MAV_MODE_FLAG_STABILIZE_ENABLED
       for m in (Mode.STABILIZE, Mode.FBWA, Mode.FBWB, Mode.CRUISE, Mode.AUTOTUNE)},
}


class Profile:
    """What differs between ``--profile ardupilot`` and ``--profile px4`` on the wire."""

    def __init__(self, name: str) -> None:
        if name not in ("ardupilot", "px4"):
            raise ValueError(name)
        self.name = name
        self.autopilot = (mav.MAV_AUTOPILOT_ARDUPILOTMEGA if name == "ardupilot"
                          else mav.MAV_AUTOPILOT_PX4)
        self.is_px4 = name == "px4"

    def custom_mode(self, mode: Mode) -> int:
        if self.is_px4:
            main, sub = PX4_MODES[mode]
            return (main << 16) | (sub << 24)
        return APM_MODES.get(mode, APM_MODES[Mode.GUIDED])  # OFFBOARD shows as GUIDED

    def set_mode_params(self, mode: Mode) -> tuple[int, ...]:
        """MAV_CMD_DO_SET_MODE param1.. for ``mode``: the custom-mode flag, then ArduPlane's
        mode number, or PX4's main and sub mode."""
        flag = _F.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
        if self.is_px4:
            return (flag, *PX4_MODES[mode])
        return (flag, APM_MODES[mode])

    def base_mode(self, mode: Mode, armed: bool) -> int:
        b = _F.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | _BASE_FLAGS[mode]
        return b | (_F.MAV_MODE_FLAG_SAFETY_ARMED if armed else 0)

    def decode(self, custom: int, sub: int | None = None) -> Mode | None:
        """DO_SET_MODE param2 (and PX4 param3) or SET_MODE.custom_mode → Mode, None if unknown."""
        if self.is_px4:
            if sub is None:  # SET_MODE: the packed uint32
                main, sub = (custom >> 16) & 0xFF, (custom >> 24) & 0xFF
            else:
                main = custom
            if main == PX4_MAIN_AUTO and sub == 0:
                sub = PX4_SUB_LOITER
            if main != PX4_MAIN_AUTO:
                sub = 0  # sub modes of the stick modes (e.g. POSCTL's orbit) fly as the main
            return _PX4_DECODE.get((main, sub))
        return _APM_DECODE.get(custom)

    def mode_name(self, mode: Mode) -> str:
        if self.is_px4:
            return _PX4_NAMES.get(mode, mode.value)
        return "GUIDED" if mode is Mode.OFFBOARD else mode.value
