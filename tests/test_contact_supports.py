"""What a contact touches: surface normals from the support (seed Eq 22) and moving supports
(Eq 5 with the support's acceleration), checked against MuJoCo."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from wbosc.behaviors.format.loader import load_skill
from wbosc.behaviors.runtime.runner import BehaviorRunner
from wbosc.controller.contact_supports import MAX_ACCELERATION, SupportMotionEstimator, surface_rotation
from wbosc.controller.internal_force_planning import FRACTION_RISE_PER_TICK
from wbosc.controller.internal_forces import InternalForceReference
from wbosc.controller.mujoco_plant import MujocoPlant
from wbosc.controller.robot_description import load_robot
from wbosc.controller.scene import SceneObject, rpy_to_quat_wxyz, surface_normal
from wbosc.controller.torque_command import TorqueCommand
from wbosc.primitives.action_primitive import ActionPrimitive, ContactSupportSpec
from wbosc.primitives.servo import ServoLoop
from wbosc.primitives.tasks.com_task import CoMTask
from wbosc.primitives.tasks.orientation_task import OrientationTask
from wbosc.primitives.tasks.posture_task import PostureTask
from wbosc.primitives.trajectories import FadeIn, Sinusoid

FEET = ["left_foot", "right_foot"]


def test_box_faces_give_the_normal_under_a_point() -> None:
    box = SceneObject("wedge", "box", (0.4, 0.3, 0.1), (0.0, 0.0, 0.0))
    tilt = pin.rpy.rpyToMatrix(0.3, 0.0, 0.0)
    assert np.allclose(surface_normal(box, np.zeros(3), np.eye(3), [0.1, 0.05, 0.06]), [0, 0, 1])
    assert np.allclose(surface_normal(box, np.zeros(3), np.eye(3), [0.25, 0.0, 0.0]), [1, 0, 0])
    assert np.allclose(surface_normal(box, np.zeros(3), np.eye(3), [0.0, 0.0, -0.2]), [0, 0, -1])
    above = tilt @ np.array([0.05, -0.02, 0.08]) + np.array([1.0, 2.0, 3.0])
    assert np.allclose(surface_normal(box, np.array([1.0, 2.0, 3.0]), tilt, above), tilt[:, 2])
    ball = SceneObject("ball", "sphere", (0.1,), (0.0, 0.0, 0.0))
    assert np.allclose(surface_normal(ball, np.zeros(3), np.eye(3), [0.0, 0.3, 0.4]), [0.0, 0.6, 0.8])


@pytest.mark.parametrize("normal", [[0.0, 0.0, 1.0], [0.3, -0.2, 2.0], [1.0, 0.0, 0.0], [0.95, 0.0, 0.1],
                                    [-0.1, 1.0, -3.0]])
def test_a_point_contacts_surface_frame_is_a_rotation_about_its_normal(normal: list[float]) -> None:
    rotation = surface_rotation(np.array(normal))
    np.testing.assert_allclose(rotation.T @ rotation, np.eye(3), atol=1e-15)
    assert np.linalg.det(rotation) == pytest.approx(1.0, abs=1e-15)
    np.testing.assert_allclose(rotation[:, 2], np.array(normal) / np.linalg.norm(normal), atol=1e-15)


def test_support_motion_is_differentiated_exactly_for_a_cubic() -> None:
    estimator = SupportMotionEstimator()
    for k in range(6):
        t = 0.01 * k
        motion = estimator.add(t, np.array([t**3, 2.0 * t**2, -t]), pin.exp3(np.array([0.0, 0.0, 0.5 * t**2])))
    np.testing.assert_allclose(motion.velocity, [3 * t**2, 4 * t, -1.0], atol=1e-10)
    np.testing.assert_allclose(motion.acceleration, [6 * t, 4.0, 0.0], atol=1e-8)
    np.testing.assert_allclose(motion.angular_velocity, [0.0, 0.0, t], atol=1e-9)  # ω = d(0.5 t²)/dt
    np.testing.assert_allclose(motion.angular_acceleration, [0.0, 0.0, 1.0], atol=1e-8)
    point = motion.point_support(motion.position + np.array([0.1, 0.0, 0.0]), None)
    np.testing.assert_allclose(point.velocity, motion.velocity + np.array([0.0, 0.1 * t, 0.0]), atol=1e-9)


def test_a_reset_restarts_the_estimate_and_a_teleport_is_no_impulse() -> None:
    """Time going back (a plant reset) starts afresh: no derivative across the reset. A jump of a
    metre in one tick (a teleported obstacle) reads as a fast object, its acceleration capped."""
    estimator = SupportMotionEstimator()
    for k in range(5):
        moving = estimator.add(0.001 * k, np.array([0.5 * k, 0.0, 0.0]), np.eye(3))
    assert moving.velocity[0] > 100.0
    restarted = estimator.add(0.0, np.zeros(3), np.eye(3))
    np.testing.assert_array_equal(restarted.velocity, 0.0)
    np.testing.assert_array_equal(restarted.acceleration, 0.0)
    for k in range(1, 4):
        estimator.add(0.001 * k, np.zeros(3), np.eye(3))
    jumped = estimator.add(0.004, np.array([1.0, 0.0, 0.0]), np.eye(3))
    assert jumped.velocity[0] > 100.0
    assert np.linalg.norm(jumped.acceleration) == pytest.approx(MAX_ACCELERATION)


def test_a_second_sample_at_the_same_time_replaces_the_first() -> None:
    """The servo loop samples every tracked object again when a new one is asked for within a tick:
    the estimate is then as if only the second sample had been taken (it used to be NaN for the
    angular velocity and acceleration: two angular velocities at the same mid-interval time)."""
    once, twice = SupportMotionEstimator(), SupportMotionEstimator()
    for k in range(6):
        t = 0.001 * k
        pose = (np.array([t**3, t, 0.0]), pin.exp3(np.array([0.0, 0.0, 0.5 * t**2])))
        if k == 5:
            twice.add(t, pose[0] + 0.01, pin.exp3(np.array([0.1, 0.0, 0.0])))  # replaced below
        expected, motion = once.add(t, *pose), twice.add(t, *pose)
    for name in ("velocity", "acceleration", "angular_velocity", "angular_acceleration"):
        np.testing.assert_array_equal(getattr(motion, name), getattr(expected, name), err_msg=name)
    assert np.all(np.isfinite(motion.angular_acceleration))


TILT = 0.25  # rad, the wedge under the right hand, about the world x axis
WEDGE_NORMAL = np.array([0.0, -np.sin(TILT), np.cos(TILT)])
RIGHT_SPOT = np.array([0.30, -0.17, 0.70])  # where the right hand lands on the wedge


def _hands_on_two_surfaces(tmp_path, left_orientation_ramp: float = 1.6):
    """lean_on_table's approach, the left hand landing on a horizontal table and the right on a
    wedge tilted by TILT, both as point contacts (normals from the surfaces) once they are down;
    ``left_orientation_ramp``: the seconds the left hand's orientation ramp takes (another value
    lands the hands in a slightly other configuration).

    The internal forces are closed on the sensed wrenches with a proportional gain only. With the
    integral gain lean_on_table uses (ki 30) this scenario runs away at the end of ``lean``: the
    CoM error grows to 3.9 mm, the net force the tasks ask to -93 N, the hands' sensed forces to 98
    and 128 N (measured, 2026-12-24; ki 0: 0.6 mm, no runaway), and what the held pulling tests
    then saw depended on which landing the run had (4 of 7 landings failed them once orientation
    ramps follow SO(3)). That runaway is an open problem of the loop, not what these tests check."""
    wedge_centre = RIGHT_SPOT - WEDGE_NORMAL * 0.02
    ramp = left_orientation_ramp
    skill = f"""\
