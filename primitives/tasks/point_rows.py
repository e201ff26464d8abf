"""The compiled evaluation a point's coordinates share (the CoM, a frame's origin): selected rows of
the point's Jacobian and drift, the error ``goal - x`` on them and the PD reference, in one call."""

from __future__ import annotations

import numpy as np

from wbosc.controller.kernel_cache import njit
from wbosc.primitives.policies import pd_motion_into


@njit(cache=True)
def point_rows(goal: np.ndarray, position: np.ndarray, rows: np.ndarray, point_jacobian: np.ndarray,
               point_drift: np.ndarray, v: np.ndarray, kp: np.ndarray, kd: np.ndarray, goal_velocity: np.ndarray,
               goal_acceleration: np.ndarray, max_velocity: float, jacobian: np.ndarray, drift: np.ndarray,
               reference: np.ndarray, error: np.ndarray, velocity_error: np.ndarray) -> None:
    """Rows ``rows`` (world axes 0..2) of the point's (3+, nv) Jacobian and drift into ``jacobian``
    and ``drift``, ``goal - position`` on them into ``error``, then ``pd_motion_into``."""
    for r in range(rows.shape[0]):
        axis = rows[r]
        error[r] = goal[axis] - position[axis]
        drift[r] = point_drift[axis]
        for j in range(point_jacobian.shape[1]):
            jacobian[r, j] = point_jacobian[axis, j]
    pd_motion_into(kp, kd, error, jacobian, v, goal_velocity, goal_acceleration, max_velocity, velocity_error,
                   reference)


_AXES = "xyz"

#: The JSON-schema entry of a task's ``axes`` key: which world axes of a point it controls.
AXES_SCHEMA = {"type": "string", "pattern": "^(?!.*(.).*\\1)[xyz]{1,3}$", "default": "xyz",
               "description": "Controlled world axes, e.g. xyz (3D) or xy (planar)"}


class AxisSelection:
    """The world axes a point task controls (``axes``: a subset of ``xyz``): its rows of a point's
    3D error and Jacobian, as indices (``rows``, ``row_index`` for ``point_rows``) and as the
    cheapest selector (``select``: a slice when contiguous, views instead of fancy-index copies)."""

    def __init__(self, axes: str) -> None:
        if not axes or any(a not in _AXES for a in axes) or len(set(axes)) != len(axes):
            raise ValueError(f"axes must be a subset of 'xyz', got {axes!r}")
        self.axes = axes
        self.rows = [_AXES.index(a) for a in axes]
        contiguous = self.rows == list(range(self.rows[0], self.rows[0] + len(self.rows)))
        self.select: slice | list[int] = slice(self.rows[0], self.rows[-1] + 1) if contiguous else self.rows
        self.row_index = np.array(self.rows, dtype=np.int64)
