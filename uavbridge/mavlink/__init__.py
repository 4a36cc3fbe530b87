"""The MAVLink layer shared by the SITL (a server) and the bridge (a client).

``codec`` (fast frame encoding), ``signing`` (keys, timestamps, inbound verification),
``geo`` (env plane ↔ WGS-84, math heading ↔ compass yaw), ``modes`` (flight modes and
their ArduPlane / PX4 custom-mode numbers). It imports neither the SITL nor the bridge.
"""
