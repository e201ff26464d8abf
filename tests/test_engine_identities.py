"""Algebraic identities of the seed's operators at random states (real G1 model, no mocks)."""

from __future__ import annotations

import numpy as np
import pytest
from robot_states import random_state

from wbosc.controller.contact_space import compute_contact_space
from wbosc.controller.engine import WholeBodyController
from wbosc.controller.internal_forces import InternalForceReference, internal_force_model
from wbosc.controller.mujoco_plant import MujocoPlant
from wbosc.controller.prioritized_control import prioritized_torques
from wbosc.controller.robot_description import load_robot
from wbosc.controller.robot_model import RobotModel
from wbosc.controller.task_level import TaskLevel

CONTACT_SETS = [
    ("left_foot", "right_foot"),
    ("left_foot",),
    ("left_foot", "right_foot", "right_hand"),
    ("left_foot", "right_foot", "left_hand", "right_hand"),
]


def random_levels(robot: RobotModel, rng: np.random.Generator) -> list[TaskLevel]:
    """CoM, then hand pose, then gaze-like 2 rows of the head orientation."""
    com = TaskLevel(robot.com_jacobian().copy(), robot.com_drift().copy(), rng.normal(size=3), name="com")
    hand = TaskLevel(
        robot.frame_jacobian("left_hand").copy(), robot.frame_drift("left_hand").copy(), rng.normal(size=6), name="hand"
    )
    head = TaskLevel(
        robot.frame_jacobian("head")[3:5].copy(), robot.frame_drift("head")[3:5].copy(), rng.normal(size=2), name="head"
    )
    return [com, hand, head]


def task_acceleration(robot: RobotModel, space, level: TaskLevel, torques: np.ndarray) -> np.ndarray:
    """ẍ = J ϑ̇ + J̇ v with ϑ̇ from the contact-constrained dynamics (Eq 7)."""
    qdd = space.Psi[:, 6:] @ torques + space.free_acceleration
    return level.jacobian @ qdd + level.drift


@pytest.mark.parametrize("contacts", CONTACT_SETS)
def test_support_identities(robot: RobotModel, contacts) -> None:
    rng = np.random.default_rng(len(contacts))
    for _ in range(5):
        q, v = random_state(robot, rng)
        robot.update(q, v)
        space = compute_contact_space(robot, [robot.robot.contacts[c] for c in contacts])
        Ns = space.null_space()
        Minv = robot.mass_matrix_inverse
        scale = np.abs(space.Js).max()
        assert np.abs(space.Js @ Ns).max() < 1e-9 * scale  # J_s N_s = 0
        assert np.allclose(Minv @ Ns.T, Ns @ Minv, atol=1e-9)  # A⁻¹ N_sᵀ = N_s A⁻¹
        assert np.abs(space.Js @ space.UNs_bar).max() < 1e-8  # J_s UN̄_s = 0 (Eq 11)
        UNs = Ns[6:]
        # Φ⁺ is the Moore-Penrose pseudo-inverse of Φ = U N_s A⁻¹ (U N_s)ᵀ (Eq 12)
        Phi = UNs @ Minv @ UNs.T
        assert np.allclose(space.Phi, Phi, atol=1e-10)
        assert np.allclose(space.Phi_pinv, np.linalg.pinv(Phi, rcond=1e-10, hermitian=True),
                           atol=1e-6 * np.abs(space.Phi_pinv).max())
        assert np.allclose(space.UNs_bar, Minv @ UNs.T @ space.Phi_pinv, atol=1e-8)
        # L* = I - U N_s UN̄_s (Eq 47) equals Z Zᵀ, and its dimension is 6 (n_s - 1) for flat feet
        L = np.eye(robot.n_actuated) - UNs @ space.UNs_bar
        assert np.allclose(L, space.internal_projector(), atol=1e-8)
        expected_internal = sum(robot.robot.contacts[c].dim for c in contacts) - 6
        assert space.Z.shape[1] == max(expected_internal, 0)


