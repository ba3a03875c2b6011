"""Error logging limited to one line per reason and period, with a count of what was held back."""

import time


class ThrottledLog:
    """Log at most once per ``period`` seconds per reason (monotonic clock)."""

    def __init__(self, logger, period=1.0, clock=time.monotonic):
        self._logger = logger
        self._period = float(period)
        self._clock = clock
        self._last = {}
        self._held = {}

    def error(self, reason, text):
        """Log ``text`` for ``reason`` unless that reason was logged less than a period ago."""
        now = self._clock()
        last = self._last.get(reason)
        if last is not None and now - last < self._period:
            self._held[reason] = self._held.get(reason, 0) + 1
            return False
        held = self._held.pop(reason, 0)
        suffix = f' ({held} more like this since the last report)' if held else ''
        self._logger.error(f'[{reason}] {text}{suffix}')
        self._last[reason] = now
        return True
