"""The engine's prioritized torques against an independent dense reference written from the seed
(``seed_reference``: SVD pseudo-inverses, KKT solves, its own Pinocchio data), at random states
with conflicting levels: more rows than the contacts leave free, and levels partly or wholly
absorbed by higher ones or by the contacts."""

from __future__ import annotations

import numpy as np
import pytest
import seed_reference as ref
from robot_states import random_state

from wbosc.controller.engine import WholeBodyController
from wbosc.controller.robot_model import RobotModel
from wbosc.controller.task_level import TaskLevel

CONTACT_SETS = [
    ("left_foot", "right_foot"),
    ("left_foot",),
    ("left_foot", "right_foot", "right_hand"),
    ("left_foot", "right_foot", "left_hand", "right_hand"),
]
STATES = 4
#: Bounds relative to the largest torque / acceleration, a small factor above the worst measured
#: over these cases: torques 4.3e-12, κ 5.3e-12, hierarchical least squares 1.7e-10, internal
#: torques' accelerations 3e-14.
TORQUE_TOLERANCE = 1e-10
KAPPA_TOLERANCE = 1e-10
LEXICOGRAPHIC_TOLERANCE = 3e-9
INTERNAL_TOLERANCE = 1e-12


def conflicting_levels(robot: RobotModel, rng: np.random.Generator, force_level: bool) -> list[TaskLevel]:
    """36 rows in five levels: CoM + right hand position; the right hand pose (half of it already
    taken); torso orientation + head position; left hand position + pelvis orientation; twelve
    random rows (only the few DOFs the others leave). Optionally the third level is force
    controlled (Eq 42)."""

    def rows(frame: str, part: slice = slice(None)) -> tuple[np.ndarray, np.ndarray]:
        return robot.frame_jacobian(frame)[part].copy(), robot.frame_drift(frame)[part].copy()

    def level(name: str, blocks: list[tuple[np.ndarray, np.ndarray]], force: bool = False) -> TaskLevel:
        J = np.vstack([b[0] for b in blocks])
        return TaskLevel(J, np.concatenate([b[1] for b in blocks]), rng.normal(scale=2.0, size=J.shape[0]),
                         force_control=force, name=name)

    com = (robot.com_jacobian().copy(), robot.com_drift().copy())
    linear, angular = slice(0, 3), slice(3, 6)
    random_rows = rng.normal(size=(12, robot.nv))
    return [
        level("com+hand", [com, rows("right_hand", linear)]),
        level("hand_pose", [rows("right_hand")]),
        level("torso+head", [rows("torso", angular), rows("head", linear)], force=force_level),
        level("left_hand+pelvis", [rows("left_hand", linear), rows("pelvis", angular)]),
        level("random", [(random_rows, rng.normal(size=12))]),
    ]


def reference_inputs(robot: RobotModel, q: np.ndarray, v: np.ndarray, contacts: tuple[str, ...],
                     levels: list[TaskLevel]) -> tuple[ref.Dynamics, list[ref.Level]]:
    frames = [(f"contact:{c}", robot.robot.contacts[c].dim) for c in contacts]
    return (ref.dynamics(robot.model, q, v, frames),
            [ref.Level(lv.jacobian, lv.drift, lv.reference, lv.force_control) for lv in levels])


def cases():
    for contacts in CONTACT_SETS:
        for force_level in (False, True):
            yield pytest.param(contacts, force_level, id=f"{'+'.join(contacts)}{'-force' if force_level else ''}")


