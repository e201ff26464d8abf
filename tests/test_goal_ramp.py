"""Live goal changes on the real MuJoCo plant: a ramp limited in speed and acceleration (never a
step), CoM goals with a margin the robot really keeps its balance with, orientation goals within
what the robot can hold. The step that toppled the robot (reach.yaml, CoM x = 0.12 m) is refused;
one within the margin is reached standing."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from wbosc.behaviors.format.loader import load_skill
from wbosc.behaviors.runtime.runner import BehaviorRunner
from wbosc.primitives.goal_limits import GOAL_ACCELERATION, GOAL_SPEED, GoalOutOfRange

REACH = Path(__file__).resolve().parents[1] / "yaml_skills" / "reach.yaml"


@pytest.fixture(scope="module")
def runner() -> BehaviorRunner:
    runner = BehaviorRunner(load_skill(REACH))
    for _ in range(int(0.3 / runner.dt)):
        runner.tick()
    return runner


def test_the_com_step_that_toppled_the_robot_is_refused_and_a_safe_one_is_ramped_standing(runner):
    com = runner.task("com").goal_vector().copy()
    with pytest.raises(GoalOutOfRange, match="inside the support polygon"):
        runner.set_task_goal("com", [0.12, com[1], com[2]])
    assert np.allclose(runner.task("com").goal_vector(), com)  # nothing changed
    target = np.array([0.07, com[1], com[2]])
    runner.set_task_goal("com", target)
    goals = [runner.task("com").goal_vector()[0]]
    for _ in range(int(2.5 / runner.dt)):
        runner.tick()
        goals.append(runner.task("com").goal_vector()[0])
    speeds = np.diff(goals) / runner.dt
    accelerations = np.diff(speeds) / runner.dt
    assert (speeds.max() <= GOAL_SPEED["point"] * 1.001
            and np.abs(accelerations).max() <= GOAL_ACCELERATION["point"] * 1.01)
    assert goals[1] - goals[0] < 1e-4  # not a step: the first tick moves the goal by less than 0.1 mm
    assert goals[-1] == pytest.approx(0.07, abs=1e-9)
    # measured on the plant: still up, on both feet, the CoM where it was sent
    assert not runner.plant.fallen() and runner.trip is None
    assert all(force > 50.0 for name, force in runner.measured_contact_forces().items() if name.endswith("foot"))
    assert runner.robot.com()[0] == pytest.approx(0.07, abs=0.01)


def test_orientation_goals_are_range_checked(runner):
    with pytest.raises(GoalOutOfRange, match=r"roll = 100 rad is outside \[-0.3, 0.3\] for 'pelvis'"):
        runner.set_task_goal("pelvis", [100.0, 0.0, 0.0])
    with pytest.raises(GoalOutOfRange, match="yaw"):
        runner.set_task_goal("pelvis", [0.0, 0.0, 1.5])
    runner.set_task_goal("pelvis", [0.0, 0.1, 0.0])  # a 0.1 rad lean is fine
