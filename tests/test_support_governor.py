"""A reach that runs into its joint limits stays on its feet: the levels' directions taken by the
locks above them are pushed gently (``controller.soft_inertia``) and the motion is slowed on the
ticks it would tip a sole (``controller.support_governor``). Checked by identities on the
recursion and on the plant: the low side reach of ``test_blocked_tasks`` with the joint limits
held falls unguarded and completes with ``guard: true``, its feet on the ground (MuJoCo's contacts)."""

from __future__ import annotations

import numpy as np
import pytest
from robot_states import random_state
from test_blocked_tasks import LOW_REACH
from test_engine_identities import joint_rows, task_acceleration

from wbosc.behaviors.format.loader import load_skill
from wbosc.behaviors.headless.run import HeadlessOptions, HeadlessRun, run_skill
from wbosc.controller.contact_estimates import INSIDE, NORMAL, estimate_table
from wbosc.controller.contact_space import compute_contact_space
from wbosc.controller.prioritized_control import prioritized_torques
from wbosc.controller.robot_model import RobotModel
from wbosc.controller.support_governor import COP_SHARE, feasible_scale, sole_margins, would_tip
from wbosc.controller.task_level import TaskLevel

LOW_REACH_HELD = LOW_REACH.replace("robot: g1\n", "robot: g1\njoint_limits: true\nguard: true\n", 1)
ARM = ("left_shoulder_pitch_joint", "left_shoulder_roll_joint", "left_shoulder_yaw_joint", "left_elbow_joint")


def test_a_level_whose_directions_locks_took_is_pushed_gently_and_the_priorities_stay_strict(
        robot: RobotModel) -> None:
    """Four left-arm joints locked above a left-hand position: the hand cannot get its whole
    reference (its force is softened), yet the locks get theirs exactly and the level below the
    hand changes neither the locks' nor the hand's acceleration (J̄*, N* exact)."""
    rng = np.random.default_rng(11)
    q, v = random_state(robot, rng)
    robot.update(q, v)
    space = compute_contact_space(robot, [robot.robot.contacts[c] for c in ("left_foot", "right_foot")])
    locks = TaskLevel(joint_rows(robot, ARM), np.zeros(len(ARM)), rng.normal(size=len(ARM)), name="locks")
    hand = TaskLevel(robot.frame_jacobian("left_hand")[:3].copy(), robot.frame_drift("left_hand")[:3].copy(),
                     rng.normal(size=3) * 5.0, name="hand")
    head = TaskLevel(robot.frame_jacobian("head")[3:5].copy(), robot.frame_drift("head")[3:5].copy(),
                     rng.normal(size=2), name="head")
    full = prioritized_torques(space, [locks, hand, head], soften=True)
    upper = prioritized_torques(space, [locks, hand], soften=True)
    assert np.allclose(task_acceleration(robot, space, locks, full.torques), locks.reference, atol=1e-7)
    exact = prioritized_torques(space, [locks, hand, head])
    assert np.allclose(task_acceleration(robot, space, hand, exact.torques), hand.reference, atol=1e-6)
    reached = task_acceleration(robot, space, hand, full.torques)
    assert not np.allclose(reached, hand.reference, atol=1e-3)  # softened: not demanded in full
    assert np.allclose(reached, task_acceleration(robot, space, hand, upper.torques), atol=1e-7)
    assert np.isfinite(full.levels[1].condition_number)


