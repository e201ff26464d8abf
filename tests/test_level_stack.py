"""A primitive's kept stack of task rows (``LevelStack``, ``Task.evaluate_into``) against levels
built each tick from every task's ``evaluate`` (``ActionPrimitive.evaluate_levels``): the same
rows and the same torques from the engine, on the real G1 model, at states a moving robot passes."""

from __future__ import annotations

import numpy as np
import pytest
from robot_states import random_state

from wbosc.controller.engine import WholeBodyController
from wbosc.controller.robot_model import RobotModel
from wbosc.controller.stack_layout import LevelStack
from wbosc.primitives.action_primitive import ActionPrimitive
from wbosc.primitives.tasks.com_task import CoMTask
from wbosc.primitives.tasks.distance_task import RobotSphere
from wbosc.primitives.tasks.dual_hand_tension_task import DualHandTensionTask
from wbosc.primitives.tasks.gaze_task import GazeTask
from wbosc.primitives.tasks.joint_limits_task import JointLimitsTask
from wbosc.primitives.tasks.obstacle_task import ObstacleTask
from wbosc.primitives.tasks.orientation_task import OrientationTask
from wbosc.primitives.tasks.position_task import PositionTask
from wbosc.primitives.tasks.posture_task import PostureTask

FEET = ["left_foot", "right_foot"]


def primitive(robot: RobotModel, extra_level: list | None = None) -> ActionPrimitive:
    """The bench's tasks, with CoM and hand sharing the first level (a level of two tasks) and a
    velocity cap on the gaze."""
    levels = [[CoMTask("com", kp=400.0), PositionTask("hand", frame="right_hand", kp=300.0)],
              [OrientationTask("pelvis", frame="pelvis", kp=400.0)],
              [GazeTask("gaze", frame="head", axis=robot.robot.gaze_axis, kp=100.0, max_velocity=1.0)]]
    return ActionPrimitive("stacked", FEET, levels + ([extra_level] if extra_level else []),
                           PostureTask("posture", robot, kp=50.0))


def moved_goals(robot: RobotModel, prim: ActionPrimitive, rng: np.random.Generator) -> None:
    for task in prim.tasks():
        task.hold(robot)
        if not task.HAS_GOAL:
            continue
        goal = task.goal_vector() + rng.normal(scale=0.05, size=task.goal_size)
        task.set_goal_vector(goal, rng.normal(size=task.goal_size), rng.normal(size=task.goal_size))


def test_the_kept_stack_gives_the_rows_and_torques_of_levels_built_each_tick(robot: RobotModel) -> None:
    rng = np.random.default_rng(11)
    prim = primitive(robot)
    stacked_engine, listed_engine = WholeBodyController(robot), WholeBodyController(robot)
    for _ in range(3):  # the stack is rewritten at each new state: nothing of the last tick stays
        robot.update(*random_state(robot, rng))
        moved_goals(robot, prim, rng)
        stack, posture = prim.evaluate(robot)
        assert isinstance(stack, LevelStack)
        assert [level.name for level in stack.levels] == ["com+hand", "pelvis", "gaze"]
        assert prim.active_levels == [0, 1, 2]
        levels, listed_posture = prim.evaluate_levels(robot)
        arrays = stack.arrays  # the kept rows against the listed levels' rows, stacked here
        for got, field in ((arrays.jacobian, "jacobian"), (arrays.drift, "drift"), (arrays.reference, "reference")):
            np.testing.assert_array_equal(got, np.concatenate([getattr(level, field) for level in levels]))
        np.testing.assert_array_equal(arrays.level_ends, np.cumsum([level.jacobian.shape[0] for level in levels]))
        np.testing.assert_array_equal(arrays.force_control, [level.force_control for level in levels])
        np.testing.assert_array_equal(posture, listed_posture)
        from_stack = stacked_engine.compute(stack, posture, FEET, prim.internal)
        from_list = listed_engine.compute(levels, listed_posture, FEET, prim.internal)
        assert from_stack.fault is None
        np.testing.assert_array_equal(from_stack.raw_torques, from_list.raw_torques)
        kappas = [r.condition_number for r in from_list.levels]
        assert from_stack.condition_numbers == kappas  # read from the recursion, before ``levels`` is built
        assert [r.condition_number for r in from_stack.levels] == kappas


def test_a_level_whose_rows_vary_is_stacked_each_tick_only_while_it_has_rows(robot: RobotModel) -> None:
    """A joint-limit level (rows only for locked joints) at the top: with a joint locked the levels
    are built that tick; with none, the kept stack of the other levels is used, and gives the
    torques of the same primitive without the limits."""
    def limited() -> ActionPrimitive:
        prim = primitive(robot)
        return ActionPrimitive("limited", FEET, [[JointLimitsTask("limits", robot)], *prim.levels], prim.posture)

    robot.update(*random_state(robot, np.random.default_rng(12)))  # random joints: some sit near a limit
    with_limits = limited()
    for task in with_limits.tasks():
        task.hold(robot)
    levels, _ = with_limits.evaluate(robot)
    assert isinstance(levels, list) and levels[0].name == "limits" and with_limits.active_levels[0] == 0
    robot.update(pin_home(robot), np.zeros(robot.nv))
    with_limits, plain = limited(), primitive(robot)
    for prim in (with_limits, plain):
        moved_goals(robot, prim, np.random.default_rng(3))
    stack, posture = with_limits.evaluate(robot)
    assert isinstance(stack, LevelStack) and with_limits.active_levels == [1, 2, 3]
    stack_plain, posture_plain = plain.evaluate(robot)
    limited = WholeBodyController(robot).compute(stack, posture, FEET, with_limits.internal)
    unlimited = WholeBodyController(robot).compute(stack_plain, posture_plain, FEET, plain.internal)
    np.testing.assert_array_equal(limited.raw_torques, unlimited.raw_torques)


def pin_home(robot: RobotModel) -> np.ndarray:
    """The home posture as a Pinocchio configuration (every joint clear of its limits on the G1)."""
    q = robot.q.copy()
    q[7:] = robot.home_joint_positions()
    return q


def test_a_level_mixing_force_and_motion_control_is_refused_at_construction() -> None:
    tension = DualHandTensionTask("tension", right="right_hand", left="left_hand")
    with pytest.raises(ValueError, match="level 0 mixes force- and motion-controlled tasks"):
        ActionPrimitive("mixed", FEET, [[CoMTask("com"), tension]])


def test_a_level_mixing_a_repulsion_task_and_an_ordinary_task_is_refused_at_construction() -> None:
    """Refused when the primitive is made, not when the obstacle first comes near (its row appears
    then: the refusal used to come mid-run, from the tick)."""
    obstacle = ObstacleTask("keep_off", [RobotSphere("right_hand", np.zeros(3), 0.06)], obstacle_object="ball")
    with pytest.raises(ValueError, match="level 1 mixes one-sided \\(repulsion\\) and ordinary tasks"):
        ActionPrimitive("mixed", FEET, [[CoMTask("com")], [obstacle, PositionTask("hand", frame="right_hand")]])
