"""Range checks of operator goals against the task and the robot, with the reason for a refusal.

A goal an operator sets live (:meth:`BehaviorRunner.set_task_goal
<wbosc.behaviors.runtime.runner.BehaviorRunner.set_task_goal>`, a teleoperated target) must be one the
robot can pursue without being thrown over:

* every point goal (CoM, position, pose position, gaze point, held object) lies in the
  workspace box of the robot description (``workspace.box``, world frame);
* a frame's position goal lies within the robot's reach from each active contact: the length of
  the kinematic chain from the contact to the frame (an upper bound, from the model);
* a CoM goal lies above the support polygon (the convex hull of the active contacts: sole
  corners of flat contacts, centres of point contacts) and at a height in
  ``workspace.com_height``;
* a posture goal keeps every joint within its position limits.

Goals in the skill file are the author's and are not checked here.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pinocchio as pin
from scipy.spatial import ConvexHull, QhullError

from wbosc.controller.robot_description import ContactSurface
from wbosc.controller.robot_model import RobotModel
from wbosc.primitives.task import Task
from wbosc.primitives.tasks.com_task import CoMTask
from wbosc.primitives.tasks.pose_task import PoseTask
from wbosc.primitives.tasks.position_task import PositionTask
from wbosc.primitives.tasks.posture_task import PostureTask

#: Slack of the reach and support checks (m).
TOLERANCE = 1e-3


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
    """World x, y of the support: sole corners of flat contacts, centres of point contacts."""
    points = []
    for contact in contacts:
        placement = robot.frame_placement(f"contact:{contact.name}")
        if contact.kind == "flat" and contact.size is not None:
            for sx in (-0.5, 0.5):
                for sy in (-0.5, 0.5):
                    corner = np.array([sx * contact.size[0], sy * contact.size[1], 0.0])
                    points.append((placement.translation + placement.rotation @ corner)[:2])
        else:
            points.append(placement.translation[:2])
    return np.array(points)


def in_polygon(point: np.ndarray, points: np.ndarray) -> float:
    """Signed distance (m) of a 2-D point outside the convex hull of ``points`` (<= 0: inside)."""
    try:
        hull = ConvexHull(points)
    except (QhullError, ValueError):  # fewer than three, or collinear, support points
        return float(np.min(np.linalg.norm(points - point, axis=1))) if len(points) else np.inf
    return float(np.max(hull.equations[:, :2] @ point + hull.equations[:, 2]))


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


def check_com(name: str, point: np.ndarray, robot: RobotModel, contacts: Sequence[ContactSurface]) -> None:
    """A CoM goal must lie over the support polygon of the active contacts, at a workspace height."""
    low, high = robot.robot.workspace.com_height
    if not low - TOLERANCE <= point[2] <= high + TOLERANCE:
        raise GoalOutOfRange(f"CoM goal of '{name}' at height {point[2]:.3f} m is outside [{low:g}, {high:g}] m "
                             f"for robot '{robot.robot.name}'")
    if contacts:
        outside = in_polygon(point[:2], support_points(robot, contacts))
        if outside > TOLERANCE:
            raise GoalOutOfRange(
                f"CoM goal of '{name}' {_text(point)} is {outside:.3f} m outside the support polygon of "
                f"{', '.join(c.name for c in contacts)}: the robot would fall")


def check_posture(task: PostureTask, angles: np.ndarray, robot: RobotModel) -> None:
    """A posture goal must keep every joint within its position limits."""
    low, high = robot.lower_limits[task.indices], robot.upper_limits[task.indices]
    bad = np.flatnonzero((angles < low - TOLERANCE) | (angles > high + TOLERANCE))
    if bad.size:
        i = int(bad[0])
        raise GoalOutOfRange(f"posture goal of '{task.name}': {task.joints[i]} = {angles[i]:.3f} rad is outside its "
                             f"limits [{low[i]:.3f}, {high[i]:.3f}]")


def check_goal(task: Task, point: np.ndarray | None, vector: np.ndarray, robot: RobotModel,
               contacts: Sequence[ContactSurface]) -> None:
    """Raise :class:`GoalOutOfRange` unless ``task`` can pursue the goal ``vector`` (its goal
    parameterisation; ``point``: the world point of that goal, for point tasks)."""
    if isinstance(task, PostureTask):
        check_posture(task, vector, robot)
    if point is None:
        return
    if isinstance(task, CoMTask):  # axes the task does not control stay where the CoM is
        point = np.where(np.isin(np.arange(3), task.rows), point, robot.com())
    check_point(task.name, point, robot)
    if isinstance(task, CoMTask):
        check_com(task.name, point, robot, contacts)
    elif isinstance(task, (PositionTask, PoseTask)):
        check_reach(task.name, task.frame, point, robot, contacts)


def _text(point: np.ndarray) -> str:
    return "[" + ", ".join(f"{v:.3g}" for v in point) + "]"
