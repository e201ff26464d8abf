"""Closed-loop internal forces and their feasibility (seed Eq 18-30, 46-58), checked in MuJoCo."""

from __future__ import annotations

import numpy as np
import pytest
from robot_states import random_state

from wbosc.controller.contact_space import compute_contact_space, contact_geometry
from wbosc.controller.engine import WholeBodyController
from wbosc.controller.internal_force_planning import (
    AUTO_MIN_NORMAL,
    FRACTION_RISE_PER_TICK,
    InternalForcePlanner,
    com_rows,
    linkage,
    plan_summary,
    predict_wrenches,
)
from wbosc.controller.internal_forces import InternalForceReference, internal_force_model, regulated_rows
from wbosc.controller.mujoco_plant import MujocoPlant
from wbosc.controller.robot_description import load_robot
from wbosc.controller.robot_model import RobotModel
from wbosc.primitives.action_primitive import ActionPrimitive
from wbosc.primitives.internal_force_control import INTERNAL_FORCE_GAIN_NAMES, InternalForceControl, InternalForceGains
from wbosc.primitives.servo import ServoLoop
from wbosc.primitives.tasks.com_task import CoMTask
from wbosc.primitives.tasks.orientation_task import OrientationTask
from wbosc.primitives.tasks.posture_task import PostureTask

FEET = ["left_foot", "right_foot"]
PAIR = "tension:left_foot-right_foot"


def _stand(loop: ServoLoop, reference: InternalForceReference, control: InternalForceControl | None) -> ActionPrimitive:
    robot = loop.robot
    com = CoMTask("com", kp=400.0)
    pelvis = OrientationTask("pelvis", frame="pelvis", kp=400.0)
    posture = PostureTask("posture", robot, kp=50.0)
    primitive = ActionPrimitive("stand", FEET, [[com], [pelvis]], posture, reference,
                                internal_control=control, sense_contacts=True)
    loop.hold_all(primitive)
    posture.set_goal(robot.home_joint_positions())
    return primitive


def _biased_loop() -> ServoLoop:
    """The G1 whose left hip roll motor gives 4 N m more than commanded (a torque-sensor offset or
    joint friction the model does not have): a constant model error that internal forces feel."""
    plant = MujocoPlant(load_robot("g1"))
    joint = plant.model.joint("left_hip_roll_joint")
    plant.data.qfrc_applied[plant.model.jnt_dofadr[joint.id]] = 4.0
    return ServoLoop(plant)


def _tracking_errors(control: InternalForceControl | None, seconds: float = 1.5) -> tuple[np.ndarray, np.ndarray]:
    """Sensed minus reference of every internal-force coordinate over the last half second, and its
    part internal wrenches can change (``plan.controllable``)."""
    loop = _biased_loop()
    primitive = _stand(loop, InternalForceReference(tensions={"left_foot-right_foot": 5.0}), control)
    errors, controllable = [], []
    while loop.time < seconds:
        command = loop.tick(primitive)
        assert command.fault is None
        if loop.time > seconds - 0.5:
            error = command.internal_sensed - command.internal_reference
            errors.append(error)
            controllable.append(command.plan.controllable @ error)
    assert not loop.plant.fallen()
    return np.array(errors), np.array(controllable)


def test_feedback_removes_a_constant_model_error() -> None:
    """Open loop (Eq 57 alone) the sensed tension between the feet sits off its reference by what the
    model gets wrong; the PI on the sensed wrenches removes it, and every error internal forces can
    change."""
    labels = WholeBodyController(RobotModel(load_robot("g1"))).internal_labels(FEET)
    tension = labels.index(PAIR)
    open_errors, open_controllable = _tracking_errors(None)
    closed_errors, closed_controllable = _tracking_errors(InternalForceControl(InternalForceGains(kp=0.3, ki=30.0)))
    print(f"tension error open loop {np.abs(open_errors[:, tension]).max():.3f} N, "
          f"closed loop {np.abs(closed_errors[:, tension]).max():.4f} N")
    assert np.abs(open_errors[:, tension]).max() > 0.5  # the model error is visible in MuJoCo
    assert np.abs(closed_errors[:, tension]).max() < 0.02 * np.abs(open_errors[:, tension]).max()
    assert np.abs(closed_controllable).max() < 0.02 * np.abs(open_controllable).max()


def test_integral_is_clamped() -> None:
    control = InternalForceControl(InternalForceGains(kp=0.0, ki=1000.0, limit=2.0))
    loop = _biased_loop()
    primitive = _stand(loop, InternalForceReference(tensions={"left_foot-right_foot": 5.0}), control)
    for _ in range(300):
        command = loop.tick(primitive)
    assert np.abs(command.internal_correction).max() <= 2.0 + 1e-12
    assert np.abs(control.policy.integral_force).max() <= 2.0 + 1e-12


