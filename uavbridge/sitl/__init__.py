"""The SITL: N fixed-wing-like vehicles in one process, speaking MAVLink 2 over UDP.

Vehicles are stepped by the shared vehicle model (:mod:`uavbridge.sim.vehicle`) on a
fixed-step sim clock; ``server`` is the loop, ``inbound`` / ``commands`` the handlers (on a
``context.HandlerContext``), ``outbound`` / ``messages`` what goes out, ``response`` how a
vehicle flies a client's setpoint. See ``docs/sitl.md`` for the protocol surface.
"""

from uavbridge.sitl.options import SitlOptions

__all__ = ["SitlOptions"]
