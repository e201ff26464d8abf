"""Physics outcomes in MuJoCo under the WBOSC engine (real simulation, torque motors only)."""

from __future__ import annotations

import numpy as np
import pytest

from wbosc.behaviors.bench import run_benchmark
from wbosc.controller.mujoco_plant import MujocoPlant
from wbosc.controller.robot_description import load_robot
from wbosc.primitives.action_primitive import ActionPrimitive
from wbosc.primitives.servo import ServoLoop
from wbosc.primitives.tasks.com_task import CoMTask
from wbosc.primitives.tasks.orientation_task import OrientationTask
from wbosc.primitives.tasks.pose_task import PoseTask
from wbosc.primitives.tasks.posture_task import PostureTask
from wbosc.primitives.trajectories import Ramp

FEET = ("left_foot", "right_foot")


@pytest.fixture()
def loop() -> ServoLoop:
    plant = MujocoPlant(load_robot("g1"))
    plant.reset()
    return ServoLoop(plant)


def standing_primitive(loop: ServoLoop) -> tuple[ActionPrimitive, CoMTask]:
    robot = loop.robot
    com = CoMTask("com", kp=400.0)
    pelvis = OrientationTask("pelvis", frame="pelvis", kp=400.0)
    posture = PostureTask("posture", robot, kp=50.0)
    primitive = ActionPrimitive("stand", list(FEET), [[com], [pelvis]], posture)
    loop.hold_all(primitive)
    posture.set_goal(robot.home_joint_positions())
    return primitive, com


def feet_centre(loop: ServoLoop) -> np.ndarray:
    return np.mean([loop.robot.frame_placement(f"contact:{c}").translation for c in FEET], axis=0)


def test_quiet_standing_holds_com_within_a_tenth_of_a_millimetre(loop: ServoLoop) -> None:
    """The seed's quiet-standing figure: CoM error below 0.1 mm after settling, 10 s."""
    primitive, com = standing_primitive(loop)
    centre = feet_centre(loop)
    to_centre = Ramp(com.goal.copy(), np.array([centre[0], centre[1], com.goal[2]]), 1.0)
    errors = []
    for _ in range(10_000):
        position, velocity, acceleration = to_centre.sample(loop.time)
        com.set_goal(position)
        com.set_feedforward(velocity, acceleration)
        command = loop.tick(primitive)
        assert command.fault is None
        errors.append(np.linalg.norm(com.error))
    assert not loop.plant.fallen()
    settled = np.array(errors[2000:])
    assert settled.max() < 1e-4, f"max CoM error after settling {settled.max() * 1e3:.4f} mm"
    # both soles carry the robot, CoPs held at the sole centres by the internal-force controller
    forces = [c.normal_force for c in command.contacts]
    assert sum(forces) == pytest.approx(loop.robot.total_mass * 9.81, rel=0.02)
    for estimate in command.contacts:
        assert np.abs(estimate.cop_local).max() < 2e-3


def test_benchmark_scenario_meets_the_first_bars() -> None:
    """Measured: CoM error at most 0.157 mm while swaying, hand 0.0054 mm from its target."""
    result = run_benchmark(10.0)
    assert result["fell"] is False
    assert result["com_err_max_mm"] < 0.4
    assert result["hand_err_final_mm"] < 0.02


def test_without_internal_force_control_the_swaying_robot_falls() -> None:
    """NOTES.md: the CoP / internal-force term is part of standing, not an extra."""
    result = run_benchmark(5.0, regulate_internal_forces=False)
    assert result["fell"] is True


def test_contact_set_changes_between_ticks_single_support(loop: ServoLoop) -> None:
    """Unload the right foot (CoM 90 % of the way over the left sole: a contact cannot pull, so
    the foot keeps a light load), drop it from the contact set between two ticks, bring the CoM
    over the left sole and lift the right foot 4 cm."""
    primitive, com = standing_primitive(loop)
    left = loop.robot.frame_placement("contact:left_foot").translation.copy()
    start = com.goal.copy()
    mid = start + 0.9 * np.array([left[0] - start[0], left[1] - start[1], 0.0])
    shift = Ramp(start, mid, 4.0)
    for _ in range(4500):
        position, velocity, acceleration = shift.sample(loop.time)
        com.set_goal(position)
        com.set_feedforward(velocity, acceleration)
        command = loop.tick(primitive)
    right_share = command.contacts[1].normal_force / (loop.robot.total_mass * 9.81)
    assert 0.02 < right_share < 0.1
    foot = PoseTask("right_foot", frame="right_foot", kp=200.0)
    foot.hold(loop.robot)
    single = ActionPrimitive("single", ["left_foot"], [[com], [primitive.task("pelvis")], [foot]], primitive.posture)
    over = Ramp(mid, np.array([left[0], left[1], start[2]]), 1.0)
    lift = Ramp(foot.goal_position.copy(), foot.goal_position + np.array([0.0, 0.0, 0.04]), 1.0)
    t0 = loop.time
    for _ in range(3000):
        t = loop.time - t0
        position, velocity, acceleration = over.sample(t)
        com.set_goal(position)
        com.set_feedforward(velocity, acceleration)
        position, velocity, acceleration = lift.sample(t - 1.0)
        foot.set_goal(position)
        foot.set_feedforward(np.r_[velocity, 0, 0, 0], np.r_[acceleration, 0, 0, 0])
        command = loop.tick(single)
        assert command.fault is None
        assert command.contacts[0].cop_inside
    assert not loop.plant.fallen()
    assert [c.name for c in command.contacts] == ["left_foot"]
    height = loop.robot.frame_placement("contact:right_foot").translation[2]
    assert height == pytest.approx(lift.end[2], abs=1e-3)
    assert np.linalg.norm(com.error) < 1e-3
    assert command.contacts[0].normal_force == pytest.approx(loop.robot.total_mass * 9.81, rel=0.02)


def test_saturation_and_non_finite_commands_are_reported_not_sent(loop: ServoLoop) -> None:
    primitive, com = standing_primitive(loop)
    loop.tick(primitive)
    com.set_goal(com.goal + np.array([0.0, 0.0, 5.0]))  # absurd goal: torques hit the limits
    command = loop.control(primitive)
    assert command.saturated.any()
    assert np.all(np.abs(command.torques) <= loop.robot.effort_limits + 1e-12)
    safe = command.torques.copy()
    com.set_goal([np.nan, 0.0, 0.0])
    command = loop.control(primitive)
    assert command.fault == "non-finite torques"
    assert np.all(np.isfinite(command.torques))
    assert np.array_equal(command.torques, safe)  # the last safe command, not NaN
