"""Options of one SITL run (the CLI fills these; tests build them directly)."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass
class SitlOptions:
    n: int = 6
    mission: str = "s4"
    profile: str = "ardupilot"        # "ardupilot" | "px4"
    speedup: float = 1.0
    seed: int | None = None           # None: the mission's seed
    bind: str = "127.0.0.1"
    gcs_port: int = 14550             # every vehicle streams here; 0 = no GCS stream
    api_port_base: int = 14540        # vehicle i also streams to api_port_base + i; 0 = off
    local_port_base: int = 18570      # vehicle i listens on local_port_base + i; 0 = ephemeral
    tracker_port: int = 18569         # the target tracker's own socket; 0 = ephemeral
    tracker_sysid: int | None = None  # None: 200, or N+1 when N ≥ 200
    target_rate_hz: float = 2.0       # ADSB_VEHICLE per target
    signing_key: bytes | None = None
    start: str = "ground"             # "ground": disarmed on the ground; "air": armed, loitering
    tick_hz: float = 50.0             # physics tick, sim time
    position_rate_hz: float = 10.0    # GLOBAL_POSITION_INT / ATTITUDE default rate
    log: str | None = None            # MCAP file of vehicle states
    guided_response: str = "env"      # "env": a guided setpoint flies as the env's step (response.py); "direct"
    quiet: bool = False
