"""Options of one SITL run (the CLI fills these; tests build them directly)."""

from __future__ import annotations

import math
from dataclasses import dataclass

from uavbridge.errors import UserError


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
    live: int | None = None           # Foxglove WebSocket port of the live view (0: any free)
    live_host: str = "127.0.0.1"      # the address it binds: loopback unless told otherwise
    guided_response: str = "env"      # "env": a guided setpoint flies as the env's step (response.py); "direct"
    fidelity: str = "real"            # "real": guidance, airframe lags, wind, sensors; "env": the env's step
    model: str = "kinematic"          # fidelity real: "kinematic" (sim/airframe.py) or "jsbsim"
    wind: float | None = None         # m/s: overrides the mission's world.wind speed
    wind_dir: float | None = None     # deg, where the wind blows from (270 = from the west)
    gusts: float | None = None        # m/s, Dryden gust intensity
    quiet: bool = False


class OptionError(UserError):
    pass


def check_options(o: SitlOptions) -> None:
    """Bad options → OptionError naming the flag; fills in the default tracker sysid."""
    if o.n < 1:
        raise OptionError(f"--n must be ≥ 1, got {o.n}")
    if not (o.speedup > 0 and math.isfinite(o.speedup)):
        raise OptionError(f"--speedup must be > 0, got {o.speedup}")
    if o.profile not in ("ardupilot", "px4"):
        raise OptionError(f"--profile must be ardupilot or px4, got {o.profile!r}")
    if o.guided_response not in ("env", "direct"):
        raise OptionError(f"--guided-response must be env or direct, got {o.guided_response!r}")
    if o.fidelity not in ("real", "env"):
        raise OptionError(f"--fidelity must be real or env, got {o.fidelity!r}")
    if o.model not in ("kinematic", "jsbsim"):
        raise OptionError(f"--model must be kinematic or jsbsim, got {o.model!r}")
    for flag, v, hi in (("--wind", o.wind, 40.0), ("--wind-dir", o.wind_dir, 360.0),
                        ("--gusts", o.gusts, 10.0)):
        if v is not None and not 0.0 <= v <= hi:
            raise OptionError(f"{flag} must lie in 0…{hi:g}, got {v:g}")
    if o.fidelity == "env" and o.model != "kinematic":
        raise OptionError(f"--model {o.model} needs --fidelity real")
    if o.fidelity == "env" and (o.wind or o.gusts):
        raise OptionError("--wind / --gusts need --fidelity real (the env twin flies in calm air)")
    if o.start not in ("ground", "air"):
        raise OptionError(f"--start must be ground or air, got {o.start!r}")
    if o.seed is not None and o.seed < 0:
        raise OptionError(f"--seed must be ≥ 0, got {o.seed}")
    for name, base, span in (("--gcs-port", o.gcs_port, 1), ("--api-port-base", o.api_port_base, o.n),
                             ("--port-base", o.local_port_base, o.n), ("--tracker-port", o.tracker_port, 1)):
        if base and not 1 <= base <= 65536 - span:
            raise OptionError(f"{name} {base}: ports {base}…{base + span - 1} must lie in 1…65535")
    if o.n > 253:
        raise OptionError(f"--n {o.n}: MAVLink system ids end at 255; at most 253 vehicles "
                          f"(+ the target tracker, + a GCS at 255)")
    if o.tracker_sysid is None:
        o.tracker_sysid = 200 if o.n < 200 else o.n + 1
    if not 1 <= o.tracker_sysid <= 254 or o.tracker_sysid <= o.n:
        raise OptionError(f"--tracker-sysid {o.tracker_sysid} collides with vehicle sysids 1…{o.n}")