name: two_surfaces
robot: g1
physics: {{impratio: 10, noslip_iterations: 5}}
scene:
  - {{name: table, shape: box, size: [0.5, 0.4, 0.04], position: [0.45, 0.2, 0.68]}}
  - {{name: wedge, shape: box, size: [0.3, 0.2, 0.04], position: {wedge_centre.tolist()}, rpy: [{TILT}, 0, 0]}}
templates:
  left_hand: {{type: position, frame: "contact:left_hand_flat", kp: 200.0}}
  right_hand: {{type: position, frame: "contact:right_hand_flat", kp: 200.0}}
  left_hand_ori: {{type: orientation, frame: "contact:left_hand_flat", kp: 200.0}}
  right_hand_ori: {{type: orientation, frame: "contact:right_hand_flat", kp: 200.0}}
states:
  stand:
    abstract: true
    contacts: [left_foot, right_foot]
    tasks:
      - {{name: com, type: com, kp: 400.0}}
      - {{name: pelvis, type: orientation, frame: pelvis, goal: [0, 0, 0], kp: 400.0}}
    posture: {{goal: home, kp: 50.0}}
  raise:
    base: stand
    tasks:
      - {{name: com, goal: {{ramp: {{to: [0.055, 0.0, 0.66], duration: 1.6}}}}}}
      - level:
          - {{use: left_hand, name: left_hand, goal: {{ramp: {{to: [0.10, 0.20, 0.78], duration: 1.6}}}}}}
          - {{use: right_hand, name: right_hand, goal: {{ramp: {{to: [0.10, -0.20, 0.80], duration: 1.6}}}}}}
      - level:
          - {{use: left_hand_ori, name: left_hand_ori, goal: {{ramp: {{to: [0, 0, 0], duration: {ramp}}}}}}}
          - {{use: right_hand_ori, name: right_hand_ori, goal: {{ramp: {{to: [{TILT}, 0, 0], duration: 1.6}}}}}}
    transitions: [{{to: reach, when: {{after: 1.8}}}}]
  reach:
    base: raise
    tasks:
      - {{name: com, goal: null}}
      - {{name: left_hand, goal: {{ramp: {{to: [0.38, 0.17, 0.73], duration: 1.2}}}}}}
      - {{name: right_hand, goal: {{ramp: {{to: {(RIGHT_SPOT + 0.03 * WEDGE_NORMAL).tolist()}, duration: 1.2}}}}}}
      - {{name: left_hand_ori, goal: null}}
      - {{name: right_hand_ori, goal: null}}
    transitions: [{{to: lower, when: {{after: 1.4}}}}]
  lower:
    base: reach
    tasks:
      - {{name: left_hand, goal: {{ramp: {{to: [0.38, 0.17, 0.69], duration: 1.0}}}}}}
      - {{name: right_hand, goal: {{ramp: {{to: {(RIGHT_SPOT - 0.01 * WEDGE_NORMAL).tolist()}, duration: 1.0}}}}}}
    transitions:
      - to: lean
        when: {{all: [{{contact_force: {{contact: left_hand, above: 5.0, for: 0.02}}}},
                     {{contact_force: {{contact: right_hand, above: 5.0, for: 0.02}}}}]}}
    timeout: 2.0
  lean:
    base: stand
    contacts: [left_foot, right_foot, {{name: left_hand, on: table}}, {{name: right_hand, on: wedge}}]
    tasks:
      - {{name: com, goal: {{ramp: {{to: [0.065, 0.0, 0.66], duration: 0.8}}}}}}
    internal_forces: {{tensions: auto, kp: 0.3, ki: 0.0}}   # proportional only: see the docstring
    transitions: [{{to: done, when: {{after: 1.2}}}}]
  done:
    base: lean
    tasks:
      - {{name: com, goal: null}}
