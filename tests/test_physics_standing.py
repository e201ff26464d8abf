"""Physics outcomes in MuJoCo under the WBOSC engine (real simulation, torque motors only)."""

from __future__ import annotations

import numpy as np
import pytest

from wbosc.behaviors.tools.bench import run_benchmark
from wbosc.controller.internal_forces import InternalForceReference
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


def sensed_soles(loop: ServoLoop) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """Per foot, what MuJoCo's contacts apply (not the controller's estimate): world wrench at the
    sole anchor, and force and moment in the sole frame (z along the normal, Eq 22)."""
    anchors = [loop.robot.frame_placement(f"contact:{c}") for c in FEET]
    bodies = [loop.robot.robot.contacts[c].body for c in FEET]
    wrenches = loop.plant.contact_wrenches(bodies, [a.translation for a in anchors])
    return [(w, a.rotation.T @ w[:3], a.rotation.T @ w[3:]) for w, a in zip(wrenches, anchors)]


def sensed_cop(force: np.ndarray, moment: np.ndarray) -> np.ndarray:
    """CoP offset from the anchor in the sole frame (Eq 16-17)."""
    return np.array([-moment[1], moment[0]]) / force[2]


def test_quiet_standing_holds_com_within_a_tenth_of_a_millimetre(loop: ServoLoop) -> None:
    """The seed's quiet-standing figure (CoM error below 0.1 mm after settling), 10 s, measured:
    CoM error 2e-11 m after 2 s; in MuJoCo's contacts the soles carry the weight to 1e-9, the CoPs
    sit 1.7 µm from the sole centres, normal moments 4e-10 N m, and the controller's Eq 6 estimate
    matches the sensed wrenches to 4e-7 N (3e-8 N m)."""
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
    assert settled.max() < 2e-10, f"max CoM error after settling {settled.max() * 1e3:.3g} mm"
    sensed = sensed_soles(loop)
    assert sum(force[2] for _, force, _ in sensed) == pytest.approx(loop.robot.total_mass * 9.81, rel=1e-7)
    for (wrench, force, moment), estimate in zip(sensed, command.contacts):
        assert np.abs(sensed_cop(force, moment)).max() < 1e-5  # CoPs held at the sole centres
        assert abs(moment[2]) < 5e-9
        assert np.abs(estimate.wrench_world[:3] - wrench[:3]).max() < 2e-6  # Eq 6 = what the plant feels
        assert np.abs(estimate.wrench_world[3:] - wrench[3:]).max() < 2e-7


def test_cop_and_normal_moment_targets_are_met_in_mujoco(loop: ServoLoop) -> None:
    """Internal-force control (Eq 51-57) of CoPs and normal moments, measured on MuJoCo's
    contacts while the CoM moves 2 cm sideways (the load moves from sole to sole). Measured from
    1.2 s on: CoP within 0.084 mm of its target, normal moments within 2.6e-4 N m, Eq 6 within
    0.057 of the sensed wrenches. (With the CoP reference taken at the normal forces before the
    internal-force torques, issue 8, the CoP error was 1.15 mm.)"""
    primitive, com = standing_primitive(loop)
    targets = {"left_foot": (0.0, 0.01), "right_foot": (0.0, -0.008)}  # the x CoP stays under the CoM
    moments = {"left_foot": 0.3, "right_foot": -0.3}  # no net yaw moment
    primitive.internal = InternalForceReference(cop=targets, normal_moments=moments)
    centre = feet_centre(loop)
    middle = np.array([centre[0], centre[1], com.goal[2]])
    to_centre, sideways = Ramp(com.goal.copy(), middle, 1.0), Ramp(middle, middle + [0.0, 0.02, 0.0], 1.0)
    cop_error, moment_error, estimate_error = 0.0, 0.0, 0.0
    while loop.time < 2.5:
        t = loop.time
        position, velocity, acceleration = to_centre.sample(t) if t < 1.0 else sideways.sample(t - 1.0)
        com.set_goal(position)
        com.set_feedforward(velocity, acceleration)
        command = loop.tick(primitive)
        if loop.time < 1.2:
            continue
        for name, (wrench, force, moment), estimate in zip(FEET, sensed_soles(loop), command.contacts):
            cop_error = max(cop_error, np.abs(sensed_cop(force, moment) - targets[name]).max())
            moment_error = max(moment_error, abs(moment[2] - moments[name]))
            estimate_error = max(estimate_error, np.abs(estimate.wrench_world - wrench).max())
    assert not loop.plant.fallen()
    assert cop_error < 2.5e-4 and moment_error < 1e-3 and estimate_error < 0.2, \
        (cop_error, moment_error, estimate_error)


def test_benchmark_scenario_meets_the_first_bars() -> None:
    """Measured: CoM error at most 0.157 mm while swaying, hand 0.0054 mm from its target."""
    result = run_benchmark(10.0)
    assert result["fell"] is False
    assert result["com_err_max_mm"] < 0.4
    assert result["hand_err_final_mm"] < 0.02
    assert result["tick_p99_ratio"] == result["tick_us_p99"] / result["tick_us_median"]
    # the fixed work is calibrated to the median tick (p99 / median >= 1 holds for any timings, so
    # the ratio itself is not what is checked): a factor of 4 either way is far beyond the noise
    assert result["tick_us_median"] / 4 < result["fixed_work_us_median"] < result["tick_us_median"] * 4, result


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
    right_share = sensed_soles(loop)[1][1][2] / (loop.robot.total_mass * 9.81)  # what MuJoCo's contacts carry
    assert 0.04 < right_share < 0.06  # measured 0.0497 (the CoM 90 % of the way: 5 %)
    foot = PoseTask("right_foot", frame="right_foot", kp=200.0)
    foot.hold(loop.robot)
    single = ActionPrimitive("single", ["left_foot"], [[com], [primitive.task("pelvis")], [foot]], primitive.posture)
    over = Ramp(mid, np.array([left[0], left[1], start[2]]), 1.0)
    lift = Ramp(foot.goal_position.copy(), foot.goal_position + np.array([0.0, 0.0, 0.04]), 1.0)
    half_sole = 0.5 * loop.robot.robot.contacts["left_foot"].size
    cop_margin = np.inf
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
        _, force, moment = sensed_soles(loop)[0]
        cop_margin = min(cop_margin, np.min(half_sole - np.abs(sensed_cop(force, moment))))  # Eq 30, sensed
    assert not loop.plant.fallen()
    assert cop_margin > 0.003  # measured: the sensed CoP stays 6.4 mm inside the sole edges
    assert [c.name for c in command.contacts] == ["left_foot"]
    # measured at the end: foot height and CoM errors 2e-10 m, the left sole carries the weight to 4e-9
    height = loop.robot.frame_placement("contact:right_foot").translation[2]
    assert height == pytest.approx(lift.end[2], abs=1e-8)
    assert np.linalg.norm(com.error) < 1e-8
    assert force[2] == pytest.approx(loop.robot.total_mass * 9.81, rel=1e-7)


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
