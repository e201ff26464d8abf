"""Task objects (seed Fig. 11 block d): coordinates, Jacobian, goal and control policy.

A concrete task implements two methods, ``compute_error`` and ``compute_jacobian``; the base
class turns them into one priority-level row block (``TaskLevel``) with its reference
acceleration. Tasks keep their goal, feedforward and last error between ticks, which is what lets
a behavior hand a task from one state to the next without a reset.

A task owns its goal. Behaviors, the GUI and the wire protocol drive every task through one
vector parameterisation of its goal, ``goal_size`` numbers (the *goal vector*):
:meth:`Task.goal_vector` (the goal now), :meth:`Task.current_value` (where the task is now),
:meth:`Task.set_goal_vector` (a goal with its velocity and acceleration, the sample of a
trajectory), :meth:`Task.goal_ramp` and :meth:`Task.goal_displacement` (how the goal moves
smoothly from one goal vector to another, and how far), :meth:`Task.goal_from_value` (a
constant of a skill file), :meth:`Task.goal_from_placement` (a frame or object pose) and
:meth:`Task.point_goal` (the world point a GUI can drag, if the goal is one). The defaults cover
a goal that is the task's own coordinates (``self.goal``, e.g. a CoM or a hand position); a task
whose goal has another form overrides them in its own file. A task with a goal is evaluated only
once a goal was set (``set_goal``, ``hold`` or ``set_goal_vector``): before that
:meth:`Task.evaluate` raises :class:`GoalNotSetError` rather than track a default.

A primitive evaluates its tasks with :meth:`Task.evaluate_into`, into the stacked rows it keeps,
or with :meth:`Task.evaluate` when some task's rows vary. The standard tasks (CoM, position,
orientation, gaze, posture: ``COMPILED_ROWS``) override :meth:`Task.write_rows` with one compiled
call each, which computes what ``compute_jacobian``, ``compute_error`` and the policy give in
:meth:`Task.compose` (a test holds the two to the same numbers); their ``evaluate`` uses it too.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Sequence
from typing import Any, ClassVar, Protocol

import numpy as np

from wbosc.controller.contact_supports import SupportMotion
from wbosc.controller.robot_model import RobotModel
from wbosc.controller.task_level import TaskLevel
from wbosc.primitives.bound_arrays import InPlaceArray
from wbosc.primitives.policies import PDPolicy
from wbosc.primitives.trajectories import Ramp, Trajectory

#: JSON-schema fragments shared by every task type's configuration.
COMMON_SCHEMA: dict[str, Any] = {
    "name": {"type": "string", "description": "Unique task name within the skill"},
    "type": {"type": "string", "description": "Task type (see the registry)"},
    "kp": {"description": "Proportional gain (1/s^2): number or one per coordinate",
           "anyOf": [{"type": "number", "minimum": 0}, {"type": "array", "items": {"type": "number", "minimum": 0}}]},
    "kd": {"description": "Derivative gain (1/s); default 2*sqrt(kp)",
           "anyOf": [{"type": "number", "minimum": 0}, {"type": "array", "items": {"type": "number", "minimum": 0}}]},
    "max_velocity": {"type": "number", "exclusiveMinimum": 0, "description": "Velocity saturation of the PD policy"},
}


class WorldView(Protocol):
    """Measurements a task may need beyond the robot's own state: where scene objects are and
    what the contacts feel. The servo loop provides them from the plant (a real robot would
    provide them from its perception and force sensors)."""

    def object_position(self, name: str) -> np.ndarray:
        """World position of a scene object's centre."""

    def object_velocity(self, name: str) -> np.ndarray:
        """World velocity of a scene object's centre (e.g. estimated from its sensed positions)."""

    def object_acceleration(self, name: str) -> np.ndarray:
        """World acceleration of a scene object's centre."""

    def object_radius(self, name: str) -> float:
        """Radius of a sphere enclosing a scene object."""

    def contact_wrenches(self, links: Sequence[str], points: Sequence[np.ndarray]) -> np.ndarray:
        """(k, 6) wrenches [force; moment] the environment applies on each link, world axes,
        moments about the given world points."""

    def support_motion(self, name: str) -> SupportMotion:
        """Pose, velocity and acceleration of a scene object that a contact rests on."""


class GoalNotSetError(RuntimeError):
    """A task with a goal was evaluated before any goal was set."""


