"""Typed errors. Each is an expected, user-facing failure: the CLI prints its one-line
message and exits with code 2, no traceback."""


class UserError(Exception):
    """Base of every expected failure caused by input the user gave."""


class MissionError(UserError):
    """A mission file is missing, unreadable or invalid."""


class CheckpointError(UserError):
    """A policy checkpoint is missing, corrupt or does not match the mission."""