@pytest.mark.parametrize("contacts", CONTACT_SETS[:3])
def test_internal_torques_cause_no_acceleration(robot: RobotModel, contacts) -> None:
    """(U N_s)ᵀ L*ᵀ Γ_int = 0 (Eq 46): internal-force torques produce zero acceleration."""
    rng = np.random.default_rng(7)
    q, v = random_state(robot, rng)
    robot.update(q, v)
    space = compute_contact_space(robot, [robot.robot.contacts[c] for c in contacts])
    gamma_int = space.internal_projector().T @ rng.normal(size=robot.n_actuated) * 50
    qdd_change = space.Psi[:, 6:] @ gamma_int
    assert np.abs(qdd_change).max() < 1e-9 * max(1.0, np.abs(gamma_int).max())


def test_strict_priorities_and_exact_top_task(robot: RobotModel) -> None:
    """The top task gets its reference acceleration; lower levels never change higher ones."""
    rng = np.random.default_rng(3)
    for _ in range(5):
        q, v = random_state(robot, rng)
        robot.update(q, v)
        space = compute_contact_space(robot, [robot.robot.contacts[c] for c in CONTACT_SETS[0]])
        levels = random_levels(robot, rng)
        full = prioritized_torques(space, levels, posture_reference=rng.normal(size=robot.n_actuated))
        acc_top = task_acceleration(robot, space, levels[0], full.torques)
        assert np.allclose(acc_top, levels[0].reference, atol=1e-7)
        for k in range(1, len(levels) + 1):
            partial = prioritized_torques(space, levels[:k])
            for upper in levels[:k]:
                with_lower = task_acceleration(robot, space, upper, full.torques)
                without_lower = task_acceleration(robot, space, upper, partial.torques)
                assert np.allclose(with_lower, without_lower, atol=1e-7), upper.name
        # Each level reaches its own reference when it has the DOFs to (it does here).
        for level in levels:
            assert np.allclose(task_acceleration(robot, space, level, full.torques), level.reference, atol=1e-6)
        assert all(np.isfinite(r.condition_number) for r in full.levels)


def test_internal_force_controller_hits_reference(robot: RobotModel) -> None:
    """Eq 57-58 on two flat feet: CoP moments and the tension reach the reference in the model."""
    rng = np.random.default_rng(11)
    q, v = random_state(robot, rng)
    robot.update(q, v)
    controller = WholeBodyController(robot)
    levels = random_levels(robot, rng)
    reference = InternalForceReference(tensions={"left_foot-right_foot": 12.5})
    cmd = controller.compute(levels, None, ["left_foot", "right_foot"], reference)
    space = controller.space
    model = internal_force_model(robot, space)
    wrenches = space.reaction_wrenches(cmd.raw_torques, robot.bias)
    achieved = model.W @ wrenches
    tension = model.labels.index("tension:left_foot-right_foot")
    assert achieved[tension] == pytest.approx(12.5, abs=1e-6)
    # 7 rows of rank 6: the left pseudo-inverse leaves a residual only in the one direction
    # the internal torques cannot reach (orthogonal to the range of D, Eq 53).
    D = model.W @ -(space.Jbar_s[6:].T @ space.Z)
    assert np.linalg.matrix_rank(D) == 6
    residual = achieved - cmd.internal_reference
    assert np.abs(D.T @ residual).max() < 1e-8 * np.abs(D).max() * max(1.0, np.abs(residual).max())


def test_a_level_fully_taken_by_a_higher_one_is_infeasible_and_harmless(robot: RobotModel) -> None:
    """A hand position below a hand pose on the same frame has nothing left: κ = ∞ (Eq 45), and
    its round-off Jacobian must not be inverted into huge torques."""
    rng = np.random.default_rng(5)
    q, v = random_state(robot, rng)
    robot.update(q, v)
    space = compute_contact_space(robot, [robot.robot.contacts[c] for c in CONTACT_SETS[0]])
    pose = TaskLevel(robot.frame_jacobian("right_hand").copy(), robot.frame_drift("right_hand").copy(),
                     rng.normal(size=6), name="pose")
    position = TaskLevel(robot.frame_jacobian("right_hand")[:3].copy(), robot.frame_drift("right_hand")[:3].copy(),
                         rng.normal(size=3), name="position")
    only_pose = prioritized_torques(space, [pose])
    both = prioritized_torques(space, [pose, position])
    assert np.isfinite(both.levels[0].condition_number)
    assert both.levels[1].condition_number == float("inf")
    assert both.levels[1].rank == 0
    assert np.allclose(both.torques, only_pose.torques, atol=1e-6)