class Task(ABC):
    """Base of all task objects.

    Subclasses set ``TYPE`` (registry name) and ``CONFIG_SCHEMA`` (JSON-schema ``properties`` and
    ``required`` of their own configuration keys) and implement ``compute_error`` and
    ``compute_jacobian`` (the task's coordinates), ``hold`` and ``from_config``.
    """

    TYPE: ClassVar[str]
    CONFIG_SCHEMA: ClassVar[dict[str, Any]] = {"properties": {}, "required": []}
    DEFAULT_KP: ClassVar[float] = 100.0
    #: True for tasks whose reference is an operational force (Eq 42) rather than an acceleration.
    FORCE_CONTROL: ClassVar[bool] = False
    #: True for tasks that read the world (``sense``) each tick before they are evaluated.
    SENSES_WORLD: ClassVar[bool] = False
    #: False for constraint tasks (joint limits, repulsion fields): they have no operator goal.
    HAS_GOAL: ClassVar[bool] = True
    #: Numbers in the goal vector (see the module docstring); 0 for constraints.
    GOAL_SIZE: ClassVar[int] = 0
    #: True when the goal vector is a world point (x, y, z) that a GUI can show and drag.
    GOAL_IS_POINT: ClassVar[bool] = False
    #: Names of the goal vector's components (logs, plots); empty: ``x, y, z`` for a point goal,
    #: else the component indices (see :meth:`goal_labels`).
    GOAL_COMPONENTS: ClassVar[tuple[str, ...]] = ()
    #: True for tasks whose number of rows changes from tick to tick (constraints that act only
    #: near a limit or an obstacle): a primitive cannot keep their rows in a fixed stack.
    ROWS_VARY: ClassVar[bool] = False
    #: True for repulsion tasks, whose rows are bounds the engine enforces only when violated
    #: (``controller.one_sided``): they cannot share a level with ordinary tasks.
    ONE_SIDED: ClassVar[bool] = False
    #: True for tasks with their own (compiled) ``write_rows``; ``evaluate`` then uses it too. Set
    #: for each subclass from its ``write_rows`` (``__init_subclass__``), never by hand.
    COMPILED_ROWS: ClassVar[bool] = False
    #: The standard tasks' kind in a primitive's task table (``task_table``: all of a stack's
    #: standard tasks in one compiled call), None for the others; a subclass that redefines its
    #: coordinates loses it with its compiled rows.
    ROW_KIND: ClassVar[int | None] = None
    #: Goal velocity and acceleration of a trajectory: arrays written in place (a primitive's
    #: task table may hold views of them).
    goal_velocity = InPlaceArray()
    goal_acceleration = InPlaceArray()
    #: The goal in the task's own form (set by the subclasses that have one).
    goal: np.ndarray

    def __init_subclass__(cls, **kwargs: Any) -> None:
        """``COMPILED_ROWS`` from the class's ``write_rows``. A subclass that redefines its
        coordinates (``compute_error``, ``compute_jacobian`` or ``evaluate``) but not ``write_rows``
        goes back to the composing one: the compiled one it would inherit computes its parent's
        coordinates."""
        super().__init_subclass__(**kwargs)
        own = vars(cls)
        if "write_rows" not in own and any(name in own for name in ("compute_error", "compute_jacobian", "evaluate")):
            cls.write_rows = Task.write_rows  # type: ignore[method-assign]  # back to the composing rows, on purpose (see the docstring)
            cls.ROW_KIND = None
        cls.COMPILED_ROWS = cls.write_rows is not Task.write_rows

    def __init__(self, name: str, dim: int, kp: float | np.ndarray | None = None,
                 kd: float | np.ndarray | None = None, max_velocity: float | None = None) -> None:
        self.name = name
        self.dim = dim
        self.policy = PDPolicy(dim, self.DEFAULT_KP if kp is None else kp, kd, max_velocity)
        self.goal_velocity = np.zeros(dim)
        self.goal_acceleration = np.zeros(dim)
        self.error = np.zeros(dim)
        self.velocity_error = np.zeros(dim)
        self.reference = np.zeros(dim)
        #: False until a goal is set; constraints have nothing to set.
        self.goal_set = not self.HAS_GOAL
        self._error_rows = np.zeros(dim)  # what ``evaluate_into`` writes error and velocity error into
        self._velocity_error_rows = np.zeros(dim)
        self._own_level: TaskLevel | None = None  # the rows ``evaluate`` writes with ``COMPILED_ROWS``

    @abstractmethod
    def compute_error(self, robot: RobotModel) -> np.ndarray:
        """Task-space error ``goal - x`` (dim,) at the current state."""

    @abstractmethod
    def compute_jacobian(self, robot: RobotModel) -> tuple[np.ndarray, np.ndarray]:
        """Task Jacobian J_k (dim, nv) and drift J̇_k v (dim,) at the current state."""

    @abstractmethod
    def hold(self, robot: RobotModel) -> None:
        """Set the goal to the current task coordinates (hold still where the robot is)."""

    def sense(self, world: WorldView, robot: RobotModel) -> None:  # noqa: B027 (a hook: a no-op by default)
        """Read this tick's measurements (only called when ``SENSES_WORLD``)."""

    def new_command(self) -> None:  # noqa: B027 (a hook: a no-op by default)
        """The behavior just issued new goals (a state was entered, an operator moved a goal).
        Constraints that latch, such as locked joints, may let go (seed Fig. 8c)."""

    def set_feedforward(self, velocity: np.ndarray | None = None, acceleration: np.ndarray | None = None) -> None:
        """Goal velocity and acceleration of a trajectory (zero for a fixed goal)."""
        self.goal_velocity = np.zeros(self.dim) if velocity is None else np.asarray(velocity, float).reshape(self.dim)
        self.goal_acceleration = (
            np.zeros(self.dim) if acceleration is None else np.asarray(acceleration, float).reshape(self.dim))

    # -- the goal, in its vector parameterisation (module docstring) ---------------------------
    @property
    def goal_size(self) -> int:
        """Numbers in this task's goal vector."""
        return self.GOAL_SIZE

    def goal_vector(self) -> np.ndarray:
        """The present goal as a goal vector (a copy)."""
        return np.asarray(self.goal, dtype=float).copy()

    def current_value(self, robot: RobotModel) -> np.ndarray:
        """The task's present coordinates as a goal vector (what holding still would set)."""
        return np.asarray(self.current(robot), dtype=float).copy()

    def current(self, robot: RobotModel) -> np.ndarray:
        """The task's coordinates at the current state, in the task's own form."""
        raise NotImplementedError(f"{type(self).__name__} has no coordinates to read")

    def set_goal_vector(self, value: np.ndarray, velocity: np.ndarray | None = None,
                        acceleration: np.ndarray | None = None) -> None:
        """Set the goal from a goal vector, with the goal's velocity and acceleration (a
        trajectory sample; None: at rest). The feedforward reaches the policy where the goal
        vector is the task's own coordinates (as many numbers as task rows)."""
        self.set_goal(value)
        if self.dim == len(value):
            self.set_feedforward(velocity, acceleration)

    def goal_ramp(self, start: np.ndarray, end: np.ndarray, duration: float,
                  start_velocity: np.ndarray | None = None,
                  start_acceleration: np.ndarray | None = None) -> Trajectory:
        """The smooth move of the goal vector from ``start`` to ``end`` in ``duration`` s, leaving
        at the given rates (default at rest) and arriving at rest: a quintic per coordinate by
        default; a task whose goal vector holds an orientation turns it along SO(3) instead."""
        return Ramp(start, end, duration, start_velocity, start_acceleration)

    def goal_displacement(self, start: np.ndarray, end: np.ndarray) -> np.ndarray:
        """How far :meth:`goal_ramp` moves each goal-vector coordinate (what limits its duration:
        :func:`~wbosc.primitives.goal_limits.ramp_duration`)."""
        return np.abs(np.asarray(end, float) - np.asarray(start, float))

    def set_goal(self, value: Any) -> None:
        """Set the goal in the task's own form (subclasses; constraints have none)."""
        raise TypeError(f"task '{self.name}' ({self.TYPE}) is a constraint: it has no goal to set")

    def goal_from_value(self, value: Any, robot: RobotModel) -> np.ndarray:
        """A goal as written in a skill file or sent by an operator, as a goal vector."""
        return np.asarray(value, dtype=float).reshape(-1)

    def goal_from_placement(self, position: np.ndarray, rotation: np.ndarray) -> np.ndarray:
        """A frame or object placement (world position, rotation matrix) as a goal vector: a
        point goal takes the position."""
        return np.asarray(position, dtype=float).copy()

    def goal_labels(self) -> tuple[str, ...]:
        """A name per goal-vector component, for logs and plots (``x``, ``roll``, a joint)."""
        if self.GOAL_COMPONENTS:
            return self.GOAL_COMPONENTS
        if self.GOAL_IS_POINT and self.goal_size == 3:
            return ("x", "y", "z")
        return tuple(str(i) for i in range(self.goal_size))

    def compared_value(self, robot: RobotModel) -> np.ndarray:
        """The present value in the goal vector's terms, to log and plot against the goal (it
        equals the goal when the task has converged); by default :meth:`current_value`."""
        return self.current_value(robot)

    def point_goal(self) -> np.ndarray | None:
        """The world point the goal is, when it is one (what a GUI shows and drags), else None."""
        return self.goal if self.GOAL_IS_POINT else None

    def check_goal_set(self) -> None:
        """Raise :class:`GoalNotSetError` unless a goal was set."""
        if not self.goal_set:
            raise GoalNotSetError(
                f"task '{self.name}' ({self.TYPE}) has no goal: set one (set_goal, set_goal_vector or "
                "hold) before evaluating it")

    def evaluate(self, robot: RobotModel) -> TaskLevel:
        """Jacobian, drift and reference acceleration of this task for the current tick.

        A task with ``COMPILED_ROWS`` writes them into a level it keeps (``evaluate_into``: one
        compiled call), rewritten by its next evaluation (copy to keep); any other composes them
        (``compose``)."""
        if not self.COMPILED_ROWS:
            return self.compose(robot)
        level = self._own_level
        if level is None or level.jacobian.shape[1] != robot.nv:
            level = self._own_level = TaskLevel(np.zeros((self.dim, robot.nv)), np.zeros(self.dim), np.zeros(self.dim),
                                                force_control=self.FORCE_CONTROL, name=self.name)
        self.evaluate_into(robot, level.jacobian, level.drift, level.reference)
        return level

    def compose(self, robot: RobotModel) -> TaskLevel:
        """The task's rows from its two methods and its policy: ``compute_jacobian``,
        ``compute_error`` and the PD policy's reference (new arrays). This is what a task's
        compiled ``write_rows`` reproduces."""
        if not self.goal_set:
            self.check_goal_set()  # raises
        jacobian, drift = self.compute_jacobian(robot)
        self.error = self.compute_error(robot)
        self.velocity_error, self.reference = self.policy.motion(self.error, jacobian, robot.v, self.goal_velocity,
                                                                 self.goal_acceleration)
        return TaskLevel(jacobian=jacobian, drift=drift, reference=self.reference,
                         force_control=self.FORCE_CONTROL, name=self.name)

    def evaluate_into(self, robot: RobotModel, jacobian: np.ndarray, drift: np.ndarray, reference: np.ndarray) -> None:
        """``evaluate`` writing the rows into ``jacobian`` (dim, nv), ``drift`` and ``reference``
        (dim,): blocks of the stacked rows a primitive keeps (``LevelStack``), so that a tick
        allocates no arrays and stacks nothing. ``error``, ``velocity_error`` and ``reference`` then
        are arrays this task and the stack keep, rewritten on the next evaluation (copy to keep)."""
        if not self.goal_set:
            self.check_goal_set()  # raises
        error, velocity_error = self._error_rows, self._velocity_error_rows
        self.write_rows(robot, jacobian, drift, reference, error, velocity_error)
        self.error, self.velocity_error, self.reference = error, velocity_error, reference

    def write_rows(self, robot: RobotModel, jacobian: np.ndarray, drift: np.ndarray, reference: np.ndarray,
                   error: np.ndarray, velocity_error: np.ndarray) -> None:
        """This tick's rows, error and velocity error into the given arrays (``evaluate_into``).
        The default evaluates the task (``evaluate``) and copies; the standard tasks
        (``COMPILED_ROWS``) override it with one compiled call that computes what ``compose``
        does."""
        level = self.evaluate(robot)
        jacobian[:] = level.jacobian
        drift[:] = level.drift
        reference[:] = level.reference
        error[:] = self.error
        velocity_error[:] = self.velocity_error

    @property
    def error(self) -> np.ndarray:
        """Task-space error ``goal - x`` of the last evaluation (an array the task or its stack
        keeps; every evaluation assigns it, which is what makes :attr:`error_norm` recompute)."""
        return self._error

    @error.setter
    def error(self, value: np.ndarray) -> None:
        self._error = value
        self._error_norm: float | None = None

    @property
    def error_norm(self) -> float:
        """|goal - x|, computed once per evaluation: the conditions, the runner's checks and the
        recorders read it several times a tick (a dot product each, about a microsecond)."""
        norm = self._error_norm
        if norm is None:
            norm = self._error_norm = math.sqrt(float(self._error @ self._error))
        return norm

    @property
    def speed(self) -> float:
        """|ẋ - ẋ_goal|."""
        return math.sqrt(float(self.velocity_error @ self.velocity_error))

    @classmethod
    def gains_from_config(cls, config: dict[str, Any]) -> dict[str, Any]:
        return {"kp": config.get("kp"), "kd": config.get("kd"), "max_velocity": config.get("max_velocity")}

    @classmethod
    @abstractmethod
    def from_config(cls, name: str, config: dict[str, Any], robot: RobotModel) -> Task:
        """Build the task from its (validated) skill configuration."""
