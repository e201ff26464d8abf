"""Joint-limit task (seed Table 1 "Joint Limits: joint positions, locking attractor"; Sec. 3.3,
Fig. 8, Prop. 1 priority 1).

Coordinates are the positions of the joints that are currently *locked*; the task has one row
per locked joint and **no rows at all** while every joint is clear of its limits (the action
primitive then skips the level, so nothing is projected away). Row ``i`` of the Jacobian is the
unit row selecting joint ``j_i`` (``J = [0 | S_locked]``, constant, so ``J̇ v = 0``).

Locking rule (per joint, per side, evaluated once per model update):

* zone: ``q < lower + margin`` (lower side) or ``q > upper - margin`` (upper side);
* **lock** when the joint moving towards the limit (``q̇`` pointing at it, faster than
  ``release_speed``) is in the zone or would enter it within ``ramp`` seconds at its present
  speed (so that its lock is fully blended in when it gets there, below), or when it is deeper
  than ``margin / 2`` into the zone whatever its velocity (a safety net for joints started or
  pushed deep into the zone);
* a locked joint is attracted (PD, ``a_ref = kp (q_lock - q) - kd q̇``) to the lock position
  ``q_lock = lower + margin`` / ``upper - margin``, i.e. it is held at the zone's edge, a margin
  away from the physical stop, while lower priority tasks work in the residual null space
  (Prop. 1, Eq 36, 43). A joint locked before it reached its zone is held where it is (its lock
  position is its own position until it crosses into the zone: damping only), never drawn
  towards its limit;
* **release** (hysteresis) when the joint is back inside, past the lock position by
  ``hysteresis``, with its velocity pointing away from the limit; or on :meth:`release`, which a
  behavior calls when it issues a new command (Fig. 8c: "When a new hand command is issued, the
  elbow joint is unlocked"). After a release the joint re-locks only if it moves towards the
  limit again, so releasing a joint that the new command pulls away from the limit does not
  chatter.

**Locking and unlocking are smooth** (beyond the seed, whose lock enters at full strength): a
joint's row is blended in over ``ramp`` seconds when it locks and out over ``ramp`` when it is
released: its ramp phase rises or falls by ``period / ramp`` per model update and the row's
weight (``TaskLevel.activation``, ``ramp_weights``) with it. The engine gives a row at weight w the
reference ``w a_ref + (1 - w) ẍ_free`` (ẍ_free: what the rest of the stack does to the joint,
``WholeBodyController._blend_rows``), so the torques pass from those without the lock to those
with it along the ramp, and a lock adds no torque step. ``ramp: 0`` is the seed's instant lock.

While joints are released the engine reports each one's ẍ_free; the one the rest of the stack
pushes hardest towards its limit keeps its lock (``_hold_again``), one per model update, so that
each next joint is judged with those held before it: what releasing every joint at once and
locking again those that head for their stops does, without the two steps. A joint being
released that gets deeper than ``hysteresis`` into its zone, still going, ramps in again too.

Gains are scalars shared by every locked joint (the dimension varies from tick to tick).
"""

from __future__ import annotations

import fnmatch
from typing import Any

import numpy as np

from wbosc.controller.kernel_cache import njit
from wbosc.controller.robot_model import RobotModel
from wbosc.controller.task_level import TaskLevel
from wbosc.primitives.task import Task

#: Default time (s) a lock blends in or out: 50 model updates at 1 kHz. Measured on the Fig. 8
#: reach there and back (tests/test_constraint_tasks.py, ``reach_and_back``): the largest torque
#: change of a tick at locks and releases 0.52 N m (23 N m with the seed's instant lock; 0.29 N m
#: elsewhere in the run), the arm 0.101 rad from its stops at the least (-0.009 instant).
RAMP = 0.05
#: A release cancelled within this many model updates of its start is locked fully again at once.
JUST_STARTED = 3


def ramp_weights(phases: np.ndarray) -> np.ndarray:
    """How far each row is blended in (``TaskLevel.activation``) at its ramp phase ``p`` (0..1):
    the smoothstep ``3p² - 2p³``, whose slope is zero at both ends and at most 1.5 per ramp."""
    return phases * phases * (3.0 - 2.0 * phases)


