"""Task types by name. Adding a task type = one module in ``primitives/tasks`` + one line here."""

from __future__ import annotations

from wbosc.primitives.task import Task
from wbosc.primitives.tasks.com_task import CoMTask
from wbosc.primitives.tasks.dual_hand_tension_task import DualHandTensionTask
from wbosc.primitives.tasks.object_orientation_task import ObjectOrientationTask
from wbosc.primitives.tasks.object_position_task import ObjectPositionTask
from wbosc.primitives.tasks.joint_limits_task import JointLimitsTask
from wbosc.primitives.tasks.obstacle_task import ObstacleTask
from wbosc.primitives.tasks.self_collision_task import SelfCollisionTask
from wbosc.primitives.tasks.gaze_task import GazeTask
from wbosc.primitives.tasks.orientation_task import OrientationTask
from wbosc.primitives.tasks.pose_task import PoseTask
from wbosc.primitives.tasks.position_task import PositionTask
from wbosc.primitives.tasks.posture_task import PostureTask

TASK_TYPES: dict[str, type[Task]] = {
    cls.TYPE: cls
    for cls in (CoMTask, PositionTask, OrientationTask, PoseTask, GazeTask, PostureTask)
}
TASK_TYPES.update({cls.TYPE: cls for cls in (JointLimitsTask, ObstacleTask, SelfCollisionTask)})
TASK_TYPES.update({cls.TYPE: cls for cls in (ObjectPositionTask, ObjectOrientationTask, DualHandTensionTask)})
