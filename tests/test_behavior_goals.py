"""Goals owned by tasks: every task type's goal API, operator goal edits (a pose keeps its
orientation, a wrong goal changes nothing), and no task tracks a goal nobody set."""

from __future__ import annotations

import numpy as np
import pytest
from robot_states import random_state

from wbosc.behaviors.format.loader import load_skill
from wbosc.behaviors.runtime.runner import BehaviorRunner
from wbosc.controller.robot_model import RobotModel
from wbosc.primitives.registry import TASK_TYPES
from wbosc.primitives.task import GoalNotSetError
from wbosc.primitives.tasks.position_task import PositionTask

SKILL = """\
name: goals
robot: g1
initial_state: stand
states:
  stand:
    contacts: [left_foot, right_foot]
    tasks:
      - {name: limits, type: joint_limits, joints: ["right_*_joint"]}
      - {name: com, type: com, kp: 400.0}
      - {name: hand, type: pose, frame: right_hand, kp: 100.0}
      - {name: pelvis, type: orientation, frame: pelvis, goal: [0, 0, 0], kp: 400.0}
    posture: {goal: home, kp: 50.0}
"""


@pytest.fixture(scope="module")
def runner(tmp_path_factory) -> BehaviorRunner:
    path = tmp_path_factory.mktemp("goals") / "goals.yaml"
    path.write_text(SKILL)
    return BehaviorRunner(load_skill(path))


def test_a_point_moves_a_pose_goal_and_keeps_its_orientation(runner: BehaviorRunner) -> None:
    hand = runner.task("hand")
    before = hand.goal_vector()
    runner.set_task_goal("hand", before[:3] + [0.05, 0.0, 0.02])
    for _ in range(int(1.0 / runner.dt)):  # the goal ramps there (goal_limits.ramp_duration: 0.7 s)
        runner.tick()
    after = hand.goal_vector()
    assert np.allclose(after[:3], before[:3] + [0.05, 0.0, 0.02])
    assert np.allclose(after[3:], before[3:])
    assert np.allclose(hand.point_goal(), after[:3])


def test_a_goal_of_the_wrong_size_is_rejected_before_anything_changes(runner: BehaviorRunner) -> None:
    hand, com = runner.task("hand"), runner.task("com")
    hand_before, com_before = hand.goal_vector(), com.goal_vector()
    with pytest.raises(ValueError, match="takes 6 values, got 2"):
        runner.set_task_goal("hand", [0.1, 0.2])
    with pytest.raises(ValueError, match="takes 3 values, got 4"):
        runner.set_task_goal("com", [0.0, 0.0, 0.7, 1.0])
    with pytest.raises(ValueError, match="has no goal"):
        runner.set_task_goal("limits", [0.0, 0.0, 0.0])
    assert np.array_equal(hand.goal_vector(), hand_before)
    assert np.array_equal(com.goal_vector(), com_before)


def test_point_goals_are_points(runner: BehaviorRunner) -> None:
    assert runner.task("com").point_goal() is runner.task("com").goal
    assert runner.task("pelvis").point_goal() is None  # an orientation is not a point
    assert runner.task("limits").point_goal() is None


#: Values of the required configuration keys that are not frames.
REQUIRED_VALUES = {"axis": [0.0, 0.0, -1.0]}


def _minimal(task_type: str, robot: RobotModel):
    """A task of ``task_type`` from its required configuration keys (frames: the right hand)."""
    cls = TASK_TYPES[task_type]
    config = {key: REQUIRED_VALUES.get(key, "right_hand") for key in cls.CONFIG_SCHEMA["required"]}
    return cls.from_config("t", config, robot)


@pytest.mark.parametrize("task_type", sorted(t for t, cls in TASK_TYPES.items() if cls.HAS_GOAL))
def test_every_task_type_owns_a_consistent_goal(robot: RobotModel, task_type: str) -> None:
    """Holding sets the goal to the current value; the goal vector has the declared size, round
    trips through set_goal_vector, and is a world point exactly when the type says so."""
    robot.update(*random_state(robot, np.random.default_rng(3)))
    task = _minimal(task_type, robot)
    task.hold(robot)
    goal = task.goal_vector()
    assert goal.shape == (task.goal_size,) and task.goal_size > 0
    assert np.allclose(goal, task.current_value(robot), atol=1e-12)
    shifted = goal + 0.01
    task.set_goal_vector(shifted, np.zeros_like(shifted), np.zeros_like(shifted))
    assert np.allclose(task.goal_vector(), shifted if task_type != "object_orientation" else
                       shifted / np.linalg.norm(shifted), atol=1e-12)  # a direction is normalised
    point = task.point_goal()
    assert (point is not None) == task.GOAL_IS_POINT
    if point is not None:
        assert np.allclose(point, shifted[:3])
    task.evaluate(robot)


def test_a_task_without_a_goal_refuses_to_run(robot: RobotModel) -> None:
    hand = PositionTask("hand", frame="right_hand")
    with pytest.raises(GoalNotSetError, match="task 'hand' \\(position\\) has no goal"):
        hand.evaluate(robot)
    hand.set_goal([0.3, -0.2, 0.9])
    assert hand.evaluate(robot).reference.shape == (3,)


def test_posture_goals_name_joints_or_home(robot: RobotModel) -> None:
    posture = TASK_TYPES["posture"].from_config("p", {"joints": ["left_knee_joint", "right_knee_joint"]}, robot)
    assert np.allclose(posture.goal_from_value("home", robot), [0.5, 0.5])
    assert np.allclose(posture.goal_from_value({"right_knee_joint": 1.0}, robot), [0.5, 1.0])


MARKER_SKILL = """\
name: marker_goal
robot: g1
scene:
  - {name: marker, shape: box, size: [0.01, 0.2, 0.01], position: [0.3, 0.0, 0.9], rpy: [0.0, 0.0, 0.3],
     mobility: mocap, teleop: true, collide: false}
initial_state: hold
states:
  hold:
    contacts: [left_foot, right_foot]
    tasks:
      - {name: com, type: com, kp: 400.0}
      - {name: object, type: object_position, goal: {object: marker, follow: true}}
      - {name: object_ori, type: object_orientation, goal: {object: marker, follow: true}}
    posture: {goal: home, kp: 50.0}
"""


def test_an_object_gives_the_hand_line_its_y_axis_and_follows_teleop(tmp_path) -> None:
    path = tmp_path / "marker_goal.yaml"
    path.write_text(MARKER_SKILL)
    runner = BehaviorRunner(load_skill(path))
    line = runner.task("object_ori")
    np.testing.assert_allclose(line.goal, [-np.sin(0.3), np.cos(0.3), 0.0], atol=1e-9)
    runner.teleop_move("marker", [0.0, 0.0, 0.02], 0.1)  # as a teleop key does
    for _ in range(2):  # the simulation moves the marker in the first step; goals read it in the next
        runner.tick()
    np.testing.assert_allclose(line.goal, [-np.sin(0.4), np.cos(0.4), 0.0], atol=1e-9)
    np.testing.assert_allclose(runner.task("object").point_goal(), [0.3, 0.0, 0.92], atol=1e-9)