def test_plan_predicts_the_wrenches_eq57_produces(robot: RobotModel) -> None:
    """Eq 25 (the virtual linkage) and Eq 57 (the torques) agree: the wrenches the plan predicts for
    the net wrench and internal forces are those the controller's torques produce in the model."""
    rng = np.random.default_rng(3)
    contacts = FEET + ["left_hand_flat", "right_hand"]
    controller = WholeBodyController(robot)
    controller.effort_limits = np.full(robot.n_actuated, 1e9)  # random states: no saturation in the way
    for _ in range(3):
        robot.update(*random_state(robot, rng))
        reference = InternalForceReference(tensions={"left_foot-right_hand": 4.0, "right_foot-left_hand_flat": -7.0},
                                           normal_moments={"left_foot": 0.3})
        command = controller.compute([], None, contacts, reference)
        assert command.fault is None
        space = compute_contact_space(robot, controller.contacts(contacts))
        model = internal_force_model(robot, space)
        geometry_anchors = np.array([robot.frame_placement(f"contact:{c}").translation for c in contacts])
        flat = np.array([c in FEET or c == "left_hand_flat" for c in contacts])
        starts = np.array([0, 6, 12, 18])
        wrenches = np.concatenate([e.wrench_world for e in command.contacts])
        W_com = com_rows(geometry_anchors, flat, starts, wrenches.shape[0], robot.com())
        predicted = predict_wrenches(*linkage(W_com, model.W, True)[:3], model.W, W_com @ wrenches,
                                     command.internal_reference)
        np.testing.assert_allclose(predicted, wrenches, atol=1e-6 * np.abs(wrenches).max())
        np.testing.assert_allclose(model.W @ wrenches, command.internal_reference, atol=1e-6)


def test_automatic_tensions_keep_every_contact_inside_its_cone(robot: RobotModel) -> None:
    """With every tension automatic the predicted contact forces press (at least the floor of
    AUTO_MIN_NORMAL) and use less friction than with zero tensions (feet and the right hand as a
    point contact, the CoM far from the hand)."""
    loop = ServoLoop(MujocoPlant(load_robot("g1")), robot=robot)
    loop.sense()
    controller = loop.controller
    contacts = FEET + ["right_hand"]
    zero = controller.compute([], None, contacts, InternalForceReference())
    auto = controller.compute([], None, contacts, InternalForceReference(auto_all=True))
    print("zero tensions:", [(e.name, round(e.normal_force, 2), round(e.friction_ratio, 3)) for e in zero.contacts])
    print("automatic:", [(e.name, round(e.normal_force, 2), round(e.friction_ratio, 3)) for e in auto.contacts])
    assert auto.plan.feasible and auto.plan.applied_fraction == 1.0
    for estimate in auto.contacts:
        assert estimate.normal_force >= AUTO_MIN_NORMAL - 1e-3 and estimate.in_friction_cone, estimate.name
    friction_use = lambda command: sum(e.friction_ratio ** 2 * e.normal_force for e in command.contacts)
    assert friction_use(auto) < friction_use(zero)


def test_an_infeasible_request_is_reported_and_not_applied(robot: RobotModel) -> None:
    """Squeezing the feet together with 400 N would take the soles out of their friction cones: the
    plan says so, applies only the feasible part of the step from the automatic tensions, and the
    model's resulting wrenches stay feasible."""
    loop = ServoLoop(MujocoPlant(load_robot("g1")), robot=robot)
    loop.sense()
    command = loop.controller.compute([], None, FEET, InternalForceReference(tensions={"left_foot-right_foot": 400.0}))
    plan = command.plan
    assert not plan.feasible and set(plan.violations.values()) == {"outside its friction cone"}
    assert 0.0 < plan.applied_fraction < 1.0
    row = command.internal_labels.index(PAIR)
    assert plan.requested[row] == pytest.approx(400.0)
    assert plan.reference[row] < 0.9 * 400.0
    assert all(e.in_friction_cone for e in command.contacts)


