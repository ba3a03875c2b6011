"""
Accounting of the setpoints that never reached the computation (plain Python, no ROS).

Every DDS publisher numbers its samples 1, 2, 3, ... (the message info's
``publication_sequence_number``). The dynamics node feeds each received number here:

- a first number above 1 means the node joined the publisher's stream late and missed the
  samples before it (``missed_before_join``);
- a jump means samples were lost on the way or dropped from the subscription's queue
  (``missed_in_sequence``);
- a number at or below the previous one means another publisher (a restarted one): its
  samples must not be differenced against the previous publisher's.

Stamp gaps of more than 1.5 sample periods between samples that are consecutive in sequence
are samples the publisher itself never sent (``missed_in_stamps``); the period is the median
of the stream's recent stamp intervals.
"""

from collections import deque
import statistics
from typing import NamedTuple, Optional

#: A stamp interval this many sample periods long or longer counts as missed samples.
GAP_FACTOR = 1.5
#: How many recent stamp intervals the sample period is the median of.
PERIOD_WINDOW = 15


class SequenceEvent(NamedTuple):
    """What one received sequence number says: a new publisher, and samples missed."""

    new_publisher: bool
    joined_late: bool
    missed: int


class InputIntegrity:
    """Counts missed input samples from sequence numbers and stamps (one per input topic)."""

    def __init__(self):
        self.missed_before_join = 0
        self.missed_in_sequence = 0
        self.missed_in_stamps = 0
        self.late_joins = 0
        self._last_sequence: Optional[int] = None
        self._intervals = deque(maxlen=PERIOD_WINDOW)

    @property
    def missed(self) -> int:
        """Count the samples that never reached the computation, all causes together."""
        return self.missed_before_join + self.missed_in_sequence + self.missed_in_stamps

    def forget_publisher(self) -> None:
        """Treat the next sample as the first of a publisher without counting a late join."""
        self._last_sequence = 0
        self._intervals.clear()

    def on_sequence(self, sequence: int) -> SequenceEvent:
        """Account for one received publication sequence number (1 is a publisher's first)."""
        last = self._last_sequence
        self._last_sequence = sequence
        if last is not None and sequence > last > 0:
            missed = sequence - last - 1
            self.missed_in_sequence += missed
            return SequenceEvent(False, False, missed)
        self._intervals.clear()
        if last == 0:               # after forget_publisher(): a fresh start, nothing counted
            return SequenceEvent(True, False, 0)
        missed = max(sequence - 1, 0)
        if missed:
            self.late_joins += 1
            self.missed_before_join += missed
        return SequenceEvent(True, missed > 0, missed)

    def on_interval(self, interval_ns: int, consecutive: bool) -> int:
        """
        Account for the stamp interval to the previous sample of the stream; return missed.

        ``consecutive``: the two samples are consecutive in sequence, so a long interval
        is samples the publisher never sent (a sequence gap was counted already).
        """
        if not consecutive:
            return 0
        if self._intervals:
            period = statistics.median(self._intervals)
            if period > 0 and interval_ns > GAP_FACTOR * period:
                missed = max(int(round(interval_ns / period)) - 1, 1)
                self.missed_in_stamps += missed
                return missed
        self._intervals.append(interval_ns)
        return 0

    def new_stream(self) -> None:
        """Forget the sample period: the stamps started a new stream."""
        self._intervals.clear()
