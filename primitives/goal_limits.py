"""Range checks of goals against the task and the robot, with the reason for a refusal.

A goal an operator sets live (:meth:`BehaviorRunner.set_task_goal
<wbosc.behaviors.runtime.runner.BehaviorRunner.set_task_goal>`, a teleoperated target) must be one the
robot can pursue without being thrown over, and the goals of a skill file are held to the same
checks before a run (``wbosc validate`` warns: :mod:`wbosc.behaviors.format.loading.reach_checks`):

* every point goal (CoM, position, pose position, gaze point, held object) lies in the
  workspace box of the robot description (``workspace.box``, world frame; live goals only);
* a frame's position goal lies within the robot's reach from each active contact: the length of
  the kinematic chain from the contact to the frame (an upper bound, from the model);
* with a reach lookup (:data:`ReachLookup`, the reach models of :mod:`wbosc.controller.reach`):
  a frame's position goal within :data:`REACH_TOLERANCE` of where the frame can be put with the
  stance contacts where they are, within the joint limits and balance, and a gaze target within
  :data:`GAZE_TOLERANCE` of a direction the gaze axis can be turned to (:func:`goal_misses`);
* a CoM goal lies at least :data:`COM_MARGIN` inside the support polygon (the convex hull of
  the active contacts: sole corners of flat contacts, centres of point contacts) and at a height
  in ``workspace.com_height``;
* a posture goal keeps every joint within its position limits;
* an orientation goal (roll, pitch, yaw; a pose's last three) lies in the ranges of those angles,
  and for a frame of the floating base (the pelvis) within :data:`MAX_ROOT_TILT` of upright and
  :data:`MAX_ROOT_YAW` of straight ahead: beyond, the legs cannot hold it with the feet flat.

Each message says by how much the goal misses.

A goal set live is not a step: :func:`ramp_duration` gives the minimum-jerk move to it that keeps
within :data:`GOAL_SPEED` and :data:`GOAL_ACCELERATION` (m/s, m/s² for points; rad/s, rad/s² for
angles).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Sequence

import numpy as np
import pinocchio as pin

from wbosc.controller.reach import BALANCE_MARGIN, ReachModel, Upright, reach_model
from wbosc.controller.robot_description import ContactSurface
from wbosc.controller.robot_model import RobotModel
from wbosc.controller.support_polygon import distance_outside
from wbosc.controller.support_polygon import support_points as placed_support_points
from wbosc.primitives.task import Task
from wbosc.primitives.tasks.com_task import CoMTask
from wbosc.primitives.tasks.gaze_task import GazeTask
from wbosc.primitives.tasks.orientation_task import OrientationTask
from wbosc.primitives.tasks.pose_task import PoseTask
from wbosc.primitives.tasks.position_task import PositionTask
from wbosc.primitives.tasks.posture_task import PostureTask

#: Slack of the chain-length, workspace and limit checks (m or rad).
TOLERANCE = 1e-3
#: How far a point goal may lie from the reach of its frame (m) before it is refused or warned about.
REACH_TOLERANCE = 0.01
#: How far (rad) the gaze axis may stay from its target's direction.
GAZE_TOLERANCE = math.radians(2.0)
#: How far inside the support polygon a CoM goal must lie (m): as far as every configuration of
#: the reach model keeps its centre of mass.
COM_MARGIN = BALANCE_MARGIN
#: How far inside the support polygon a CoM goal set live must lie (m): the CoM is driven there
#: while the robot stands (and the skill goes on). Measured on reach.yaml (G1 on flat feet, toes
#: 0.129 m ahead): ramped CoM goals at x = 0.085 and 0.09 m fell, 0.08 and 0.075 m stood.
LIVE_COM_MARGIN = 0.055

#: Tilt (roll, pitch, rad) and yaw an orientation goal of a floating-base frame may ask for.
MAX_ROOT_TILT = 0.3
MAX_ROOT_YAW = 0.8
#: Speed and acceleration limits of a live goal change, by kind of coordinate.
GOAL_SPEED = {"point": 0.15, "angle": 0.6}
GOAL_ACCELERATION = {"point": 0.6, "angle": 2.0}
#: Peak speed and acceleration of a minimum-jerk move of length d over T: 15/8 d/T and 10/√3 d/T².
_PEAK_SPEED, _PEAK_ACCELERATION = 15.0 / 8.0, 10.0 / math.sqrt(3.0)

#: The reach model of a frame in the present stance (None: the frame's reach is not checked).
ReachLookup = Callable[[str], "ReachModel | None"]


class GoalOutOfRange(ValueError):
    """An operator goal the robot cannot pursue; the message says why."""


def chain_length(robot: RobotModel, frame_a: str, frame_b: str) -> float:
    """An upper bound of the distance between two frames of the robot: the sum of the joint
    offsets on the kinematic path between them (whatever the joint angles)."""
    model = robot.model
    a, b = model.frames[robot.frame_id(frame_a)], model.frames[robot.frame_id(frame_b)]
    length = float(np.linalg.norm(a.placement.translation) + np.linalg.norm(b.placement.translation))
    ja, jb = a.parentJoint, b.parentJoint
    depth = _joint_depths(model)
    while ja != jb:
        if depth[ja] >= depth[jb]:
            length += float(np.linalg.norm(model.jointPlacements[ja].translation))
            ja = model.parents[ja]
        else:
            length += float(np.linalg.norm(model.jointPlacements[jb].translation))
            jb = model.parents[jb]
    return length


def _joint_depths(model: pin.Model) -> list[int]:
    depths = [0] * model.njoints
    for joint in range(1, model.njoints):
        depths[joint] = depths[model.parents[joint]] + 1
    return depths


def support_points(robot: RobotModel, contacts: Sequence[ContactSurface]) -> np.ndarray:
    """World x, y of the support of ``contacts`` as the robot stands now."""
    return placed_support_points(contacts, [robot.frame_placement(f"contact:{c.name}") for c in contacts])


def check_point(name: str, point: np.ndarray, robot: RobotModel) -> None:
    """A world point goal must lie in the robot's workspace box."""
    workspace = robot.robot.workspace
    outside = (point < workspace.low - TOLERANCE) | (point > workspace.high + TOLERANCE)
    if outside.any():
        axis = "xyz"[int(np.argmax(outside))]
        raise GoalOutOfRange(
            f"goal of '{name}' {_text(point)} is outside the workspace of robot '{robot.robot.name}' "
            f"({axis} in [{workspace.low['xyz'.index(axis)]:g}, {workspace.high['xyz'.index(axis)]:g}] m)")