@pytest.mark.parametrize("contacts,force_level", list(cases()))
def test_engine_matches_the_dense_seed_reference(robot: RobotModel, contacts, force_level) -> None:
    rng = np.random.default_rng(2 * CONTACT_SETS.index(contacts) + force_level)
    controller = WholeBodyController(robot, regulate_internal_forces=False)
    free_dof = robot.nv - sum(robot.robot.contacts[c].dim for c in contacts)
    for _ in range(STATES):
        q, v = random_state(robot, rng)
        robot.update(q, v)
        levels = conflicting_levels(robot, rng, force_level)
        assert sum(lv.jacobian.shape[0] for lv in levels) > free_dof  # more rows than free DOF
        posture = rng.normal(size=robot.n_actuated)
        d, ref_levels = reference_inputs(robot, q, v, contacts, levels)
        expected = ref.prioritized_torques(d, ref_levels, posture)
        # the comparison is well posed only with a clear gap between kept and lost directions
        for sv in expected.relative_singular_values:
            assert not np.any((sv > 1e-7) & (sv < 1e-4)), sv
        assert sum(expected.ranks) == free_dof  # the levels use every DOF the contacts leave
        assert expected.ranks[1] == 3 and 0 < expected.ranks[-1] < 12  # levels partly absorbed

        command = controller.compute(levels, posture, contacts)
        assert command.fault is None
        scale = np.abs(expected.torques).max()
        assert np.abs(command.raw_torques - expected.torques).max() < TORQUE_TOLERANCE * scale
        for result, rank, kappa, level_torque in zip(command.levels, expected.ranks, expected.kappas,
                                                     expected.level_torques):
            assert result.rank == rank, result.name
            assert result.condition_number == pytest.approx(kappa, rel=KAPPA_TOLERANCE), result.name
            assert np.abs(result.torque - level_torque).max() < TORQUE_TOLERANCE * scale, result.name


@pytest.mark.parametrize("contacts", CONTACT_SETS[:3])
def test_task_accelerations_are_the_lexicographic_optimum(robot: RobotModel, contacts) -> None:
    """Strict priorities, checked without the torque recursion: each level's acceleration in
    MuJoCo-free KKT dynamics equals the hierarchical least-squares optimum over every contact-
    consistent acceleration (higher levels kept at theirs), whatever metric the engine uses."""
    rng = np.random.default_rng(len(contacts) + 40)
    controller = WholeBodyController(robot, regulate_internal_forces=False)
    with_internal = WholeBodyController(robot, regulate_internal_forces=True)
    for _ in range(STATES):
        q, v = random_state(robot, rng)
        robot.update(q, v)
        levels = conflicting_levels(robot, rng, force_level=False)
        d, ref_levels = reference_inputs(robot, q, v, contacts, levels)
        optimum = ref.lexicographic_accelerations(d, ref_levels)
        command = controller.compute(levels, None, contacts)
        acceleration = ref.constrained_acceleration(d, command.raw_torques)
        for level, best in zip(levels, optimum):
            achieved = level.jacobian @ acceleration + level.drift
            assert np.abs(achieved - best).max() < LEXICOGRAPHIC_TOLERANCE * max(1.0, np.abs(best).max()), level.name
        # the top level is met exactly unless it asks a contact to move; the random one is not met
        if "right_hand" not in contacts:
            assert np.allclose(optimum[0], levels[0].reference, atol=1e-8)
        assert np.abs(optimum[-1] - levels[-1].reference).max() > 0.1
        # internal-force torques (Eq 47-48) change no acceleration
        internal = with_internal.compute(levels, None, contacts)
        moved = ref.constrained_acceleration(d, internal.raw_torques)
        assert np.abs(moved - acceleration).max() < INTERNAL_TOLERANCE * max(1.0, np.abs(acceleration).max())
        if len(contacts) > 1:
            assert np.abs(internal.raw_torques - command.raw_torques).max() > 1e-3  # they did act


def test_reference_free_acceleration_is_eq_7(robot: RobotModel) -> None:
    """The reference's own consistency: the KKT solve at Γ = 0 is Eq 7's
    ϑ̇_0 = -A⁻¹ (N_sᵀ (b + g) + J_sᵀ Λ_s J̇_s v), and contact points do not accelerate."""
    rng = np.random.default_rng(2)
    q, v = random_state(robot, rng)
    d, _ = reference_inputs(robot, q, v, CONTACT_SETS[0], [])
    ops = ref.contact_operators(d)
    eq7 = -ops["Ainv"] @ (ops["Ns"].T @ d.h + d.Js.T @ ops["Lambda_s"] @ d.dJs_v)
    kkt = ref.constrained_acceleration(d, np.zeros(robot.n_actuated))
    assert np.allclose(kkt, eq7, atol=1e-9 * np.abs(eq7).max())
    assert np.allclose(d.Js @ kkt + d.dJs_v, 0.0, atol=1e-9 * np.abs(d.dJs_v).max())
