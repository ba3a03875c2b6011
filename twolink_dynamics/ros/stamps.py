"""Header stamps as integer nanoseconds and back (no float rounding)."""

from builtin_interfaces.msg import Time


def stamp_to_ns(stamp) -> int:
    """Return a builtin_interfaces Time or Duration as integer nanoseconds."""
    return stamp.sec * 1_000_000_000 + stamp.nanosec


def ns_to_time(ns: int) -> Time:
    """Return integer nanoseconds as a builtin_interfaces/Time."""
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)