def test_request_arrays_follow_in_place_edits_and_are_reused_while_unchanged() -> None:
    """``InternalForceReference.arrays`` (and the request rows ``prepared`` with them) keeps its last
    result for an unchanged request, and a request edited in place (as a runner samples a tension
    track) is rebuilt."""
    robot = load_robot("g1")
    feet = (robot.contacts["left_foot"], robot.contacts["right_foot"])
    hands_too = feet + (robot.contacts["left_hand"],)
    reference = InternalForceReference(tensions={"left_foot-right_foot": 5.0})
    first = reference.arrays(feet)
    assert reference.arrays(feet) is first
    assert first[3][0, 1] == 5.0
    reference.tensions["left_foot-right_foot"] = -3.0
    edited = reference.arrays(feet)
    assert edited is not first and edited[3][0, 1] == edited[3][1, 0] == -3.0
    requested, automatic_rows, _, automatic = reference.prepared(feet)[1]  # the request rows follow
    assert requested[-1] == -3.0 and not automatic_rows.any() and not automatic  # two soles: the tension is last
    reference.cop["left_foot"] = (0.01, -0.02)
    reference.normal_moments["right_foot"] = 0.5
    with_cop = reference.arrays(feet)
    assert with_cop[1][0] and np.allclose(with_cop[0][0], [0.01, -0.02]) and with_cop[2][1] == 0.5
    reference.auto_pairs = frozenset({"left_foot-right_foot"})
    assert reference.arrays(feet)[4][0, 1] and reference.arrays(feet)[5][0, 1]
    _, automatic_rows, offset_rows, automatic = reference.prepared(feet)[1]
    assert automatic and automatic_rows[-1] and offset_rows[-1] and not automatic_rows[:-1].any()
    assert reference.arrays(hands_too)[3].shape == (3, 3)  # another contact set: rebuilt for it


def test_an_entry_blend_is_applied_in_full_while_a_pulled_back_request_is_still_rate_limited() -> None:
    """After a tick that applied only part of a pulled-back request, the applied fraction rises by
    ``FRACTION_RISE_PER_TICK`` a tick, but an entry blend (``shift``, a smooth path from the forces
    the robot has) is applied as it is: the rate limit would jump away from those forces."""
    robot = RobotModel(load_robot("g1"))
    plant = MujocoPlant(load_robot("g1"), joint_order=robot.joint_names)
    plant.reset()
    robot.update(*plant.state())
    layout = WholeBodyController(robot).layout(["left_foot", "right_foot"])
    geometry = contact_geometry(robot, layout.contacts, layout)
    planner = InternalForcePlanner(robot.total_mass * 9.81, robot.robot.friction_coefficient)
    pair = "left_foot-right_foot"

    def request(offset: float) -> tuple:
        reference = InternalForceReference(tensions={pair: offset}, auto_pairs=frozenset({pair}))
        (cop, has_cop, *_), rows = reference.prepared(geometry.contacts)
        _, W_regulated = regulated_rows(geometry.anchors, geometry.rotations, geometry.flat, geometry.row_starts,
                                        geometry.Js.shape[0], cop, has_cop)
        return W_regulated, rows

    def tick(offset: float, shift: np.ndarray | None):
        W, rows = request(offset)
        _, plan = planner.before(geometry, W, rows, shift, robot.com())
        summary = plan_summary(geometry.anchors, geometry.flat, geometry.row_starts, robot.com(), plan.predicted,
                               plan.predicted, geometry.rotations, geometry.half_sizes,
                               robot.robot.friction_coefficient, W, geometry.first_is_flat, False)
        planner.after(geometry, W, plan.predicted, plan, summary)  # the tick's wrenches: the plan's prediction
        return plan

    pulled = tick(5000.0, None)  # pulls the feet apart far beyond friction: pulled back
    assert pulled.violations and 0.0 < pulled.applied_fraction < 0.5
    feasible = tick(5.0, None)
    assert feasible.feasible
    assert feasible.applied_fraction == pytest.approx(pulled.applied_fraction + FRACTION_RISE_PER_TICK)
    shift = np.zeros(request(5.0)[1][0].shape[0])
    shift[-1] = 0.5  # the tension row: half a newton more, entering from where the robot is
    blended = tick(5.0, shift)
    assert blended.feasible and blended.applied_fraction == 1.0  # not rate limited
    assert tick(5.0, None).applied_fraction == pytest.approx(1.0)  # a new start: the blend reset the limit


def test_the_wire_protocol_and_the_gui_name_the_gains_the_feedback_has() -> None:
    """Each layer keeps its own data per gain (wire limits, slider ranges) under the names of
    ``InternalForceGains``' fields."""
    from wbosc.behaviors.runtime.commands import MAX_INTERNAL_FORCE_GAINS
    from wbosc.gui.panels import INTERNAL_GAIN_SLIDERS

    assert INTERNAL_FORCE_GAIN_NAMES == ("kp", "ki", "limit")
    assert tuple(MAX_INTERNAL_FORCE_GAINS) == INTERNAL_FORCE_GAIN_NAMES
    assert tuple(INTERNAL_GAIN_SLIDERS) == INTERNAL_FORCE_GAIN_NAMES