def test_one_sided_levels_are_enforced_only_when_violated(robot: RobotModel) -> None:
    """A lower-bound level (repulsion field) is left out when the free motion already satisfies
    it, and enforced (its rows then hold with equality) when the free motion would violate it."""
    rng = np.random.default_rng(9)
    q, v = random_state(robot, rng)
    robot.update(q, v)
    controller = WholeBodyController(robot)
    hand = TaskLevel(robot.frame_jacobian("right_hand")[:3].copy(), robot.frame_drift("right_hand")[:3].copy(),
                     np.array([0.0, 0.0, -2.0]), name="hand")  # the hand wants to go down at 2 m/s²
    row = robot.frame_jacobian("right_hand")[2:3].copy()  # bound on the hand's vertical acceleration
    drift = robot.frame_drift("right_hand")[2:3].copy()
    loose = TaskLevel(row, drift, np.array([-5.0]), name="floor", one_sided=True)  # z̈ >= -5: holds
    tight = TaskLevel(row, drift, np.array([0.5]), name="floor", one_sided=True)  # z̈ >= 0.5: violated
    free = controller.compute([hand], None, ["left_foot", "right_foot"])
    with_loose = controller.compute([loose, hand], None, ["left_foot", "right_foot"])
    assert with_loose.levels[0].active is False
    assert np.allclose(with_loose.raw_torques, free.raw_torques)
    with_tight = controller.compute([tight, hand], None, ["left_foot", "right_foot"])
    assert with_tight.levels[0].active is True
    space = controller.space
    qdd = space.Psi[:, 6:] @ with_tight.raw_torques + space.free_acceleration
    assert (row @ qdd + drift)[0] == pytest.approx(0.5, abs=1e-6)


@pytest.mark.parametrize("tension", [8.0, 400.0])
def test_a_lean_model_tick_gives_the_same_command_and_space_as_one_that_keeps_its_operators(
        robot: RobotModel, tension: float) -> None:
    """Whether the model tick hands its operators back (``keep_model_operators``) or not, the
    torques, wrenches, κ and the contact space read after it are the same numbers; also when the
    request is pulled back and solved again (400 N pulling the standing robot's feet apart: the
    lean tick then computes its contact operators once more)."""
    plant = MujocoPlant(load_robot("g1"), joint_order=robot.joint_names)
    plant.reset()
    robot.update(*plant.state())  # standing at home: a pulled-back request has a feasible fallback
    levels = random_levels(robot, np.random.default_rng(23))
    reference = InternalForceReference(tensions={"left_foot-right_foot": tension})
    contacts = ["left_foot", "right_foot"]
    results = []
    for keep in (False, True):
        controller = WholeBodyController(robot)
        controller.keep_model_operators = keep
        command = controller.compute(levels, None, contacts, reference)
        space = controller.space
        assert (command.plan.applied_fraction < 1.0) == (tension > 100.0) and command.plan.fallback_feasible
        results.append((command.raw_torques, command.contacts[0].wrench_world,
                        [r.condition_number for r in command.levels],
                        command.internal_forces, command.plan.reference, space.Lambda_s, space.Psi_u,
                        space.Phi_tilde_inv, space.Z))
    for lean, kept in zip(*results):
        assert np.array_equal(np.asarray(lean), np.asarray(kept))


def joint_rows(robot: RobotModel, names: tuple[str, ...]) -> np.ndarray:
    rows = np.zeros((len(names), robot.nv))
    rows[np.arange(len(names)), [6 + robot.joint_index(name) for name in names]] = 1.0
    return rows


ARM = ("left_elbow_joint", "left_shoulder_pitch_joint", "left_wrist_pitch_joint")


