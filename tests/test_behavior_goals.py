"""Operator goal edits: a pose keeps its orientation, a wrong goal changes nothing."""

from __future__ import annotations

import numpy as np
import pytest

from wbosc.behaviors.goals import point_goal, task_goal_vector
from wbosc.behaviors.loader import load_skill
from wbosc.behaviors.runner import BehaviorRunner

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
    before = task_goal_vector(hand)
    runner.set_task_goal("hand", before[:3] + [0.05, 0.0, 0.02])
    after = task_goal_vector(hand)
    assert np.allclose(after[:3], before[:3] + [0.05, 0.0, 0.02])
    assert np.allclose(after[3:], before[3:])
    assert np.allclose(point_goal(hand), after[:3])


def test_a_goal_of_the_wrong_size_is_rejected_before_anything_changes(runner: BehaviorRunner) -> None:
    hand, com = runner.task("hand"), runner.task("com")
    hand_before, com_before = task_goal_vector(hand), task_goal_vector(com)
    with pytest.raises(ValueError, match="takes 6 values, got 2"):
        runner.set_task_goal("hand", [0.1, 0.2])
    with pytest.raises(ValueError, match="takes 3 values, got 4"):
        runner.set_task_goal("com", [0.0, 0.0, 0.7, 1.0])
    with pytest.raises(ValueError, match="has no goal"):
        runner.set_task_goal("limits", [0.0, 0.0, 0.0])
    assert np.array_equal(task_goal_vector(hand), hand_before)
    assert np.array_equal(task_goal_vector(com), com_before)


def test_point_goals_are_points(runner: BehaviorRunner) -> None:
    assert point_goal(runner.task("com")) is runner.task("com").goal
    assert point_goal(runner.task("pelvis")) is None  # an orientation is not a point
    assert point_goal(runner.task("limits")) is None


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
      - {name: object, type: object_position, goal: {object: marker}}
      - {name: object_ori, type: object_orientation, goal: {object: marker}}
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
    np.testing.assert_allclose(point_goal(runner.task("object")), [0.3, 0.0, 0.92], atol=1e-9)
