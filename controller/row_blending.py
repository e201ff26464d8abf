"""Rows blended in or out of the stack (``TaskLevel.activation`` w in [0, 1]): which weights a
tick blends, the stack above a weight, and the blended references ``w a_ref + (1 - w) ẍ_free``.

The engine solves the stack above each weight (``WholeBodyController._blend_rows``, highest weight
first) for ẍ_free, the acceleration the rows get without them; these functions are the
bookkeeping around those recursions: with a row's reference set to what the stack already gives
it the torques do not change, so the blended torques are ``w Γ_with + (1 - w) Γ_without``.
"""

from __future__ import annotations

import numpy as np

from wbosc.controller.task_level import TaskLevel


def blend_weights(levels: list[TaskLevel]) -> list[float]:
    """The distinct weights below 1 of the rows being blended, highest first."""
    return sorted({float(w) for level in levels if level.activation is not None
                   for w in level.activation if w < 1.0}, reverse=True)


def rows_above(level: TaskLevel, weight: float) -> TaskLevel | None:
    """The level with only its rows fully active or blended above ``weight`` (``TaskLevel.rows``),
    None if none is."""
    if level.activation is None:
        return level
    rows = (level.activation == 1.0) | (level.activation > weight)
    if rows.all():
        return level
    if not rows.any():
        return None
    return level.rows(rows)


def blend_references(levels: list[TaskLevel], weight: float, acceleration: np.ndarray) -> None:
    """Give the rows of ``weight`` the reference ``w a_ref + (1 - w) ẍ_free``, ẍ_free = J ϑ̈ + J̇ v
    at the generalized acceleration ϑ̈ of the stack above them (Eq 7), written into the levels'
    own arrays (a task reports the reference it was given, and its ẍ_free if it asked)."""
    for level in levels:
        if level.activation is None:
            continue
        rows = level.activation == weight
        if rows.any():
            free = level.jacobian[rows] @ acceleration + level.drift[rows]
            level.reference[rows] = weight * level.reference[rows] + (1.0 - weight) * free
            if level.free_acceleration is not None:
                level.free_acceleration[rows] = free