def check_reach(name: str, frame: str, point: np.ndarray, robot: RobotModel,
                contacts: Sequence[ContactSurface]) -> None:
    """A frame's position goal must be within the kinematic reach from every active contact."""
    for contact in contacts:
        anchor = f"contact:{contact.name}"
        distance = float(np.linalg.norm(point - robot.frame_placement(anchor).translation))
        reach = chain_length(robot, anchor, frame)
        if distance > reach + TOLERANCE:
            raise GoalOutOfRange(
                f"goal of '{name}' {_text(point)} is {distance:.2f} m from contact '{contact.name}', beyond the "
                f"{reach:.2f} m the robot reaches from there")


def com_misses(name: str, point: np.ndarray, robot: RobotModel, contacts: Sequence[ContactSurface],
               margin: float = COM_MARGIN) -> list[str]:
    """Why a CoM goal cannot be held: a height outside ``workspace.com_height``, a point less than
    ``margin`` inside the support polygon of ``contacts`` (none: not checked)."""
    misses = []
    low, high = robot.robot.workspace.com_height
    if not low - TOLERANCE <= point[2] <= high + TOLERANCE:
        misses.append(f"CoM goal of '{name}' at height {point[2]:.3f} m is outside [{low:g}, {high:g}] m "
                      f"for robot '{robot.robot.name}'")
    if contacts:
        outside = distance_outside(point[:2], support_points(robot, contacts))
        if outside > -margin + TOLERANCE:
            where = (f"{outside:.3f} m outside the support polygon" if outside > 0 else
                     f"only {-outside:.3f} m inside the support polygon")
            misses.append(f"CoM goal of '{name}' {_text(point)} is {where} of {', '.join(c.name for c in contacts)} "
                          f"(keep it {margin:g} m inside): the robot would fall")
    return misses