def test_sole_margins_are_the_cop_inside_test_of_eq_30_at_the_governed_share(robot: RobotModel) -> None:
    """A sole's margins are all non-negative exactly when Eq 16-17's CoP lies within COP_SHARE of
    its half-sizes with a positive normal force (``estimate_table``'s INSIDE on the shrunk sole),
    for tilted soles and any wrench; ``would_tip`` reads the same from the tick's own estimates."""
    rng = np.random.default_rng(2)
    half_sizes = np.array([robot.robot.contacts[c].size for c in ("left_foot", "right_foot")]) / 2.0
    anchors, row_starts, flat = rng.normal(size=(2, 3)), np.array([0, 6]), np.array([True, True])
    for _ in range(300):
        rotations = np.array([np.linalg.qr(rng.normal(size=(3, 3)))[0] for _ in range(2)])
        rotations *= np.sign(np.linalg.det(rotations))[:, None, None]  # proper rotations
        wrenches = rng.normal(size=12) * np.array([20, 20, 200, 10, 10, 5] * 2)
        margins = sole_margins(rotations, row_starts, flat, half_sizes, wrenches)
        table = estimate_table(rotations, anchors, flat.astype(np.int64), half_sizes * COP_SHARE, row_starts,
                               wrenches, 0.8)
        for contact in range(2):
            inside = bool(table[contact, INSIDE]) and table[contact, NORMAL] > 0
            assert bool(np.all(margins[5 * contact:5 * contact + 5] >= 0)) == inside
        estimates = estimate_table(rotations, anchors, flat.astype(np.int64), half_sizes, row_starts, wrenches, 0.8)
        assert would_tip(flat, half_sizes, estimates) == bool(np.any(margins < 0))  # the governor's quick test


def test_the_feasible_scale_is_the_largest_that_keeps_the_violated_margins() -> None:
    rng = np.random.default_rng(4)
    for _ in range(500):
        still = rng.uniform(0.1, 2.0, size=6)
        asked = rng.normal(size=6)
        scale = feasible_scale(asked, still)
        at_scale = still + scale * (asked - still)
        assert 0.0 <= scale <= 1.0
        assert np.all(at_scale[asked < 0] >= -1e-12)
        assert scale == 1.0 if np.all(asked >= 0) else np.isclose(at_scale[asked < 0].min(), 0.0, atol=1e-12)
    assert feasible_scale(np.array([-1.0, 1.0]), np.array([-0.5, 1.0])) == 0.0  # even holding tips


def low_reach(folder, guard: bool) -> HeadlessRun:
    path = folder / "low_reach.yaml"
    path.write_text(LOW_REACH_HELD.replace("guard: true", f"guard: {str(guard).lower()}"))
    options = HeadlessOptions(path, duration=6.0, out=folder / "out", quiet=True, record=False, plots=False,
                              settle=0.1)
    return run_skill(load_skill(path), options)


@pytest.fixture(scope="module")
def guarded(tmp_path_factory: pytest.TempPathFactory) -> HeadlessRun:
    return low_reach(tmp_path_factory.mktemp("guarded"), guard=True)


def test_a_low_reach_into_its_joint_limits_stands_with_its_feet_down(guarded: HeadlessRun) -> None:
    """Both feet stay in contact on the plant (MuJoCo's contact forces), nothing saturates, the
    reach is reported blocked and the skill goes back and completes; the governor did work."""
    metrics = guarded.metrics
    assert metrics["completed"] and not metrics["fell"]
    assert metrics["final_state"] == "done"
    for contact in ("left_foot", "right_foot"):
        assert metrics["contacts"][contact]["lost_ticks"] == 0, contact
    assert metrics["saturated_ticks"] == 0
    assert any(e["task"] == "right_hand" and e["state"] == "reach" for e in metrics["blocked"])
    assert [r.to_state for r in guarded.runner.log][:3] == ["reach", "back", "done"]
    assert metrics["support_governor"]["governed_ticks"] > 0
    assert metrics["support_governor"]["scale_min"] < 1.0


def test_without_the_guard_the_same_reach_falls(tmp_path) -> None:
    """The ablation: the same skill with `guard: false` (the seed's exact recursion) tips over."""
    metrics = low_reach(tmp_path, guard=False).metrics
    assert metrics["fell"] and not metrics["completed"]
    assert metrics["support_governor"]["governed_ticks"] == 0
