"""From a skill's goal specification to what a live task tracks each tick.

Every task is driven through one vector parameterisation of its goal:

* ``com``, ``position``: the 3D point; ``gaze``: the 3D point looked at;
* ``posture``: the angles of the task's joints;
* ``orientation``: roll, pitch, yaw; ``pose``: position then roll, pitch, yaw.

A goal spec becomes a ``GoalTrack``: a function of time in state giving (value, velocity,
acceleration) in that parameterisation. Constants, frames and ramp/sinusoid end points are read
once at state entry; scene objects are read every tick, so a goal on a teleoperated object
follows it. A frame or object reference gives a point task its position (plus ``offset``), an
orientation task its rotation and a pose task both. Feedforward velocity and acceleration reach the PD policy only where the
parameterisation is the task's own coordinates (CoM, position, posture).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np
import pinocchio as pin

from wbosc.behaviors.skill import ConstantGoal, FrameGoal, GoalSpec, ObjectGoal, RampGoal, SinusoidGoal
from wbosc.controller.plant import Plant
from wbosc.controller.robot_model import RobotModel
from wbosc.primitives.task import Task
from wbosc.primitives.tasks.com_task import CoMTask
from wbosc.primitives.tasks.gaze_task import GazeTask
from wbosc.primitives.tasks.object_orientation_task import ObjectOrientationTask
from wbosc.primitives.tasks.object_position_task import ObjectPositionTask
from wbosc.primitives.tasks.orientation_task import OrientationTask
from wbosc.primitives.tasks.pose_task import PoseTask
from wbosc.primitives.tasks.position_task import PositionTask
from wbosc.primitives.tasks.posture_task import PostureTask
from wbosc.primitives.trajectories import FadeIn, Ramp, Sinusoid

Sample = tuple[np.ndarray, np.ndarray, np.ndarray]


def current_goal_vector(task: Task, robot: RobotModel) -> np.ndarray:
    """The task's current coordinates in its goal parameterisation."""
    if isinstance(task, OrientationTask):
        return pin.rpy.matrixToRpy(task.current(robot))
    if isinstance(task, PoseTask):
        placement = robot.frame_placement(task.frame)
        return np.concatenate([placement.translation, pin.rpy.matrixToRpy(placement.rotation)])
    return np.asarray(task.current(robot), dtype=float).copy()


def task_goal_vector(task: Task) -> np.ndarray:
    """The task's present goal in its goal parameterisation."""
    if isinstance(task, OrientationTask):
        return pin.rpy.matrixToRpy(task.goal)
    if isinstance(task, PoseTask):
        return np.concatenate([task.goal_position, pin.rpy.matrixToRpy(task.goal_rotation)])
    return np.asarray(task.goal, dtype=float).copy()


def point_goal(task: Task) -> np.ndarray | None:
    """The world point a task's goal is, when it is one (what a GUI shows and drags): the target
    of a CoM, position, gaze or object-position task, the position part of a pose; else None."""
    if isinstance(task, PoseTask):
        return task.goal_position
    if isinstance(task, (CoMTask, PositionTask, GazeTask, ObjectPositionTask)):
        return task.goal
    return None


def constant_vector(task: Task, value: object, robot: RobotModel) -> np.ndarray:
    """A constant goal value of the skill file as a goal vector of ``task``."""
    if isinstance(task, PostureTask):
        if value == "home":
            return robot.home_joint_positions()[task.indices]
        if isinstance(value, dict):
            vector = task_goal_vector(task)
            for joint, angle in value.items():
                vector[task.joints.index(joint)] = float(angle)
            return vector
    if isinstance(task, OrientationTask) and isinstance(value, dict):
        value = value["rpy"]
    if isinstance(task, PoseTask) and isinstance(value, dict):
        rpy = value.get("rpy", task_goal_vector(task)[3:])
        return np.concatenate([np.asarray(value["position"], float), np.asarray(rpy, float)])
    vector = np.asarray(value, dtype=float).reshape(-1)
    return vector


def apply_goal(task: Task, sample: Sample) -> None:
    """Set the task's goal (and feedforward, where meaningful) from a goal-vector sample."""
    value, velocity, acceleration = sample
    if isinstance(task, OrientationTask):
        task.set_goal(value)
        return
    if isinstance(task, PoseTask):
        task.set_goal(value[:3], value[3:6])
        return
    task.set_goal(value)
    if isinstance(task, CoMTask):
        task.set_feedforward(velocity[task.rows], acceleration[task.rows])
    elif not isinstance(task, GazeTask) and task.dim == value.shape[0]:
        task.set_feedforward(velocity, acceleration)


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


def _reference_vector(task: Task, position: np.ndarray, rotation: np.ndarray) -> np.ndarray:
    """A frame or object placement as a goal vector of ``task``.

    Points (CoM, position, gaze) take the position; an orientation task takes the rotation (as
    roll, pitch, yaw); a pose task takes both; an object-orientation task takes the reference's y
    axis (the direction of the hand-to-hand line, Eq 62)."""
    if isinstance(task, OrientationTask):
        return pin.rpy.matrixToRpy(rotation)
    if isinstance(task, ObjectOrientationTask):
        return rotation[:, 1].copy()
    if isinstance(task, PoseTask):
        return np.concatenate([position, pin.rpy.matrixToRpy(rotation)])
    return position


def _quaternion_matrix(quat_wxyz: np.ndarray) -> np.ndarray:
    w, x, y, z = (float(v) for v in quat_wxyz)
    return pin.Quaternion(w, x, y, z).normalized().toRotationMatrix()


def _point_vector(spec: GoalSpec, task: Task, robot: RobotModel, plant: Plant) -> Callable[[], np.ndarray]:
    """Reader of an end point (constant, frame or object) as a goal vector."""
    if isinstance(spec, ConstantGoal):
        vector = constant_vector(task, spec.value, robot)
        return lambda: vector
    if isinstance(spec, FrameGoal):
        placement = robot.frame_placement(spec.frame)
        vector = _reference_vector(task, placement.translation + _offset(spec), placement.rotation)
        return lambda: vector
    if isinstance(spec, ObjectGoal):
        offset = _offset(spec)

        def read() -> np.ndarray:
            position, quat = plant.object_pose(spec.object)
            return _reference_vector(task, position + offset, _quaternion_matrix(quat))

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
        return None if kept else _static(current_goal_vector(task, robot))
    if isinstance(spec, ConstantGoal):
        return _static(constant_vector(task, spec.value, robot))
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
            ramp = Ramp(current_goal_vector(task, robot), end, spec.duration)
        return GoalTrack(ramp.sample, moving=True, settles_at=spec.duration)
    if isinstance(spec, SinusoidGoal):
        center = current_goal_vector(task, robot) if spec.center is None else _point_vector(spec.center, task, robot, plant)()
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
