"""From a skill's goal specification to what a live task (or a plain value) tracks each tick.

Every task is driven through its goal vector, the one parameterisation of its goal that the task
itself defines (:mod:`wbosc.primitives.task`: e.g. a 3D point for a CoM, roll, pitch, yaw for an
orientation, one angle per joint for a posture). Nothing here knows task types or goal kinds:
each goal kind makes its own :class:`GoalTrack` (``behaviors/format/goal_kinds``) from a
:class:`~wbosc.behaviors.format.goal_kind.GoalSource`, which this module fills: for a task, its
goal-vector conventions (:meth:`~wbosc.primitives.task.Task.goal_from_value`,
:meth:`~wbosc.primitives.task.Task.goal_from_placement`); for a plain value (a tension, an object
position), the value itself.
"""

from __future__ import annotations

import numpy as np

from wbosc.behaviors.format.goal_kind import GoalKind, GoalSource, GoalTrack, static_track
from wbosc.controller.plant import Plant
from wbosc.controller.robot_model import RobotModel
from wbosc.primitives.task import Task
from wbosc.primitives.trajectories import Sample, Trajectory

__all__ = ["GoalTrack", "goal_track", "value_track"]


class TaskGoalSource(GoalSource):
    """Goals of ``task``, read on ``robot`` (frames) and ``plant`` (scene objects)."""

    robot: RobotModel  # always given here

    def __init__(self, task: Task, robot: RobotModel, plant: Plant, previous: Sample | None) -> None:
        self.task, self.robot, self.plant, self.previous = task, robot, plant, previous

    def current(self) -> np.ndarray:
        return self.task.current_value(self.robot)

    def from_value(self, value: object) -> np.ndarray:
        return self.task.goal_from_value(value, self.robot)

    def from_placement(self, position: np.ndarray, rotation: np.ndarray) -> np.ndarray:
        return self.task.goal_from_placement(position, rotation)

    def ramp(self, start: np.ndarray, end: np.ndarray, duration: float, start_velocity: np.ndarray | None = None,
             start_acceleration: np.ndarray | None = None) -> Trajectory:
        return self.task.goal_ramp(start, end, duration, start_velocity, start_acceleration)


class ValueGoalSource(GoalSource):
    """A plain value that starts at ``current`` (goals of it are constants and trajectories)."""

    robot = None
    plant = None
    previous = None

    def __init__(self, current: np.ndarray) -> None:
        self._current = current

    def current(self) -> np.ndarray:
        return self._current

    def from_value(self, value: object) -> np.ndarray:
        return np.atleast_1d(np.asarray(value, dtype=float))

    def from_placement(self, position: np.ndarray, rotation: np.ndarray) -> np.ndarray:
        raise TypeError("a plain value has no placement: it cannot follow an object or a frame")


def goal_track(spec: GoalKind | None, task: Task, robot: RobotModel, plant: Plant, kept: bool,
               previous: Sample | None = None) -> GoalTrack | None:
    """What ``task`` tracks in a newly entered state.

    ``spec`` None: a task kept from the previous state keeps its goal (``None`` returned); a new
    task holds its current coordinates. ``previous``: the goal sample (value, velocity,
    acceleration) a kept task was tracking when the state changed; a ramp without an explicit
    start takes over from it smoothly instead of stopping the reference dead.
    """
    if not task.HAS_GOAL:
        return None
    if spec is None:
        return None if kept else static_track(task.current_value(robot))
    return spec.track(TaskGoalSource(task, robot, plant, previous))


def value_track(spec: GoalKind | float, current: np.ndarray | float) -> GoalTrack:
    """A plain value (a tension, an object position) as a function of time; ``current`` is the
    value at the start, where a ramp or sinusoid without ``from`` / ``center`` starts."""
    source = ValueGoalSource(np.atleast_1d(np.asarray(current, dtype=float)))
    if isinstance(spec, GoalKind):
        return spec.track(source)
    return static_track(source.from_value(spec))
