"""The machine's own timing spread: fixed work, timed like a tick, for the benchmark to compare with.

A tick's p99 / median ratio mixes two things: work that varies from tick to tick, and time the
machine takes away (a virtual machine's host preempting it, interrupts). Fixed pure-Python
arithmetic of the tick's median length has no varying work and almost no memory traffic, so its
ratio, timed in the same run, is what the machine alone does to work of that length. On the
development machine a spin on ``perf_counter`` sees a pause of 50 µs or more 62-114 times a second
(one every 10 ms, median length 72-85 µs), so the ratio depends on the work's length; work that
touches more memory also pays for refilling the caches after a pause (``behaviors/tools/BENCHMARK.md``).
"""

from __future__ import annotations

import time

import numpy as np

CALIBRATION_ROUNDS = 5  # timed calibrations; the median sets the iteration count


def spin(iterations: int) -> float:
    """The fixed work: ``iterations`` multiply-adds in the interpreter (returned so that it is done)."""
    total = 0.0
    for i in range(iterations):
        total += i * 0.5
    return total


def iterations_for(target_us: float) -> int:
    """How many ``spin`` iterations take ``target_us`` on this machine now (median of a few timings)."""
    iterations = 1000
    per_iteration = []
    for _ in range(CALIBRATION_ROUNDS):
        start = time.perf_counter()
        spin(iterations)
        per_iteration.append((time.perf_counter() - start) * 1e6 / iterations)
    return max(1, int(round(target_us / float(np.median(per_iteration)))))


def fixed_work_timings(target_us: float, samples: int) -> np.ndarray:
    """``samples`` timings (µs) of fixed work calibrated to last ``target_us``, back to back."""
    iterations = iterations_for(target_us)
    timings = np.empty(samples)
    for k in range(samples):
        start = time.perf_counter()
        spin(iterations)
        timings[k] = (time.perf_counter() - start) * 1e6
    return timings


def fixed_work_summary(target_us: float, samples: int) -> dict[str, float]:
    """``fixed_work_us_median`` and ``fixed_work_p99_ratio`` (p99 / median) of ``samples`` timings
    of fixed work as long as ``target_us``: the keys ``wbosc bench`` and ``tsid_compare`` report."""
    timings = fixed_work_timings(target_us, samples)
    median = float(np.median(timings))
    return {"fixed_work_us_median": median, "fixed_work_p99_ratio": float(np.percentile(timings, 99)) / median}
