"""Mission text with the realism blocks pinned to one calm, nominal world: the blocks'
defaults are randomization ranges, and a test of one response needs a fixed one."""

from uavbridge.mission import MISSIONS_DIR, Mission, parse_mission

ALT = "  altitude: 60.0"
CALM_WIND = "{speed: 0, gusts: 0}"
NOMINAL_RESPONSE = "{roll_tau: 0.5, px4_roll_tau: 0.4}"  # RLL2SRV_TCONST, FW_R_TC


def calm_text(name: str = "s4", wind: str = CALM_WIND, response: str = NOMINAL_RESPONSE,
              sensors: str = "{}") -> str:
    """The packaged mission's YAML with the given blocks; ``sensors`` (a flow mapping) gets
    no GPS noise unless it sets its own."""
    t = (MISSIONS_DIR / f"{name}.yaml").read_text()
    t = t.replace(ALT, f"{ALT}\n  wind: {wind}", 1)
    t = t.replace("uav:\n", f"uav:\n  response: {response}\n", 1)
    if "gps_noise_m" not in sensors:
        body = sensors.strip()[1:-1].strip()
        sensors = "{gps_noise_m: 0" + (", " + body if body else "") + "}"
    return t + f"sensors: {sensors}\n"


def calm_mission(name: str = "s4", **blocks: str) -> Mission:
    return parse_mission(calm_text(name, **blocks))
