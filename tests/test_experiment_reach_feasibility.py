"""Seed Fig. 10 (``wbosc experiments --only fig10``): a reach beyond the joint limits and balance,
run once on real MuJoCo. Its figures are measured on the plant; the uncontrollable direction it
reports is checked by moving the model along the prioritized Jacobian's weakest motion and
measuring the hand by forward kinematics (finite differences), not by the Jacobian itself."""

from __future__ import annotations

import json
import re

import numpy as np
import pinocchio as pin
import pytest
import viser

from wbosc.behaviors.tools.experiments import reach_feasibility
from wbosc.behaviors.tools.experiments.reach_feasibility import Sample
from wbosc.behaviors.tools.experiments.report import as_json, write_report
from wbosc.controller.robot_description import load_robot
from wbosc.controller.robot_model import RobotModel
from wbosc.gui.uncontrollable_view import ARROW_LENGTH, COLOR, UncontrollableView

EPSILON = 1e-5  # rad of joint motion: small enough for first order, large against rounding


@pytest.fixture(scope="module")
def reach(tmp_path_factory):
    out = tmp_path_factory.mktemp("fig10")
    run, probe = reach_feasibility.measure(out)
    return run, probe, reach_feasibility.figures_of(run, probe)


def test_the_reach_becomes_infeasible_as_joints_lock_and_the_robot_keeps_its_balance(reach) -> None:
    run, probe, figures = reach
    assert not figures["fell"] and figures["completed"], run.runner.failed
    assert figures["kappa_start"] < 6.0 < figures["kappa_threshold"] == 20.0  # measured 4.05: well conditioned
    assert figures["reported_infeasible"] and figures["blocked_at_s"] - figures["infeasible_at_s"] == pytest.approx(
        0.02, abs=0.0015)  # the skill's `for: 0.02`
    locked = figures["joints_locked_at_infeasible"]
    assert locked and set(locked) <= {"waist_roll_joint", "waist_pitch_joint", "waist_yaw_joint"} | {
        j for j in run.runner.robot.joint_names if "hip" in j or j.startswith("right_")}
    for joint, margin in figures["joint_stop_margins_at_infeasible_rad"].items():  # plant angles, at the lock
        assert 0.0 < margin < 0.1, (joint, margin)  # margin 0.05 in the skill
    s = probe.series
    reach_ticks = s["reach"] > 0.5
    assert np.isnan(s["angle"][reach_ticks & (s["kappa"] <= 20.0)]).all()  # no direction reported while feasible
    assert figures["uncontrollable_to_object_deg"] < 30.0  # measured 24°: it points at the ball
    assert 0.05 < figures["hand_distance_at_infeasible_m"] < figures["hand_distance_start_m"]  # moved, not there


def _frame_positions(robot: RobotModel, q: np.ndarray, frames: list[str]) -> np.ndarray:
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, q)
    return np.array([data.oMf[robot.frame_id(frame)].translation for frame in frames])


def _moved(robot: RobotModel, sample: Sample, joint_motion: np.ndarray, frames: list[str]) -> np.ndarray:
    """Displacement of each frame (forward kinematics) when the model moves by ``joint_motion``
    (constrained joint velocities × 1 s), taken to generalized velocities consistent with the
    contacts, ``UN̄_s ϑ = Ψ Uᵀ (Φ + Z Zᵀ)⁻¹ ϑ`` (Eq 12)."""
    v = sample.Psi_u @ (sample.Phi_tilde_inv @ joint_motion)
    q = pin.integrate(robot.model, sample.q, v)
    return _frame_positions(robot, q, frames) - _frame_positions(robot, sample.q, frames)


def _prioritized_jacobian(sample: Sample) -> tuple[np.ndarray, np.ndarray]:
    """``J*_{k|prec(k)}`` of the hand's level and ``N*_prec(k)`` (Eq 15, 36, 43), from the
    definitions with numpy (not the engine's kernels): ``J*_i = J_i Ψ Uᵀ (Φ + Z Zᵀ)⁻¹``, ``J*_{i|prec}
    = J*_i N*_prec(i)``, ``Λ*_i = (J*_{i|prec} Φ J*_{i|prec}ᵀ)⁺``, ``J̄*_i = Φ J*_{i|prec}ᵀ Λ*_i`` and
    ``N*_prec(i+1) = N*_prec(i) - J̄*_i J*_{i|prec}``."""
    star = sample.jacobians @ sample.Psi_u @ sample.Phi_tilde_inv
    null_space = np.eye(sample.Phi.shape[0])
    start = 0
    for index, end in enumerate(int(e) for e in sample.level_ends):
        prioritized = star[start:end] @ null_space
        if index == sample.level:
            return prioritized, null_space
        inertia = np.linalg.pinv(prioritized @ sample.Phi @ prioritized.T)
        null_space = null_space - sample.Phi @ prioritized.T @ inertia @ prioritized
        start = end
    raise AssertionError("the hand's level is not among the sampled levels")


