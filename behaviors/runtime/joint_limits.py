"""Which joints reached a position limit, when, and in which state (as sensed on the plant).

A run logs every *arrival* of a joint at one of its limits (a joint that stays there is logged
once), so that a state that times out can say which stops its motion ran into.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from wbosc.behaviors.runtime.tick_checks import update_limit_sides
from wbosc.controller.robot_model import RobotModel

#: A joint within this angle of a position limit, or beyond it, has hit the limit (rad).
JOINT_LIMIT_TOLERANCE = 1e-3


@dataclass(frozen=True)
class JointLimitHit:
    """A joint reached a position limit (as sensed on the plant) during a state."""

    time: float
    state: str
    joint: str
    side: str  # "lower" or "upper"

    def __str__(self) -> str:
        return f"{self.joint} ({self.side}) at {self.time:.3f} s"


class JointLimitLog:
    """Arrivals of the joints of ``robot`` at their position limits, tick by tick."""

    def __init__(self, robot: RobotModel) -> None:
        self._robot = robot
        # where a joint counts as at its limit (computed once: the limits are the model's)
        self._near_upper = robot.upper_limits - JOINT_LIMIT_TOLERANCE
        self._near_lower = robot.lower_limits + JOINT_LIMIT_TOLERANCE
        self.clear()

    def clear(self) -> None:
        """Forget every arrival (a reset)."""
        self.hits: list[JointLimitHit] = []  # every arrival, in time order
        self._at_limit = np.zeros(self._robot.n_actuated, dtype=np.int8)  # -1 lower, +1 upper, 0 clear
        self._sides = np.zeros_like(self._at_limit)  # this tick's, swapped with _at_limit on a change

    def check(self, time: float, state: str) -> None:
        """Log each joint that arrived at a limit in the state the model holds (sensed at ``time``,
        during ``state``). One compiled pass over the joints; nothing more unless some joint
        arrived at a limit or left one."""
        sides, at_limit = self._sides, self._at_limit
        if not update_limit_sides(self._robot.joint_positions, self._near_lower, self._near_upper, sides, at_limit):
            return
        for index in np.flatnonzero((sides != 0) & (sides != at_limit)):
            self.hits.append(JointLimitHit(time, state, self._robot.joint_names[index],
                                           "lower" if sides[index] < 0 else "upper"))
        self._at_limit, self._sides = sides, at_limit

    def at_limit_mask(self) -> np.ndarray:
        """True for each actuated joint at a position limit in the last sensed state."""
        return self._at_limit != 0

    def at_limit(self) -> list[tuple[str, str]]:
        """(joint, "lower"/"upper") of the joints at a position limit in the last sensed state."""
        return [(self._robot.joint_names[i], "lower" if self._at_limit[i] < 0 else "upper")
                for i in np.flatnonzero(self._at_limit)]

    def note_since(self, entered: float, state: str) -> str:
        """'; joint limits hit in this state: ...' for the visit of ``state`` entered at
        ``entered``, or '' (what a timeout's cause adds)."""
        hits = [str(h) for h in self.hits if h.time >= entered and h.state == state]
        return f"; joint limits hit in this state: {', '.join(hits)}" if hits else ""