@njit(cache=True)
def lock_positions(q: np.ndarray, indices: np.ndarray, side: np.ndarray, lock_low: np.ndarray,
                   lock_high: np.ndarray) -> np.ndarray:
    """The lock position of each locked joint (``side`` -1 or +1), in order: the task's goal. A
    joint locked before it reached its zone (``lock_sides``' lead) is held where it is, not drawn
    towards its limit: its lock position is its own position until it crosses into the zone."""
    goal = np.empty(np.count_nonzero(side))
    row = 0
    for k in range(side.shape[0]):
        if side[k] != 0:
            position = q[7 + indices[k]]
            goal[row] = max(lock_low[k], position) if side[k] < 0 else min(lock_high[k], position)
            row += 1
    return goal


@njit(cache=True)
def lock_sides(q: np.ndarray, v: np.ndarray, indices: np.ndarray, lock_low: np.ndarray, lock_high: np.ndarray,
               side: np.ndarray, phase: np.ndarray, releasing: np.ndarray, kept: np.ndarray, release_speed: float,
               margins: np.ndarray, hysteresis: float, step: float, lead: float) -> np.ndarray:
    """The locking rule of the module docstring on ``side`` (-1, 0, +1 per guarded joint), with
    each joint's ramp ``phase`` advanced by ``step`` and its ``releasing`` flag, a joint ``lead``
    seconds from its zone at its present speed counted as in it, in place and in one call, from
    the Pinocchio state (joint j at q[7 + j], v[6 + j]): a locked joint ramps in, or out once
    released (free when its phase reaches 0), then a free one locks, on its lower side before its
    upper one. Returns ``lock_positions``, the task's goal."""
    for k in range(indices.shape[0]):
        position, rate = q[7 + indices[k]], v[6 + indices[k]]
        if side[k] != 0:
            if side[k] < 0:
                back = position < lock_low[k] - hysteresis and rate < -release_speed
            else:
                back = position > lock_high[k] + hysteresis and rate > release_speed
            if releasing[k] and back:  # deeper in its zone, still going: ramps in again
                releasing[k] = False
            elif kept[k] > 0:  # its release was just refused (``JointLimitsTask._hold_again``)
                kept[k] -= 1
            elif side[k] < 0 and position > lock_low[k] + hysteresis and rate > release_speed:
                releasing[k] = True
            elif side[k] > 0 and position < lock_high[k] - hysteresis and rate < -release_speed:
                releasing[k] = True
            if releasing[k]:
                phase[k] -= step
                if phase[k] <= 1e-9:  # (a sum of steps falls short of a whole by rounding)
                    side[k], phase[k], releasing[k] = 0, 0.0, False
            else:
                phase[k] = 1.0 if phase[k] + step >= 1.0 - 1e-9 else phase[k] + step
        if side[k] == 0:
            below, above = lock_low[k] - position, position - lock_high[k]
            ahead = lead * abs(rate)  # how far the joint goes while its lock ramps in
            if below + ahead > 0 and (rate < -release_speed or below > 0.5 * margins[k]):
                side[k], phase[k] = -1, step
            elif above + ahead > 0 and (rate > release_speed or above > 0.5 * margins[k]):
                side[k], phase[k] = 1, step
    return lock_positions(q, indices, side, lock_low, lock_high)


