"""Packaged mission files (``s1.yaml`` … ``s5.yaml``); see ``uavbridge/mission.py``."""
