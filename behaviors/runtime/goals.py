"""From a skill's goal specification to what a live task tracks each tick.

Every task is driven through its goal vector, the one parameterisation of its goal that the task
itself defines (:mod:`wbosc.primitives.task`: e.g. a 3D point for a CoM, roll, pitch, yaw for an
orientation, one angle per joint for a posture). Nothing here knows task types.

A goal spec becomes a ``GoalTrack``: a function of time in state giving (value, velocity,
acceleration) goal vectors, which :meth:`~wbosc.primitives.task.Task.set_goal_vector` applies.
Constants, frames and ramp/sinusoid end points are read once at state entry; scene objects are
read every tick (through the plant), so a goal on a teleoperated object follows it. A frame or
object reference becomes a goal vector through the task's
:meth:`~wbosc.primitives.task.Task.goal_from_placement` (a point task takes the position plus
``offset``, an orientation task the rotation, a pose task both).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np
import pinocchio as pin

from wbosc.behaviors.format.skill import ConstantGoal, FrameGoal, GoalSpec, ObjectGoal, RampGoal, SinusoidGoal
from wbosc.controller.plant import Plant
from wbosc.controller.robot_model import RobotModel
from wbosc.primitives.task import Task
from wbosc.primitives.trajectories import FadeIn, Ramp, Sinusoid

Sample = tuple[np.ndarray, np.ndarray, np.ndarray]


@dataclass
class GoalTrack:
    """A task goal as a function of time in state."""

    sample: Callable[[float], Sample]
    moving: bool  # False for a fixed goal: set once at entry
    settles_at: float = 0.0  # time in state after which the goal stops moving (inf: never)


def _static(vector: np.ndarray) -> GoalTrack:
    zero = np.zeros_like(vector)
    return GoalTrack(lambda t: (vector, zero, zero), moving=False)


def _offset(spec: ObjectGoal | FrameGoal) -> np.ndarray:
    return np.zeros(3) if spec.offset is None else np.asarray(spec.offset, dtype=float).reshape(3)


def _quaternion_matrix(quat_wxyz: np.ndarray) -> np.ndarray:
    w, x, y, z = (float(v) for v in quat_wxyz)
    return pin.Quaternion(w, x, y, z).normalized().toRotationMatrix()


def _point_vector(spec: GoalSpec, task: Task, robot: RobotModel, plant: Plant) -> Callable[[], np.ndarray]:
    """Reader of an end point (constant, frame or object) as a goal vector."""
    if isinstance(spec, ConstantGoal):
        vector = task.goal_from_value(spec.value, robot)
        return lambda: vector
    if isinstance(spec, FrameGoal):
        placement = robot.frame_placement(spec.frame)
        vector = task.goal_from_placement(placement.translation + _offset(spec), placement.rotation)
        return lambda: vector
    if isinstance(spec, ObjectGoal):
        offset = _offset(spec)

        def read() -> np.ndarray:
            position, quat = plant.object_pose(spec.object)
            return task.goal_from_placement(position + offset, _quaternion_matrix(quat))

        return read
    raise TypeError(f"unsupported goal end point {type(spec).__name__}")


def goal_track(spec: GoalSpec | None, task: Task, robot: RobotModel, plant: Plant, kept: bool,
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
        return None if kept else _static(task.current_value(robot))
    if isinstance(spec, ConstantGoal):
        return _static(task.goal_from_value(spec.value, robot))
    if isinstance(spec, FrameGoal):
        return _static(_point_vector(spec, task, robot, plant)())
    if isinstance(spec, ObjectGoal):
        read = _point_vector(spec, task, robot, plant)
        zero = np.zeros_like(read())
        return GoalTrack(lambda t: (read(), zero, zero), moving=True)
    if isinstance(spec, RampGoal):
        end = _point_vector(spec.end, task, robot, plant)()
        if spec.start is not None:
            ramp = Ramp(_point_vector(spec.start, task, robot, plant)(), end, spec.duration)
        elif previous is not None and previous[0].shape == end.shape:
            ramp = Ramp(previous[0], end, spec.duration, previous[1], previous[2])
        else:
            ramp = Ramp(task.current_value(robot), end, spec.duration)
        return GoalTrack(ramp.sample, moving=True, settles_at=spec.duration)
    if isinstance(spec, SinusoidGoal):
        center = task.current_value(robot) if spec.center is None else _point_vector(spec.center, task, robot, plant)()
        amplitude = np.broadcast_to(np.asarray(spec.amplitude, float), center.shape).copy()
        wave = Sinusoid(np.zeros_like(center), amplitude, spec.frequency, spec.phase)
        oscillation = FadeIn(wave, 0.0, spec.fade_in) if spec.fade_in > 0 else wave

        def sample(t: float) -> Sample:
            p, v, a = oscillation.sample(t)
            return center + p, v, a

        return GoalTrack(sample, moving=True, settles_at=float("inf"))
    raise TypeError(f"unsupported goal {type(spec).__name__}")


def value_track(spec: ConstantGoal | RampGoal | SinusoidGoal | float | object, current: np.ndarray) -> GoalTrack:
    """A plain value (a tension, an object position) as a function of time; ``current`` is the
    value at the start, where a ramp or sinusoid without ``from`` / ``center`` starts."""
    current = np.atleast_1d(np.asarray(current, dtype=float))

    def value_of(goal: object) -> np.ndarray:
        if goal is None:
            return current
        return np.atleast_1d(np.asarray(goal.value if isinstance(goal, ConstantGoal) else goal, dtype=float))

    if isinstance(spec, RampGoal):
        ramp = Ramp(value_of(spec.start), value_of(spec.end), spec.duration)
        return GoalTrack(ramp.sample, moving=True, settles_at=spec.duration)
    if isinstance(spec, SinusoidGoal):
        center = value_of(spec.center)
        amplitude = np.broadcast_to(np.asarray(spec.amplitude, dtype=float), center.shape).copy()
        wave = Sinusoid(np.zeros_like(center), amplitude, spec.frequency, spec.phase)
        oscillation = FadeIn(wave, 0.0, spec.fade_in) if spec.fade_in > 0 else wave

        def sample(t: float) -> Sample:
            p, v, a = oscillation.sample(t)
            return center + p, v, a

        return GoalTrack(sample, moving=True, settles_at=float("inf"))
    return _static(value_of(spec))