def test_a_top_row_asking_what_the_stack_already_does_changes_no_torque(robot: RobotModel) -> None:
    """The identity behind smooth locks (``WholeBodyController._blend_rows``): joint rows put on
    top of a stack, each asked for the acceleration the stack already gives its joint, leave
    every torque as it was, posture included, even when the lower tasks need those joints."""
    rng = np.random.default_rng(3)
    for _ in range(4):
        q, v = random_state(robot, rng)
        robot.update(q, v)
        space = compute_contact_space(robot, [robot.robot.contacts[c] for c in CONTACT_SETS[0]])
        levels, posture = random_levels(robot, rng), rng.normal(size=robot.n_actuated)
        free = prioritized_torques(space, levels, posture)
        acceleration = space.Psi[:, 6:] @ free.torques + space.free_acceleration
        for names in (ARM[:1], ARM):
            rows = joint_rows(robot, names)
            lock = TaskLevel(rows, np.zeros(len(names)), rows @ acceleration, name="lock")
            locked = prioritized_torques(space, [lock, *levels], posture)
            assert np.abs(locked.torques - free.torques).max() < 1e-11 * np.abs(free.torques).max()
            other = TaskLevel(rows, np.zeros(len(names)), rows @ acceleration + 1.0, name="lock")
            assert np.abs(prioritized_torques(space, [other, *levels], posture).torques - free.torques).max() > 1e-3


def test_blended_rows_give_the_blend_of_the_torques_with_and_without_them(robot: RobotModel) -> None:
    """A row at weight w (``TaskLevel.activation``) makes the engine's torques, internal forces
    included, ``w Γ_with + (1 - w) Γ_without``; rows at weight 1 stay exact. The level is
    told the blended row's acceleration under the stack without it."""
    rng = np.random.default_rng(5)
    contacts, tension = ["left_foot", "right_foot"], InternalForceReference(tensions={"left_foot-right_foot": 10.0})
    rows, locked = joint_rows(robot, ARM[:2]), rng.normal(size=2) * 5

    def torques(levels: list[TaskLevel], posture: np.ndarray) -> np.ndarray:
        return WholeBodyController(robot).compute(levels, posture, contacts, tension).raw_torques.copy()

    for _ in range(3):
        q, v = random_state(robot, rng)
        robot.update(q, v)
        levels, posture = random_levels(robot, rng), rng.normal(size=robot.n_actuated)
        without = torques([TaskLevel(rows[:1], np.zeros(1), locked[:1].copy(), name="lock"), *levels], posture)
        with_both = torques([TaskLevel(rows, np.zeros(2), locked.copy(), name="lock"), *levels], posture)
        free = np.full(2, np.nan)
        blended_level = TaskLevel(rows, np.zeros(2), locked.copy(), name="lock", activation=np.array([1.0, 0.3]),
                                  free_acceleration=free)
        blended = torques([blended_level, *levels], posture)
        # to the internal-force planner's own tolerance (it plans for each stack's net wrench)
        assert np.abs(blended - (0.3 * with_both + 0.7 * without)).max() < 1e-7 * np.abs(with_both).max()
        assert np.abs(with_both - without).max() > 1e-2  # the row matters
        assert np.isnan(free[0]) and np.isfinite(free[1])  # told for the blended row only
        assert blended_level.reference[1] == pytest.approx(0.3 * locked[1] + 0.7 * free[1])


def test_a_row_starting_its_blend_while_another_blends_changes_no_torque(robot: RobotModel) -> None:
    """Rows blended at once are taken highest weight first (``_blend_rows``): a row entering at
    weight 0 while another is at 0.6 leaves the torques of that other one's blend as they were,
    and at a small weight changes them by little: no torque step when locks overlap."""
    rng = np.random.default_rng(8)
    contacts = ["left_foot", "right_foot"]
    rows, locked = joint_rows(robot, ARM[:2]), rng.normal(size=2) * 5
    q, v = random_state(robot, rng)
    robot.update(q, v)
    levels, posture = random_levels(robot, rng), rng.normal(size=robot.n_actuated)

    def torques(sel: list[int], weights: list[float]) -> np.ndarray:
        lock = TaskLevel(rows[sel].copy(), np.zeros(len(sel)), locked[sel].copy(), name="lock",
                         activation=np.array(weights))
        return WholeBodyController(robot).compute([lock, *levels], posture, contacts).raw_torques.copy()

    alone = torques([0], [0.6])
    scale = np.abs(alone).max()
    assert np.abs(torques([0, 1], [0.6, 0.0]) - alone).max() < 1e-10 * scale
    small, large = (np.abs(torques([0, 1], [0.6, w]) - alone).max() for w in (1e-3, 0.5))
    assert small < 1e-2 * large and large > 1e-3
