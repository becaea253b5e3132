"""Message stamps as float seconds: the suite's one conversion (STYLE: SI inside)."""
from __future__ import annotations


def stamp_s(stamp) -> float:
    """A ``builtin_interfaces/Time`` (or anything with ``sec`` and ``nanosec``) in seconds."""
    return float(stamp.sec) + 1e-9 * float(stamp.nanosec)


def header_stamp_s(message) -> float:
    """The ``header.stamp`` of a stamped message, in seconds."""
    return stamp_s(message.header.stamp)
