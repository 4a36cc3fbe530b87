"""Compile (and cache) the SITL's own kernels (guided env-step response, derived
telemetry): ``python -m uavbridge.sitl.warmup`` (after ``uavbridge.sim.warmup``).
Compiled on first use otherwise, which delays a fresh ``uavbridge sitl``'s start and its
Ctrl-C."""

from __future__ import annotations


def main() -> None:
    from uavbridge.sitl import telemetry as tm
    from uavbridge.sitl.options import SitlOptions
    from uavbridge.sitl.server import Sitl
    sitl = Sitl(SitlOptions(n=2, mission="s3"))  # no sockets until open()
    if sitl.response is not None:
        sitl.response.mask[:] = True
        sitl.response.before(sitl.states, sitl.setpoints)
        sitl.response.after(sitl.states)
    g = sitl.geo
    tm.compute_derived(sitl.states, sitl.prev_alt, sitl.dt, g.lat0, g.lon0, g.m_per_deg_lat,
                       g.m_per_deg_lon, sitl.mpu, sitl.D)


if __name__ == "__main__":
    main()
