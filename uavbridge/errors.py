"""Typed errors. Each is an expected, user-facing failure: the CLI prints its one-line
message and exits with code 2, no traceback."""


class UserError(Exception):
    """Base of every expected failure caused by input the user gave."""


class MissionError(UserError):
    """A mission file is missing, unreadable or invalid."""


class CheckpointError(UserError):
    """A policy checkpoint is missing, corrupt or does not match the mission."""


def first_line(e: BaseException, limit: int = 160) -> str:
    """The first line of an exception's message (its type name when empty), for a one-line
    error built around a third-party failure."""
    text = str(e).strip()
    return (text.splitlines()[0] if text else type(e).__name__)[:limit]