def reach_misses(task: Task, point: np.ndarray, robot: RobotModel, reach: ReachLookup) -> list[str]:
    """Why a frame's position goal or a gaze target is out of reach (the reach model of the
    frame, ``reach(frame)``; its stance is where the stance contacts stand now)."""
    if isinstance(task, GazeTask):
        model = reach(task.frame)
        if model is None or model.empty:
            return []
        miss = model.gaze_miss(_at_home(model, robot, point), task.axis, GAZE_TOLERANCE)
        if miss.distance <= GAZE_TOLERANCE:
            return []
        return [f"gaze target of '{task.name}' {_text(point)} cannot be looked at within the joint limits: the gaze "
                f"axis of '{task.frame}' turns to {math.degrees(miss.distance):.1f}° of it at best "
                f"({_stance_text(model)})"]
    if isinstance(task, (PositionTask, PoseTask)):
        model = reach(task.frame)
        if model is None or model.empty:
            return []
        miss = model.point_miss(_at_home(model, robot, point), REACH_TOLERANCE)
        if miss.distance <= REACH_TOLERANCE:
            return []
        return [f"goal of '{task.name}' {_text(point)} is out of reach of '{task.frame}' by {miss.distance:.2f} m: "
                f"the nearest it gets is {_text(_from_home(model, robot, miss.closest))} ({_stance_text(model)})"]
    return []


def goal_misses(task: Task, point: np.ndarray, robot: RobotModel, contacts: Sequence[ContactSurface],
                reach: ReachLookup | None, com_margin: float = COM_MARGIN) -> list[str]:
    """Why the world point goal ``point`` of ``task`` cannot be reached, one message per reason
    (empty: it can): CoM goals against the support polygon of ``contacts`` and the CoM heights,
    frame and gaze goals against their reach models (with ``reach``). ``robot``: the robot as it
    stands when the goal applies (now for a live goal, at home before a run)."""
    if isinstance(task, CoMTask):
        return com_misses(task.name, controlled_point(task, point, robot), robot, contacts, com_margin)
    return reach_misses(task, point, robot, reach) if reach is not None else []


def controlled_point(task: Task, point: np.ndarray, robot: RobotModel) -> np.ndarray:
    """The point a task pursues: for a CoM task the axes it does not control stay where the CoM is."""
    return np.where(np.isin(np.arange(3), task.rows), point, robot.com()) if isinstance(task, CoMTask) else point


def state_reach(robot: RobotModel, contacts: Sequence[str], tasks_above: Iterable[Task]) -> ReachLookup:
    """The reach lookup of a task in a state: the reach models of frames with the state's
    ``contacts`` (those on the floor at home held), the root held upright when one of
    ``tasks_above`` (the tasks of higher priority) keeps it so (:func:`upright_root`). A model not
    in memory yet is loaded from disk or built on first use: preload before a servo loop asks."""
    upright = upright_root(tasks_above, robot)
    return lambda frame: reach_model(robot, frame, contacts, upright)


def upright_root(tasks_above: Iterable[Task], robot: RobotModel) -> Upright | None:
    """The orientation at which a task of higher priority holds a frame of the root body (an
    orientation task on the pelvis): a reach model then keeps the root from leaning."""
    for task in tasks_above:
        if isinstance(task, OrientationTask) and task.goal_set and \
                robot.model.frames[robot.frame_id(task.frame)].parentJoint == 1:  # 1: the free flyer
            return Upright(task.frame, task.goal.copy())
    return None


def _at_home(model: ReachModel, robot: RobotModel, point: np.ndarray) -> np.ndarray:
    """A world point as seen from the stance at home: moved by the inverse of the rigid motion
    of the first stance contact from home to where it is now (the identity while it has not moved)."""
    if not model.stance:
        return point
    now = robot.frame_placement(f"contact:{model.stance[0]}")
    return (model.held.placements[0] * now.inverse()).act(point)


def _from_home(model: ReachModel, robot: RobotModel, point: np.ndarray) -> np.ndarray:
    if not model.stance:
        return point
    now = robot.frame_placement(f"contact:{model.stance[0]}")
    return (now * model.held.placements[0].inverse()).act(point)


