"""Compile (and cache) the SITL's own kernels (the env twin's guided env-step response,
the realistic vehicle, derived telemetry): ``python -m uavbridge.sitl.warmup`` (after
``uavbridge.sim.warmup``). Compiled on first use otherwise, which delays a fresh
``uavbridge sitl``'s start and its Ctrl-C."""

from __future__ import annotations


def main() -> None:
    from uavbridge.sitl import telemetry as tm
    from uavbridge.sitl.options import SitlOptions
    from uavbridge.sitl.server import Sitl
    for fidelity in ("real", "env"):
        sitl = Sitl(SitlOptions(n=2, mission="s3", fidelity=fidelity))  # no sockets until open()
        sitl.phys.warm(sitl.setpoints)
        sitl.phys.step(sitl.setpoints, sitl.flying, sitl.flying, False, sitl.prev_alt)
        g = sitl.geo
        tm.compute_derived(sitl.phys.af_sensed, g.lat0, g.lon0, g.m_per_deg_lat,
                           g.m_per_deg_lon, sitl.mpu, sitl.D)


if __name__ == "__main__":
    main()