def joint_margins(joints: list[str], margin: float, margins: dict[str, float]) -> np.ndarray:
    """Each joint's margin: ``margin``, or the value of the last entry of ``margins`` whose joint
    name or shell-style wildcard matches it; an entry that matches no joint is an error."""
    values = np.full(len(joints), float(margin))
    for pattern, value in margins.items():
        if not value > 0:
            raise ValueError(f"margins: '{pattern}': a margin must be positive, got {value!r}")
        matched = [k for k, joint in enumerate(joints) if fnmatch.fnmatchcase(joint, pattern)]
        if not matched:
            raise ValueError(f"margins: no guarded joint matches '{pattern}'")
        values[matched] = float(value)
    return values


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
            "margins": {"type": "object", "additionalProperties": {"type": "number", "exclusiveMinimum": 0},
                        "description": "Per-joint margins (rad) by joint name or wildcard, over `margin` "
                                       "(a later entry wins)"},
            "hysteresis": {"type": "number", "minimum": 0, "default": 0.02,
                           "description": "How far back inside (rad) a locked joint must be to be released"},
            "release_speed": {"type": "number", "minimum": 0, "default": 0.01,
                              "description": "Joint speed (rad/s) that counts as moving towards / away from a limit"},
            "ramp": {"type": "number", "minimum": 0, "default": RAMP,
                     "description": "Time (s) a lock takes to blend in, and a release to blend out (0: instant)"},
            "period": {"type": "number", "exclusiveMinimum": 0, "default": 0.001,
                       "description": "Model update period (s) the ramps advance by per update"},
        },
        "required": [],
    }
    DEFAULT_KP = 400.0

    def __init__(self, name: str, robot: RobotModel, joints: list[str] | None = None, margin: float = 0.1,
                 margins: dict[str, float] | None = None,
                 hysteresis: float = 0.02, release_speed: float = 0.01, ramp: float = RAMP, period: float = 0.001,
                 **gains: Any) -> None:
        for key, value in (("kp", gains.get("kp")), ("kd", gains.get("kd"))):
            if value is not None and np.size(value) != 1:
                raise ValueError(f"{key}: a joint_limits task takes one gain for all locked joints")
        if not margin > 0:
            raise ValueError(f"margin must be positive, got {margin!r}")
        if hysteresis < 0 or release_speed < 0 or ramp < 0:
            raise ValueError("hysteresis, release_speed and ramp must be non-negative")
        if not period > 0:
            raise ValueError(f"period must be positive, got {period!r}")
        self.joints = list(joints) if joints else list(robot.joint_names)
        self.indices = np.array([robot.joint_index(j) for j in self.joints], dtype=int)
        lower = robot.lower_limits[self.indices]
        upper = robot.upper_limits[self.indices]
        self.margins = joint_margins(self.joints, margin, margins or {})
        narrow = [f"{j} ({m:g})" for j, lo, hi, m in zip(self.joints, lower, upper, self.margins)
                  if hi - lo <= 2 * m + hysteresis]
        if narrow:
            raise ValueError(f"margin too large for the range of {', '.join(narrow)}: a joint's range must exceed "
                             "twice its margin plus the hysteresis")
        super().__init__(name, 0, **gains)
        # The policy is built for one coordinate: its (1,) gains broadcast over any number of rows.
        self.policy = type(self.policy)(1, self.DEFAULT_KP if gains.get("kp") is None else gains["kp"],
                                        gains.get("kd"), gains.get("max_velocity"))
        self.margin = float(margin)
        self.hysteresis = float(hysteresis)
        self.release_speed = float(release_speed)
        self.ramp = float(ramp)
        #: ramp phase change per model update (1: the seed's instant lock)
        self.step = min(1.0, period / ramp) if ramp > 0 else 1.0
        self.nv = robot.nv
        self.lock_low = lower + self.margins
        self.lock_high = upper - self.margins
        self._no_rows = np.zeros((0, robot.nv))
        self._no_rows.flags.writeable = False
        #: per guarded joint: -1 locked at the lower side, +1 at the upper side, 0 free
        self.side = np.zeros(len(self.indices), dtype=int)
        #: per guarded joint: how far its lock is blended in (0..1), and whether it is blending out
        self.phase = np.zeros(len(self.indices))
        self.releasing = np.zeros(len(self.indices), dtype=np.bool_)
        #: per guarded joint: model updates left before its lock may be released by the hysteresis
        #: rule again, after ``_hold_again`` refused a release (no release attempt every tick)
        self.kept = np.zeros(len(self.indices), dtype=np.int64)
        self._stamp = -1
        self._q = robot.q  # the configuration the locks were last updated at
        #: the guarded joints of the last evaluation's rows and their free accelerations (filled
        #: by the engine while rows are blended; ``_hold_again``)
        self._free_rows: np.ndarray | None = None
        self._free: np.ndarray | None = None
        self.goal = np.zeros(0)

    # -- locking ----------------------------------------------------------------------------
    def update_locks(self, robot: RobotModel) -> None:
        """Apply the lock / release rule of the module docstring (once per model update)."""
        if self._stamp == robot.update_count:
            return
        self._stamp = robot.update_count
        self._q = robot.q
        self._hold_again()
        self.goal = lock_sides(robot.q, robot.v, self.indices, self.lock_low, self.lock_high, self.side,
                               self.phase, self.releasing, self.kept, self.release_speed, self.margins,
                               self.hysteresis, self.step, self.ramp)
        self.dim = len(self.goal)

    def _hold_again(self) -> None:
        """Of the joints being released that the rest of the stack accelerates towards their limit
        (``TaskLevel.free_acceleration`` of the last evaluation), the one pushed hardest keeps its
        lock (ramps in again): one a model update, so that each next one is judged with the joints
        held before it, as releasing all and locking again those that head for their stops would."""
        rows, free = self._free_rows, self._free
        self._free_rows = self._free = None
        if rows is None or free is None:
            return
        judged = np.isfinite(free) & self.releasing[rows]  # the engine tells only the rows it blends
        towards = np.where(judged, np.where(self.side[rows] < 0, -free, free), -np.inf)
        if towards.size and towards.max() > 0.0:
            held = rows[int(np.argmax(towards))]
            self.releasing[held] = False
            self.kept[held] = round(1.0 / self.step)
            if self.phase[held] >= 1.0 - JUST_STARTED * self.step:  # back in at once (a share of a
                self.phase[held] = 1.0  # percent of the lock): the next one is judged with it held

    def new_command(self) -> None:
        """A new command unlocks every joint (Fig. 8c); joints still moving towards a limit lock again."""
        self.release()

    def release(self, joints: list[str] | None = None) -> None:
        """Unlock the given joints (default all), e.g. when a new command is issued (Fig. 8c): each
        blends out over ``ramp`` (at once with ``ramp: 0``), unless it turns back towards its limit."""
        chosen = np.flatnonzero(self.side) if joints is None else [self.joints.index(joint) for joint in joints]
        for k in chosen:
            if self.side[k] != 0:
                self.releasing[k] = True
                if self.ramp == 0.0:
                    self.side[k], self.phase[k], self.releasing[k] = 0, 0.0, False
        self.goal = lock_positions(self._q, self.indices, self.side, self.lock_low, self.lock_high)
        self.dim = len(self.goal)

    @property
    def locked_joints(self) -> list[str]:
        """Joints with a lock row this tick (blending in, held, or blending out)."""
        return [self.joints[i] for i in np.flatnonzero(self.side)]

    @property
    def locked_indices(self) -> np.ndarray:
        """The actuated-joint indices of ``locked_joints``."""
        return self.indices[np.flatnonzero(self.side)]

    # -- Task interface ---------------------------------------------------------------------

    def compute_error(self, robot: RobotModel) -> np.ndarray:
        self.update_locks(robot)
        return self.goal - robot.joint_positions[self.locked_indices]

    def compute_jacobian(self, robot: RobotModel) -> tuple[np.ndarray, np.ndarray]:
        self.update_locks(robot)
        rows = self.locked_indices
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
        level = super().evaluate(robot)
        rows = np.flatnonzero(self.side)
        phases = self.phase[rows]
        level.activation = None if np.all(phases == 1.0) else ramp_weights(phases)
        level.governed = False  # a constraint: never slowed (support_governor)
        if self.releasing.any():  # the engine reports what the rest of the stack does to these joints
            self._free_rows, self._free = rows, np.full(len(rows), np.nan)
            level.free_acceleration = self._free
        return level

    def set_feedforward(self, velocity: np.ndarray | None = None, acceleration: np.ndarray | None = None) -> None:
        """Lock positions are fixed: there is no goal trajectory."""

    def current(self, robot: RobotModel) -> np.ndarray:
        return robot.joint_positions[self.locked_indices].copy()

    def hold(self, robot: RobotModel) -> None:
        """Nothing to hold: lock positions come from the limits; re-evaluate the locks now."""
        self._stamp = -1
        self.update_locks(robot)

    @classmethod
    def from_config(cls, name: str, config: dict[str, Any], robot: RobotModel) -> JointLimitsTask:
        return cls(name, robot, joints=config.get("joints"), margin=config.get("margin", 0.1),
                   margins=config.get("margins"),
                   hysteresis=config.get("hysteresis", 0.02), release_speed=config.get("release_speed", 0.01),
                   ramp=config.get("ramp", RAMP), period=config.get("period", 0.001), **cls.gains_from_config(config))
