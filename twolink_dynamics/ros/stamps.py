"""Header stamps as integer nanoseconds and back (no float rounding)."""

from builtin_interfaces.msg import Time

from ..interface import ns_to_sec_nanosec, stamp_to_ns

__all__ = ['ns_to_time', 'stamp_to_ns']


def ns_to_time(ns: int) -> Time:
    """Return integer nanoseconds as a builtin_interfaces/Time."""
    sec, nanosec = ns_to_sec_nanosec(ns)
    return Time(sec=sec, nanosec=nanosec)
