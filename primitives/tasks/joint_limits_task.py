"""Joint-limit task (seed Table 1 "Joint Limits: joint positions, locking attractor"; Sec. 3.3,
Fig. 8, Prop. 1 priority 1).

Coordinates are the positions of the joints that are currently *locked*; the task has one row
per locked joint and **no rows at all** while every joint is clear of its limits (the action
primitive then skips the level, so nothing is projected away). Row ``i`` of the Jacobian is the
unit row selecting joint ``j_i`` (``J = [0 | S_locked]``, constant, so ``J̇ v = 0``).

Locking rule (per joint, per side, evaluated once per model update):

* zone: ``q < lower + margin`` (lower side) or ``q > upper - margin`` (upper side);
* **lock** when the joint is in the zone and moving towards the limit (``q̇`` pointing at it,
  faster than ``release_speed``), or when it is deeper than ``margin / 2`` into the zone whatever
  its velocity (a safety net for joints started or pushed deep into the zone);
* a locked joint is attracted (PD, ``a_ref = kp (q_lock - q) - kd q̇``) to the lock position
  ``q_lock = lower + margin`` / ``upper - margin``, i.e. it is held at the zone's edge, a margin
  away from the physical stop, while lower priority tasks work in the residual null space
  (Prop. 1, Eq 36, 43);
* **release** (hysteresis) when the joint is back inside, past the lock position by
  ``hysteresis``, with its velocity pointing away from the limit; or on :meth:`release`, which a
  behavior calls when it issues a new command (Fig. 8c: "When a new hand command is issued, the
  elbow joint is unlocked"). After a release the joint re-locks only if it moves towards the
  limit again, so releasing a joint that the new command pulls away from the limit does not
  chatter.

Gains are scalars shared by every locked joint (the dimension varies from tick to tick).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numba import njit

from wbosc.controller.prioritized_control import TaskLevel
from wbosc.controller.robot_model import RobotModel
from wbosc.primitives.task import Task


@njit(cache=True)
def lock_positions(side: np.ndarray, lock_low: np.ndarray, lock_high: np.ndarray) -> np.ndarray:
    """The lock position of each locked joint (``side`` -1 or +1), in order: the task's goal."""
    goal = np.empty(np.count_nonzero(side))
    row = 0
    for k in range(side.shape[0]):
        if side[k] != 0:
            goal[row] = lock_low[k] if side[k] < 0 else lock_high[k]
            row += 1
    return goal


@njit(cache=True)
def lock_sides(q: np.ndarray, v: np.ndarray, indices: np.ndarray, lock_low: np.ndarray, lock_high: np.ndarray,
               side: np.ndarray, release_speed: float, margin: float, hysteresis: float) -> np.ndarray:
    """The locking rule of the module docstring on ``side`` (-1, 0, +1 per guarded joint), in
    place and in one call, from the Pinocchio state (joint j at q[7 + j], v[6 + j]): a locked joint
    is released first, then a free one locks, on its lower side before its upper one. Returns
    ``lock_positions``, the task's goal."""
    for k in range(indices.shape[0]):
        position, rate = q[7 + indices[k]], v[6 + indices[k]]
        if side[k] == -1 and position > lock_low[k] + hysteresis and rate > release_speed:
            side[k] = 0
        elif side[k] == 1 and position < lock_high[k] - hysteresis and rate < -release_speed:
            side[k] = 0
        if side[k] == 0:
            below, above = lock_low[k] - position, position - lock_high[k]
            if below > 0 and (rate < -release_speed or below > 0.5 * margin):
                side[k] = -1
            elif above > 0 and (rate > release_speed or above > 0.5 * margin):
                side[k] = 1
    return lock_positions(side, lock_low, lock_high)


