"""The bridge: fly a policy over MAVLink (``uavbridge fly``), log to MCAP, replay.

Modules: ``link`` (UDP + MAVLink codec per vehicle), ``fleet`` (telemetry → one world,
every field with its age), ``worldview`` (the env's compiled observation/success code on
that world), ``setpoints`` (per autopilot profile), ``policy`` (apf or a checkpoint),
``controller`` (the flight's phases), ``control_loop`` (the policy loop), ``commander``
(commands and ACKs), ``fence_client`` (obstacles from the geofence), ``sitl_control`` (the
SITL's scenario reset and lockstep), ``steplog`` / ``mcaplog`` / ``replay`` (the flight
log), ``report``. It speaks MAVLink through :mod:`uavbridge.mavlink` and never imports the
SITL. See ``docs/bridge.md``.
"""
