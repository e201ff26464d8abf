"""Engine defects of issue 8, each pinned by a test that failed before its fix (real G1 model):

* one-sided rows (repulsion fields) are an active set iterated until it stops changing, row by
  row, and the lower levels' κ does not flicker when a row toggles;
* CoP targets hold at the normal forces after the internal-force torques, not before them.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from robot_states import random_state

from wbosc.controller.contact_space import CONTACT_SPACE_FAILURES
from wbosc.controller.engine import WholeBodyController
from wbosc.controller.internal_forces import InternalForceReference
from wbosc.controller.robot_description import RobotDescriptionError
from wbosc.controller.robot_model import RobotModel
from wbosc.controller.task_level import TaskLevel

FEET = ["left_foot", "right_foot"]


def hand_rows(robot: RobotModel, frame: str = "right_hand") -> tuple[np.ndarray, np.ndarray]:
    return robot.frame_jacobian(frame)[:3].copy(), robot.frame_drift(frame)[:3].copy()


def standing_state(robot: RobotModel, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Upright near home, slowly moving: the feet carry the weight (positive normal forces)."""
    q = pin.neutral(robot.model)
    q[2] = 0.79
    q[7:] = robot.home_joint_positions() + rng.normal(scale=0.05, size=robot.n_actuated)
    return q, rng.normal(scale=0.1, size=robot.nv)


def accelerations(controller: WholeBodyController, torques: np.ndarray) -> np.ndarray:
    space = controller.space
    return space.Psi_u @ torques + space.free_acceleration  # ϑ̇ = Ψ Uᵀ Γ + ϑ̇_0 (Eq 7)


def test_one_sided_rows_are_iterated_until_no_bound_is_violated(robot: RobotModel) -> None:
    """Bound B holds under the free motion but is violated once bound A is enforced: a single
    active-set pass left it violated."""
    rng = np.random.default_rng(21)
    controller = WholeBodyController(robot, regulate_internal_forces=False)
    for _ in range(3):
        q, v = random_state(robot, rng)
        robot.update(q, v)
        J, drift = hand_rows(robot)
        hand = TaskLevel(J, drift, np.array([0.0, 0.0, -2.0]), name="hand")  # down at 2 m/s²
        bound_a = TaskLevel(J[2:3], drift[2:3], np.array([0.5]), name="a", one_sided=True)  # z̈ >= 0.5
        row_b = rng.normal(size=(1, robot.nv))
        free = accelerations(controller, controller.compute([hand], None, FEET).raw_torques)
        with_a = accelerations(controller, controller.compute([bound_a, hand], None, FEET).raw_torques)
        if row_b @ free < row_b @ with_a:
            row_b = -row_b
        threshold = 0.5 * (row_b @ free + row_b @ with_a)  # holds for the free motion, not with A
        bound_b = TaskLevel(row_b, np.zeros(1), threshold, name="b", one_sided=True)
        command = controller.compute([bound_a, bound_b, hand], None, FEET)
        acceleration = accelerations(controller, command.raw_torques)
        assert [level.active for level in command.levels] == [True, True, True]
        assert command.condition_numbers == [level.condition_number for level in command.levels]
        for bound in (bound_a, bound_b):
            assert (bound.jacobian @ acceleration + bound.drift)[0] >= bound.reference[0] - 1e-8, bound.name


def test_one_sided_levels_are_enforced_row_by_row(robot: RobotModel) -> None:
    """A two-row repulsion level with one row violated: that row is held at its bound, the other
    stays free to exceed its own (it was held at equality with the whole level)."""
    rng = np.random.default_rng(22)
    q, v = random_state(robot, rng)
    robot.update(q, v)
    controller = WholeBodyController(robot, regulate_internal_forces=False)
    J, drift = hand_rows(robot)
    hand = TaskLevel(J, drift, np.array([3.0, 0.0, -2.0]), name="hand")
    bounds = TaskLevel(J[[0, 2]], drift[[0, 2]], np.array([-1.0, 0.5]), name="bounds", one_sided=True)
    command = controller.compute([bounds, hand], None, FEET)
    achieved = bounds.jacobian @ accelerations(controller, command.raw_torques) + bounds.drift
    assert achieved[1] == pytest.approx(0.5, abs=1e-8)  # the violated row, held at its bound
    assert achieved[0] > -1.0 + 1.0  # the other, far above its bound: the hand's ẍ = 3 goes through
    assert achieved[0] == pytest.approx(3.0, abs=1e-6)


def test_lower_levels_condition_numbers_do_not_flicker_when_a_row_toggles(robot: RobotModel) -> None:
    """Same state, a repulsion row once violated (enforced) and once satisfied (left out): the
    lower levels' κ (Eq 45, what infeasibility transitions watch) is the same in both, the κ under
    every constraint in its influence band."""
    rng = np.random.default_rng(23)
    q, v = random_state(robot, rng)
    robot.update(q, v)
    controller = WholeBodyController(robot)
    J, drift = hand_rows(robot)
    com = TaskLevel(robot.com_jacobian().copy(), robot.com_drift().copy(), np.zeros(3), name="com")
    hand = TaskLevel(J, drift, np.array([0.0, 0.0, -2.0]), name="hand")
    kappas = {}
    for name, bound in (("violated", 0.5), ("satisfied", -5.0)):
        row = TaskLevel(J[2:3], drift[2:3], np.array([bound]), name="floor", one_sided=True)
        command = controller.compute([row, com, hand], None, FEET)
        kappas[name] = [level.condition_number for level in command.levels]
        assert command.levels[0].active is (name == "violated")
    assert kappas["violated"][1:] == pytest.approx(kappas["satisfied"][1:], rel=1e-9)
    assert kappas["satisfied"][2] == float("inf")  # the hand's z is taken by the row