initial_state: raise
terminal: [done]
"""
    path = tmp_path / "two_surfaces.yaml"
    path.write_text(skill)
    return path


def _leaning_runner(skill: Path) -> tuple[BehaviorRunner, list]:
    runner = BehaviorRunner(load_skill(skill))
    samples = []
    while not runner.completed and runner.failed is None and runner.time < 8.0:
        command = runner.tick()
        assert not runner.fallen
        if runner.current_state == "lean" and runner.time_in_state > 0.9:
            samples.append(command)
    assert runner.completed, (runner.current_state, runner.failed)
    return runner, samples


@pytest.fixture(scope="module")
def leaning(tmp_path_factory) -> tuple[BehaviorRunner, list]:
    """The G1 with a hand on a table and one on a tilted wedge (point contacts), run to its end;
    the commands of the last 0.3 s of its four-contact ``lean`` state."""
    return _leaning_runner(_hands_on_two_surfaces(tmp_path_factory.mktemp("surfaces")))


PULLING_PAIR = "right_foot-left_hand"


def _hold_pulling(runner: BehaviorRunner, ticks: int = 2000) -> tuple[list, list[float], TorqueCommand]:
    """A fixed -60 N tension between the right foot and the left hand, every other tension fixed at
    zero, held for ``ticks``: each tick's plan and the left hand's normal force sensed in MuJoCo."""
    runner.set_internal_force_reference(InternalForceReference(tensions={PULLING_PAIR: -60.0}))  # nothing automatic
    plans, pressed = [], []
    for _ in range(ticks):
        command = runner.tick()
        assert command is not None and command.fault is None and not runner.fallen
        plans.append(command.plan)
        pressed.append(
            command.sensed_contacts[[c.name for c in command.sensed_contacts].index("left_hand")].normal_force)
    return plans, pressed, command


def test_point_contact_normals_are_the_surfaces_normals(leaning) -> None:
    """A hand resting on a horizontal table and one on a tilted wedge, as point contacts: each
    one's surface frame has the surface's normal (its sensed normal force is the force along that
    normal MuJoCo measures), not the hand link's axes; both press and are inside their cones."""
    runner, samples = leaning
    command = samples[-1]
    names = [c.name for c in command.contacts]
    robot = runner.robot
    for contact, normal in (("left_hand", np.array([0.0, 0.0, 1.0])), ("right_hand", WEDGE_NORMAL)):
        i = names.index(contact)
        estimate, felt = command.contacts[i], command.sensed_contacts[i]
        sensed = felt.wrench_world[:3]  # MuJoCo's contacts on the hand's body, world axes
        measured = float(normal @ sensed)
        assert measured > 5.0, f"{contact}: the hand should press, sensed {measured:.2f} N"
        assert abs(felt.normal_force - measured) < 1e-9  # the surface frame's z is the true normal
        # the model's own estimate (a point contact for what MuJoCo makes a face contact) presses too,
        # inside its cone: flags from the surface, not from the link
        assert estimate.normal_force > 5.0 and estimate.in_friction_cone and felt.friction_margin > 0
    # the left hand lies with its back on the table: its link's z axis is nowhere near the normal, so
    # a normal taken from the link (as before surfaces gave it) would misread the force
    i = names.index("left_hand")
    sensed = command.sensed_contacts[i].wrench_world[:3]
    link_axis = robot.frame_placement("left_hand").rotation[:, 2]
    assert abs(float(link_axis @ sensed) - sensed[2]) > 0.5 * sensed[2]


