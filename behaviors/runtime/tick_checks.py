"""The runner's per-tick checks on the sensed state, compiled: one call each where numpy needs
several (each numpy call costs about as much as the whole compiled check on 29 joints).

Loaded by :func:`load_kernels` when a runner is built, never first called mid-run (numba compiles or
loads a kernel at its first call: a tick must not pay for that).
"""

from __future__ import annotations

import numpy as np

from wbosc.controller.kernel_cache import njit


@njit(cache=True)
def update_limit_sides(q: np.ndarray, near_lower: np.ndarray, near_upper: np.ndarray, sides: np.ndarray,
                       previous: np.ndarray) -> bool:
    """Per joint, ``sides[i]`` = +1 at or beyond its upper limit (``q >= near_upper``), -1 at or
    beyond its lower one (``q <= near_lower``), 0 between (both, or NaN: 0); True when some side
    differs from ``previous`` (a joint arrived at a limit or left it)."""
    changed = False
    for i in range(q.shape[0]):
        side = (1 if q[i] >= near_upper[i] else 0) - (1 if q[i] <= near_lower[i] else 0)
        sides[i] = side
        if side != previous[i]:
            changed = True
    return changed


@njit(cache=True)
def all_finite(q: np.ndarray, v: np.ndarray) -> bool:
    """No NaN or infinity in the state ``q``, ``v``."""
    for x in q:
        if not np.isfinite(x):
            return False
    for x in v:
        if not np.isfinite(x):
            return False
    return True


@njit(cache=True)
def any_set(flags: np.ndarray) -> bool:
    """Some flag of the boolean array ``flags`` is set."""
    for flag in flags:
        if flag:
            return True
    return False


def load_kernels() -> None:
    """Compile or load each kernel now, for the arrays a tick passes (float64 states, int8 sides,
    a boolean flag per joint)."""
    values, sides = np.zeros(2), np.zeros(2, dtype=np.int8)
    update_limit_sides(values, values, values, sides, sides.copy())
    all_finite(values, values)
    any_set(np.zeros(2, dtype=bool))
