"""The smallest value of a per-tick quantity over the last second, for telemetry.

Telemetry is a sample of the ticks (about 50 a second of 1000), so a quantity that dips for a few
ticks, such as the support governor's scale (:mod:`wbosc.controller.support_governor`), would be
missed by a client reading only the last tick's value. The servo thread folds each tick's value
into the current period's minimum (one comparison); each telemetry message closes a period and
reports the smallest value of the periods of the last ``seconds``, which holds a dip on screen for
that long.
"""

from __future__ import annotations

from collections import deque


class RecentMinimum:
    """The smallest value :meth:`add`-ed over the last ``seconds`` of wall time, kept per period
    (between two :meth:`close_period` calls); ``neutral`` when none was smaller."""

    def __init__(self, seconds: float = 1.0, neutral: float = 1.0) -> None:
        self.seconds, self.neutral = seconds, neutral
        self._period = neutral
        self._periods: deque[tuple[float, float]] = deque()

    def add(self, value: float) -> None:
        if value < self._period:
            self._period = value

    def close_period(self, now: float) -> float:
        """End the current period at ``now`` (s, a monotonic clock); returns the smallest value of
        the periods that ended in the last ``seconds``."""
        periods = self._periods
        periods.append((now, self._period))
        self._period = self.neutral
        while now - periods[0][0] > self.seconds:
            periods.popleft()
        return min(value for _, value in periods)