def test_standing_on_a_moving_platform_needs_its_motion_in_the_constraint() -> None:
    """Feet on a platform moving ±1.5 cm at 1 Hz: with the platform's acceleration in the contact
    constraint (``on: platform``) the model's contact forces are what MuJoCo senses and the CoM stays
    on its goal; without it the model believes the feet are fixed and both are off."""
    results = {}
    for modelled in (True, False):
        platform = SceneObject("platform", "box", (0.6, 0.6, 0.1), (0.0, 0.0, 0.08), mobility="mocap")
        plant = MujocoPlant(load_robot("g1"), [platform])
        q = plant.home_configuration()
        q[2] += 0.13  # on the platform's top
        plant.reset(q)
        loop = ServoLoop(plant)
        robot = loop.robot
        com = CoMTask("com", kp=400.0)
        pelvis = OrientationTask("pelvis", frame="pelvis", kp=400.0)
        posture = PostureTask("posture", robot, kp=50.0)
        supports = {foot: ContactSupportSpec(on=platform) for foot in FEET} if modelled else {}
        primitive = ActionPrimitive("ride", FEET, [[com], [pelvis]], posture, supports=supports, sense_contacts=True)
        loop.hold_all(primitive)
        posture.set_goal(robot.home_joint_positions())
        motion = FadeIn(Sinusoid(np.zeros(3), np.array([0.0, 0.0, 0.015]), 1.0), 0.0, 0.5)
        force_errors, com_errors = [], []
        while loop.time < 2.0:
            p, v, a = motion.sample(loop.time)
            plant.set_mocap_pose("platform", np.array(platform.position) + p, rpy_to_quat_wxyz((0, 0, 0)), v,
                                 acceleration=a)
            command = loop.tick(primitive)
            assert command.fault is None
            if loop.time > 0.6:
                model = sum(c.wrench_world[2] for c in command.contacts)
                sensed = sum(c.wrench_world[2] for c in command.sensed_contacts)
                force_errors.append(abs(model - sensed))
                com_errors.append(np.linalg.norm(com.error))
        assert not plant.fallen()
        results[modelled] = (max(force_errors), max(com_errors))
    (force_on, com_on), (force_off, com_off) = results[True], results[False]
    print(f"vertical force error {force_on:.3f} N vs {force_off:.3f} N; "
          f"CoM error {com_on * 1e3:.3f} vs {com_off * 1e3:.3f} mm")
    # measured: 0.50 N of ~330 N (about 1 N while the plant moved the platform at a constant velocity
    # through each step), 0.017 mm
    assert force_on < 1.5 and com_on < 1e-4
    assert force_off > 5 * force_on and com_off > 10 * com_on  # measured: ~20 N, ~1.3 mm


