"""The SITL: N fixed-wing-like vehicles in one process, speaking MAVLink 2 over UDP.

Vehicles are stepped by the shared vehicle model (:mod:`uavbridge.sim.vehicle`) on a
fixed-step sim clock; see ``docs/sitl.md`` for the protocol surface and the design.
"""

from uavbridge.sitl.options import SitlOptions

__all__ = ["SitlOptions"]