def _stance_text(model: ReachModel) -> str:
    standing = f"standing on {', '.join(model.stance)}" if model.stance else "with no stance"
    upright = [model.model.frames[frame].name for frame, hold in zip(model.held.frames, model.held.holds, strict=True)
               if hold == "orientation"]
    held = f", '{upright[0]}' held at its orientation goal" if upright else ""
    return f"{standing}{held}, within the joint limits and balance"


def check_posture(task: PostureTask, angles: np.ndarray, robot: RobotModel) -> None:
    """A posture goal must keep every joint within its position limits."""
    low, high = robot.lower_limits[task.indices], robot.upper_limits[task.indices]
    bad = np.flatnonzero((angles < low - TOLERANCE) | (angles > high + TOLERANCE))
    if bad.size:
        i = int(bad[0])
        raise GoalOutOfRange(f"posture goal of '{task.name}': {task.joints[i]} = {angles[i]:.3f} rad is outside its "
                             f"limits [{low[i]:.3f}, {high[i]:.3f}]")


def check_orientation(task: OrientationTask | PoseTask, rpy: np.ndarray, robot: RobotModel) -> None:
    """An orientation goal (roll, pitch, yaw) must lie in the angles' ranges, and for a frame of
    the floating base within :data:`MAX_ROOT_TILT` / :data:`MAX_ROOT_YAW`."""
    on_root = robot.model.frames[robot.frame_id(task.frame)].parentJoint == 1  # 1: the free flyer
    bounds = ((MAX_ROOT_TILT, MAX_ROOT_TILT, MAX_ROOT_YAW) if on_root else (math.pi, math.pi / 2, math.pi))
    for axis, value, bound in zip(("roll", "pitch", "yaw"), rpy, bounds, strict=True):
        if abs(value) > bound + TOLERANCE:
            where = f" for '{task.frame}', a frame of the floating base" if on_root else ""
            raise GoalOutOfRange(f"orientation goal of '{task.name}': {axis} = {value:.3g} rad is outside "
                                 f"[{-bound:.3g}, {bound:.3g}]{where}")


def ramp_duration(task: Task, start: np.ndarray, end: np.ndarray) -> float:
    """Seconds of the minimum-jerk move from goal vector ``start`` to ``end`` that keeps every
    coordinate within :data:`GOAL_SPEED` and :data:`GOAL_ACCELERATION` (a point goal's first
    three coordinates are metres, the others angles: rad), each moving the task's
    :meth:`~wbosc.primitives.task.Task.goal_displacement` (an orientation: the angle about each
    world axis of the shortest turn)."""
    distance = task.goal_displacement(start, end)
    kinds = ["point" if i < 3 and task.point_goal() is not None else "angle" for i in range(distance.size)]
    speed = np.array([GOAL_SPEED[k] for k in kinds])
    acceleration = np.array([GOAL_ACCELERATION[k] for k in kinds])
    return float(np.max(np.maximum(_PEAK_SPEED * distance / speed,
                                   np.sqrt(_PEAK_ACCELERATION * distance / acceleration)),
                        initial=0.0))


def check_goal(task: Task, point: np.ndarray | None, vector: np.ndarray, robot: RobotModel,
               contacts: Sequence[ContactSurface], reach: ReachLookup | None = None,
               com_margin: float = COM_MARGIN) -> None:
    """Raise :class:`GoalOutOfRange` unless ``task`` can pursue the goal ``vector`` (its goal
    parameterisation; ``point``: the world point of that goal, for point tasks). ``reach``: the
    reach models of the state's frames, for the finer reach and gaze checks (:func:`goal_misses`);
    ``com_margin``: how far inside the support polygon a CoM goal must be (live: :data:`LIVE_COM_MARGIN`)."""
    if isinstance(task, PostureTask):
        check_posture(task, vector, robot)
    if isinstance(task, OrientationTask):
        check_orientation(task, vector, robot)
    elif isinstance(task, PoseTask):
        check_orientation(task, vector[3:], robot)
    if point is None:
        return
    point = controlled_point(task, point, robot)
    check_point(task.name, point, robot)
    if isinstance(task, (PositionTask, PoseTask)):
        check_reach(task.name, task.frame, point, robot, contacts)
    for miss in goal_misses(task, point, robot, contacts, reach, com_margin):
        raise GoalOutOfRange(miss)


def _text(point: np.ndarray) -> str:
    return "[" + ", ".join(f"{v:.3g}" for v in point) + "]"