def test_the_reported_direction_is_one_the_reach_cannot_move_in_by_finite_differences(reach) -> None:
    """At the first tick past the threshold: the hand's prioritized Jacobian ``J*_{k|prec} =
    J*_k N*_prec`` (Eq 36) rebuilt from the engine's levels; its weakest right singular vector
    ``v_min`` is the joint motion that moves the hand most along the reported direction ``u``
    among all motions the higher levels (joint locks, balance) leave free. Moving the model by
    ``ε N*_prec v_min`` moves the hand (forward kinematics) by ``σ_min ε`` only: less than 1/20 of
    what the strongest motion does, while the CoM (a higher level) and the feet stay put."""
    _, probe, figures = reach
    sample = probe.sample
    assert sample is not None
    robot = RobotModel(load_robot("g1"))
    prioritized, null_space = _prioritized_jacobian(sample)
    left, values, right = np.linalg.svd(prioritized, full_matrices=False)
    assert abs(left[:, -1] @ sample.direction) == pytest.approx(1.0, abs=1e-6)  # the one reported, up to sign
    assert values[0] / values[-1] > figures["kappa_threshold"]
    frames = [sample.frame, "left_foot", "right_foot"]
    weak = _moved(robot, sample, EPSILON * null_space @ right[-1], frames)
    strong = _moved(robot, sample, EPSILON * null_space @ right[0], frames)
    # first order: the hand moves as the prioritized Jacobian says, σ_i ε along u_i
    np.testing.assert_allclose(weak[0], EPSILON * values[-1] * left[:, -1], atol=1e-3 * EPSILON * values[0])
    np.testing.assert_allclose(strong[0], EPSILON * values[0] * left[:, 0], atol=1e-3 * EPSILON * values[0])
    assert np.linalg.norm(weak[0]) < np.linalg.norm(strong[0]) / figures["kappa_threshold"]
    assert abs(weak[0] @ sample.direction) < np.linalg.norm(strong[0]) / figures["kappa_threshold"]
    assert np.abs(weak[1:]).max() < 1e-3 * np.linalg.norm(strong[0])  # the feet do not move
    com = robot.model.createData()
    com_moved = pin.centerOfMass(robot.model, com, pin.integrate(
        robot.model, sample.q, sample.Psi_u @ (sample.Phi_tilde_inv @ (EPSILON * null_space @ right[-1])))).copy()
    assert np.linalg.norm(com_moved - pin.centerOfMass(robot.model, com, sample.q)) < 1e-3 * np.linalg.norm(strong[0])


def test_telemetry_and_the_log_carry_the_uncontrollable_direction_while_infeasible(reach) -> None:
    run, probe, figures = reach
    sample = probe.sample
    hand = next(task for task in sample.telemetry_tasks if task["name"] == reach_feasibility.HAND)
    assert hand["infeasible"] and hand["condition_number"] > figures["kappa_threshold"]
    assert len(hand["uncontrollable"]) == 1  # one weak direction (σ_2 is far from σ_1 / 20)
    assert abs(np.dot(hand["uncontrollable"][0], sample.direction)) == pytest.approx(1.0, abs=1e-3)
    robot = RobotModel(load_robot("g1"))
    np.testing.assert_allclose(hand["at"], _frame_positions(robot, sample.q, [sample.frame])[0], atol=1e-9)
    assert all(task["uncontrollable"] == [] and task["at"] is None
               for task in sample.telemetry_tasks if task is not hand)
    log = np.genfromtxt(run.out / "log.csv", delimiter=",", names=True, dtype=None, encoding="utf-8", deletechars="")
    logged = np.isfinite(log["uncontrollable_x:right_hand"])
    kappa = log["kappa:right_hand"]
    assert logged.any() and np.array_equal(logged, np.isfinite(kappa) & (kappa > figures["kappa_threshold"]))
    for row in np.flatnonzero(logged):
        direction = [log[f"uncontrollable_{axis}:right_hand"][row] for axis in "xyz"]
        assert np.linalg.norm(direction) == pytest.approx(1.0, abs=1e-6)


def test_the_gui_draws_red_arrows_at_the_hand_along_the_direction(reach) -> None:
    """The GUI's view on a real viser server, fed the telemetry of the infeasible tick."""
    _, probe, _ = reach
    sample = probe.sample
    server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    try:
        view = UncontrollableView(server)
        view.update(sample.telemetry_tasks)
        hand = next(task for task in sample.telemetry_tasks if task["name"] == reach_feasibility.HAND)
        points = np.asarray(view.arrows.points)
        assert points.shape == (2, 2, 3)
        np.testing.assert_allclose(points[:, 0], [hand["at"]] * 2, atol=1e-6)
        np.testing.assert_allclose(points[0, 1] - points[0, 0], ARROW_LENGTH * sample.direction, atol=1e-4)
        np.testing.assert_allclose(points[1, 1] - points[1, 0], -ARROW_LENGTH * sample.direction, atol=1e-4)
        assert np.all(np.asarray(view.arrows.colors).reshape(-1, 3) == COLOR)  # red
        view.update([{**task, "uncontrollable": [], "at": None} for task in sample.telemetry_tasks])  # feasible again
        assert view.arrows is None
    finally:
        server.stop()


def test_the_report_and_json_carry_fig10_with_the_seed_beside_ours(reach, tmp_path) -> None:
    run, probe, figures = reach
    result = reach_feasibility.result_of(run, probe)
    assert result.passed and result.figures == figures
    report = write_report([result], run.out.parent).read_text()
    assert re.search(r"\| fig10: task feasibility during a reach \| Fig\. 10 \| .+ \| κ 4\.\d at the start, past 20 at "
                     r".+ locked; reported infeasible: yes; uncontrollable direction \[.+\] "
                     r"at \d+\.\d° of the ball, .+ "
                     r"\| \*\*PASS\*\* \|", report)
    assert (run.out / "fig10.png").stat().st_size > 10_000 and f"({run.out.name}/fig10.png)" in report
    data = json.loads(as_json([result]))["fig10"]
    assert data["passed"] and all(data["targets"].values())
    assert data["uncontrollable_to_object_deg"] == pytest.approx(figures["uncontrollable_to_object_deg"])
