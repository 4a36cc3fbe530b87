"""uavbridge: train multi-UAV cooperative policies and fly them over MAVLink."""

__version__ = "0.1.0"