def test_a_held_pulling_command_is_flagged_pulled_back_and_the_hand_stays_pressed(leaning) -> None:
    """A fixed -60 N tension between the right foot and the left hand with every other tension fixed
    at zero (nothing automatic), held for 2 s, would need the table to pull the left hand down: every
    tick the plan flags the hand and applies only a small feasible part of the step from the
    automatic tensions (with margins on Eq 26-27). In MuJoCo the robot stays up and, once the switch
    to the new request has passed (0.5 s), the hand stays pressed with a smooth force and the
    wrenches of the final torques are feasible, measured on the plant's contact wrenches. (Pulled
    back to the edge of the cones, the hand bounced between 0 and 250 N and the robot fell after
    1.1 s.) Then a feasible request is taken back up at a bounded rate."""
    runner, _ = leaning  # runs after the normals test: the run continues in its final state
    pair = PULLING_PAIR
    plans, pressed, command = _hold_pulling(runner)
    row = command.internal_labels.index(f"tension:{pair}")
    fractions = [plan.applied_fraction for plan in plans]
    held = np.array(pressed[500:])
    steps = np.abs(np.diff(held))
    print(f"violations {plans[-1].violations}, applied fraction {min(fractions):.3f}-{max(fractions):.3f}, applied "
          f"{plans[-1].reference[row]:.2f} N of {plans[-1].requested[row]:.2f} N, sensed left-hand normal force "
          f"{min(pressed):.2f}-{max(pressed):.2f} N, after 0.5 s {held.min():.2f}-{held.max():.2f} N, largest change "
          f"in a tick {steps.max():.2f} N")
    assert all(plan.violations.get("left_hand") == "pulls (normal force < 0)" for plan in plans)
    assert all(0.0 < f < 0.2 for f in fractions)  # measured 0.036-0.043 (0.003-0.049 with ki 30)
    assert all(np.abs(plan.reference - plan.requested).max() > 30.0 for plan in plans)  # not applied as asked
    assert not any(plan.applied_violations for plan in plans[500:])  # what is applied is feasible
    assert held.min() > 7.0  # measured 22.4 N, 11.8 N with ki 30 (pulled back to the edge: 0 on 298 of 637 ticks)
    assert steps.max() < 18.0  # measured 0.60 N, 1.75 with ki 30 (8.8 N with the fallback at a 5 N floor; before: 250)
    # a feasible request (automatic tensions, this one squeezing 5 N more): up at the bounded rate
    runner.set_internal_force_reference(InternalForceReference(tensions={pair: 5.0}, auto_all=True))
    rising = [fractions[-1]]
    for _ in range(600):
        command = runner.tick()
        assert command.fault is None and not runner.fallen and command.plan.feasible
        rising.append(command.plan.applied_fraction)
    assert np.all(np.diff(rising) >= 0.0) and np.diff(rising).max() <= FRACTION_RISE_PER_TICK + 1e-12
    assert rising[-1] == 1.0


@pytest.mark.parametrize("ramp", [1.55, 1.65])
def test_the_held_pulling_command_keeps_the_hand_pressed_after_other_landings(tmp_path, ramp: float) -> None:
    """The same held command after the left hand's orientation ramp took ``ramp`` s instead of 1.6:
    the hands land in slightly other configurations. The request is pulled back towards a
    fallback whose automatic tensions leave ``FALLBACK_MIN_NORMAL`` on every contact; with the
    plan's own 5 N floor there (the model's error on the hand's force being about as large) the
    hand lifted off the table after the 1.55 s landing (sensed 0 N). Sensed in MuJoCo."""
    runner, _ = _leaning_runner(_hands_on_two_surfaces(tmp_path, left_orientation_ramp=ramp))
    plans, pressed, _ = _hold_pulling(runner)
    held = np.array(pressed[500:])
    print(f"ramp {ramp} s: applied fraction {min(p.applied_fraction for p in plans):.3f}-"
          f"{max(p.applied_fraction for p in plans):.3f}, left-hand normal force after 0.5 s "
          f"{held.min():.2f}-{held.max():.2f} N, largest change in a tick {np.abs(np.diff(held)).max():.2f} N")
    assert all(plan.violations.get("left_hand") == "pulls (normal force < 0)" for plan in plans)
    assert held.min() > 7.0  # measured 22.4 N (1.55 s, 1.65 s); 0 N before the fallback's floor
    assert np.abs(np.diff(held)).max() < 18.0
