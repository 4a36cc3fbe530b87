"""Runs that start an in-process SITL and fly the bridge against it, next to the env:
``parity`` (fly vs eval outcomes) and ``trace`` (per-tick traces of both). Above the
SITL, the bridge and the ``fly`` command; nothing below imports it.
"""