@pytest.mark.parametrize("contacts", [FEET + ["right_hand"], FEET + ["left_hand", "right_hand"]])
def test_cop_targets_hold_at_the_final_normal_forces(robot: RobotModel, contacts) -> None:
    """Issue 8: the CoP reference m_x = p_y f_n, m_y = -p_x f_n used f_n from before the
    internal-force torques, which move normal forces between contacts. With as many internal
    directions as rows the targets are reachable exactly: the CoPs of the contact wrenches that
    the commanded torques cause (Eq 6, before saturation: the hands would need more than the
    wrists' 5 N m) must be the targets."""
    rng = np.random.default_rng(24)
    controller = WholeBodyController(robot)
    targets = {"left_foot": (0.03, -0.01), "right_foot": (-0.02, 0.015)}
    for _ in range(3):
        q, v = standing_state(robot, rng)
        robot.update(q, v)
        com = TaskLevel(robot.com_jacobian().copy(), robot.com_drift().copy(), rng.normal(scale=0.1, size=3),
                        name="com")
        command = controller.compute([com], None, contacts,
                                     InternalForceReference(cop=targets, normal_moments={"left_foot": 0.3}))
        assert command.fault is None
        space = controller.space
        wrenches = space.reaction_wrenches(command.raw_torques, robot.bias)
        for contact, rows in zip(space.contacts, space.row_slices):
            if contact.name in targets:
                R = robot.frame_placement(f"contact:{contact.name}").rotation
                force, moment = R.T @ wrenches[rows][:3], R.T @ wrenches[rows][3:]
                assert force[2] > 50.0  # standing on it
                cop = np.array([-moment[1], moment[0]]) / force[2]  # Eq 16-17
                assert np.allclose(cop, targets[contact.name], atol=1e-9), (contact.name, cop)
                assert moment[2] == pytest.approx(0.3 if contact.name == "left_foot" else 0.0, abs=1e-8)


def test_a_contact_set_naming_a_contact_twice_is_refused_with_its_name(robot: RobotModel) -> None:
    """The engine's own check (the skill loader has one too): before it, the pair's zero distance
    raised ZeroDivisionError inside the internal-force rows."""
    robot.update(*standing_state(robot, np.random.default_rng(3)))
    controller = WholeBodyController(robot)
    with pytest.raises(RobotDescriptionError, match="'left_foot' twice"):
        controller.compute([], None, ["left_foot", "right_foot", "left_foot"])


def test_redundant_contacts_are_rejected_and_the_last_safe_command_is_kept(robot: RobotModel) -> None:
    """The G1's left hand as a point and as a flat contact at once: the point's rows are combinations
    of the flat's, J_s loses rank and the contact space is refused (no torques computed from it);
    the same controller then runs the feet again."""
    robot.update(*standing_state(robot, np.random.default_rng(4)))
    controller = WholeBodyController(robot)
    J, drift = hand_rows(robot)
    hand = TaskLevel(J, drift, np.zeros(3), name="hand")
    safe = controller.compute([hand], None, FEET)
    assert safe.fault is None
    rejected = controller.compute([hand], None, FEET + ["left_hand_flat", "left_hand"])
    # which factorisation meets the lost rank first depends on round-off: Λ_s's or that of Φ + Z Zᵀ
    assert rejected.fault in {f"contact space: {reason}" for reason in CONTACT_SPACE_FAILURES.values()}
    np.testing.assert_array_equal(rejected.torques, safe.torques)
    assert np.isnan(rejected.raw_torques).all() and controller.space is None
    again = controller.compute([hand], None, FEET)
    assert again.fault is None and controller.space is not None
    np.testing.assert_allclose(again.torques, safe.torques, atol=1e-9)


def test_a_violated_one_sided_row_keeps_the_residual_posture(robot: RobotModel) -> None:
    """The posture reference (Eq 35) goes into the re-solve that enforces a violated one-sided row:
    the torques equal those of the same row given as an ordinary (equality) level, posture
    included. (A re-solve once dropped the posture: a joint lock made the posture go slack.)"""
    rng = np.random.default_rng(24)
    q, v = random_state(robot, rng)
    robot.update(q, v)
    controller = WholeBodyController(robot, regulate_internal_forces=False)
    J, drift = hand_rows(robot)
    hand = TaskLevel(J, drift, np.array([0.0, 0.0, -2.0]), name="hand")
    posture = rng.normal(size=robot.n_actuated)
    bound = TaskLevel(J[2:3], drift[2:3], np.array([0.5]), name="floor", one_sided=True)  # z̈ >= 0.5, violated
    enforced = controller.compute([bound, hand], posture, FEET).raw_torques.copy()
    assert (bound.jacobian @ accelerations(controller, enforced) + bound.drift)[0] == pytest.approx(0.5, abs=1e-8)
    equality = TaskLevel(J[2:3], drift[2:3], np.array([0.5]), name="floor")
    expected = controller.compute([equality, hand], posture, FEET).raw_torques
    np.testing.assert_allclose(enforced, expected, atol=1e-9 * np.abs(expected).max())
