"""The benchmark's fixed work (``behaviors/tools/fixed_work.py``) lasts about as long as it was calibrated to."""

from __future__ import annotations

import numpy as np

from wbosc.behaviors.tools.fixed_work import fixed_work_timings, iterations_for, spin


def test_fixed_work_is_calibrated_to_its_target_length() -> None:
    """Calibrated and timed back to back, so a busy machine slows both: a factor of 3 either way
    is far beyond the spread measured here (medians within 10 % of the target)."""
    for target in (50.0, 200.0):
        timings = fixed_work_timings(target, 200)
        assert timings.shape == (200,) and np.all(timings > 0)
        assert target / 3 < np.median(timings) < target * 3, (target, np.median(timings))
    assert iterations_for(400.0) > iterations_for(100.0)


def test_spin_does_its_iterations() -> None:
    assert spin(4) == 0.5 * (0 + 1 + 2 + 3)