class JointLimitsTask(Task):
    HAS_GOAL = False  # a constraint: no goal to set
    ROWS_VARY = True  # one row per joint near its limit
    TYPE = "joint_limits"
    CONFIG_SCHEMA = {
        "properties": {
            "joints": {"type": "array", "items": {"type": "string"}, "uniqueItems": True,
                       "description": "Guarded joints; default all actuated joints"},
            "margin": {"type": "number", "exclusiveMinimum": 0, "default": 0.1,
                       "description": "Lock position distance from each limit (rad)"},
            "hysteresis": {"type": "number", "minimum": 0, "default": 0.02,
                           "description": "How far back inside (rad) a locked joint must be to be released"},
            "release_speed": {"type": "number", "minimum": 0, "default": 0.01,
                              "description": "Joint speed (rad/s) that counts as moving towards / away from a limit"},
        },
        "required": [],
    }
    DEFAULT_KP = 400.0

    def __init__(self, name: str, robot: RobotModel, joints: list[str] | None = None, margin: float = 0.1,
                 hysteresis: float = 0.02, release_speed: float = 0.01, **gains: Any) -> None:
        for key, value in (("kp", gains.get("kp")), ("kd", gains.get("kd"))):
            if value is not None and np.size(value) != 1:
                raise ValueError(f"{key}: a joint_limits task takes one gain for all locked joints")
        if not margin > 0:
            raise ValueError(f"margin must be positive, got {margin!r}")
        if hysteresis < 0 or release_speed < 0:
            raise ValueError("hysteresis and release_speed must be non-negative")
        self.joints = list(joints) if joints else list(robot.joint_names)
        self.indices = np.array([robot.joint_index(j) for j in self.joints], dtype=int)
        lower = robot.lower_limits[self.indices]
        upper = robot.upper_limits[self.indices]
        if np.any(upper - lower <= 2 * margin + hysteresis):
            narrow = [j for j, lo, hi in zip(self.joints, lower, upper) if hi - lo <= 2 * margin + hysteresis]
            raise ValueError(f"margin {margin} too large for the range of {narrow}")
        super().__init__(name, 0, **gains)
        # The policy is built for one coordinate: its (1,) gains broadcast over any number of rows.
        self.policy = type(self.policy)(1, self.DEFAULT_KP if gains.get("kp") is None else gains["kp"],
                                        gains.get("kd"), gains.get("max_velocity"))
        self.margin = float(margin)
        self.hysteresis = float(hysteresis)
        self.release_speed = float(release_speed)
        self.nv = robot.nv
        self.lock_low = lower + margin
        self.lock_high = upper - margin
        self._no_rows = np.zeros((0, robot.nv))
        self._no_rows.flags.writeable = False
        #: per guarded joint: -1 locked at the lower side, +1 at the upper side, 0 free
        self.side = np.zeros(len(self.indices), dtype=int)
        self._stamp = -1
        self.goal = np.zeros(0)

    # -- locking ----------------------------------------------------------------------------
    def update_locks(self, robot: RobotModel) -> None:
        """Apply the lock / release rule of the module docstring (once per model update)."""
        if self._stamp == robot.update_count:
            return
        self._stamp = robot.update_count
        self.goal = lock_sides(robot.q, robot.v, self.indices, self.lock_low, self.lock_high, self.side,
                               self.release_speed, self.margin, self.hysteresis)
        self.dim = len(self.goal)

    def new_command(self) -> None:
        """A new command unlocks every joint (Fig. 8c); joints still near a limit lock again."""
        self.release()

    def release(self, joints: list[str] | None = None) -> None:
        """Unlock the given joints (default all), e.g. when a new command is issued (Fig. 8c)."""
        if joints is None:
            self.side[:] = 0
        else:
            for joint in joints:
                self.side[self.joints.index(joint)] = 0
        self.goal = lock_positions(self.side, self.lock_low, self.lock_high)
        self.dim = len(self.goal)

    @property
    def locked_joints(self) -> list[str]:
        return [self.joints[i] for i in np.flatnonzero(self.side)]

    # -- Task interface ---------------------------------------------------------------------
    def _locked_indices(self) -> np.ndarray:
        return self.indices[np.flatnonzero(self.side)]

    def compute_error(self, robot: RobotModel) -> np.ndarray:
        self.update_locks(robot)
        return self.goal - robot.joint_positions[self._locked_indices()]

    def compute_jacobian(self, robot: RobotModel) -> tuple[np.ndarray, np.ndarray]:
        self.update_locks(robot)
        rows = self._locked_indices()
        jacobian = np.zeros((len(rows), self.nv))
        jacobian[np.arange(len(rows)), 6 + rows] = 1.0
        return jacobian, np.zeros(len(rows))

    def evaluate(self, robot: RobotModel) -> TaskLevel:
        """Locks updated first, so the rows, goal and feedforward agree (zero rows when free)."""
        self.update_locks(robot)
        if self.dim == 0:  # every guarded joint clear of its limits (most ticks): no rows
            self.error = self.velocity_error = self.reference = self.goal
            return TaskLevel(self._no_rows, self.goal, self.goal, name=self.name)
        self.goal_velocity = np.zeros(self.dim)
        self.goal_acceleration = np.zeros(self.dim)
        return super().evaluate(robot)

    def set_feedforward(self, velocity: np.ndarray | None = None, acceleration: np.ndarray | None = None) -> None:
        """Lock positions are fixed: there is no goal trajectory."""

    def current(self, robot: RobotModel) -> np.ndarray:
        return robot.joint_positions[self._locked_indices()].copy()

    def hold(self, robot: RobotModel) -> None:
        """Nothing to hold: lock positions come from the limits; re-evaluate the locks now."""
        self._stamp = -1
        self.update_locks(robot)

    @classmethod
    def from_config(cls, name: str, config: dict[str, Any], robot: RobotModel) -> JointLimitsTask:
        return cls(name, robot, joints=config.get("joints"), margin=config.get("margin", 0.1),
                   hysteresis=config.get("hysteresis", 0.02), release_speed=config.get("release_speed", 0.01),
                   **cls.gains_from_config(config))
