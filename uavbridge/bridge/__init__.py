"""The bridge: fly a policy over MAVLink (``uavbridge fly``), log to MCAP, replay.

Modules: ``link`` (UDP + MAVLink codec per vehicle), ``fleet`` (telemetry → one world,
every field with its age), ``worldview`` (the env's compiled observation/success code on
that world), ``setpoints`` (per autopilot profile), ``policy`` (apf or a checkpoint),
``controller`` (the state machine and control loop), ``mcaplog`` / ``replay`` (the flight
log), ``report``. See ``docs/bridge.md``.
"""
