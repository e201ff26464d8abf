"""Quantiles of a long stream of positive numbers (tick times) in constant memory.

:class:`LogHistogram` counts values in logarithmic bins, :data:`BINS_PER_DECADE` per decade
between :data:`LOW` and :data:`HIGH` (values outside go to the end bins), so a quantile is known
to within half a bin: ±0.6 % of its value. A million ticks cost the same few kilobytes as ten.
"""

from __future__ import annotations

import math

import numpy as np

LOW, HIGH = 0.1, 1e8  # µs: 0.1 µs .. 100 s
BINS_PER_DECADE = 200


class LogHistogram:
    """Counts of positive values in log-spaced bins; :meth:`quantile` reads them back."""

    def __init__(self) -> None:
        self._decades = math.log10(HIGH / LOW)
        self.counts = np.zeros(int(round(self._decades * BINS_PER_DECADE)), dtype=np.int64)
        self.total = 0

    def add(self, value: float) -> None:
        position = math.log10(value / LOW) * BINS_PER_DECADE if value > LOW else 0.0
        self.counts[min(len(self.counts) - 1, int(position))] += 1
        self.total += 1

    def quantile(self, q: float) -> float:
        """The value below which a fraction ``q`` of the values lie (0 when empty): the centre,
        in log scale, of the bin holding it."""
        if self.total == 0:
            return 0.0
        index = int(np.searchsorted(np.cumsum(self.counts), q * self.total, side="left"))
        return LOW * 10.0 ** ((min(index, len(self.counts) - 1) + 0.5) / BINS_PER_DECADE)
