"""Every registered task type's Jacobian and drift J̇ v against finite differences on the real G1
model, along q(t) = q ⊕ t v with constant v (so ϑ̇ = 0 and the task acceleration is J̇ v):

* J v = d/dt of the task's coordinate: for most tasks with a goal, minus the rate of the task's
  own error with the goal held at t = 0 (so the rows describe exactly what the PD policy closes,
  on rotations too, where the error's log map has unit derivative at zero error); for the gaze,
  whose coordinate is the head orientation (Table 1), the turn of its axis ``Pᵀ (u × u̇)``;
* J̇ v = d/dt (J(q(t)) v), which holds for every task whatever its coordinate.

A new task type must be added to ``CASES`` (the coverage test fails until it is).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import pytest
from robot_states import along, random_state

from wbosc.controller.robot_model import RobotModel
from wbosc.primitives.policies import PDPolicy
from wbosc.primitives.registry import TASK_TYPES
from wbosc.primitives.task import Task
from wbosc.primitives.tasks.gaze_task import normal_pair
from wbosc.primitives.tasks.hand_pair import hand_pair_state
from wbosc.primitives.tasks.position_task import PositionTask

EPS = 1e-6  # central differences of the coordinate (J v)
EPS_J = 1e-6  # central differences of J v (J̇ v)
SEEDS = (0, 1, 2)
#: Worst FD mismatches measured over these cases (relative to max(1, |value|)): J v 2.4e-10,
#: J̇ v 1.7e-9 (the obstacle's, truncation error of the differences). Bounds sit a small factor
#: above. (Before the gaze fix of issue 8 its J̇ v missed by more than 100 %.)
RATE_TOLERANCE = 2e-9
DRIFT_TOLERANCE = 1e-8


def _error_coordinate(task: Task, robot: RobotModel) -> np.ndarray:
    return -task.compute_error(robot)


def _distance(task: Task, robot: RobotModel) -> np.ndarray:
    return task.current(robot)


def _gaze_axis(task: Task, robot: RobotModel) -> np.ndarray:
    return robot.frame_placement(task.frame).rotation @ task.axis


def _gaze_turn(task: Task, robot: RobotModel, axis_rate: np.ndarray) -> np.ndarray:
    """Pᵀ (u × u̇): the rotation rate of the gaze axis in the task's two coordinates."""
    u = _gaze_axis(task, robot)
    return normal_pair(u).T @ np.cross(u, axis_rate)


def _along_axis(task: Task, robot: RobotModel) -> np.ndarray:
    """A force task's coordinate: its frame's position along the force's axis."""
    return np.array([task.axis @ robot.frame_placement(task.frame).translation])


def _minus_hand_distance(task: Task, robot: RobotModel) -> np.ndarray:
    return np.array([-hand_pair_state(robot, task.right, task.left).length])


def _near_limits(robot: RobotModel, q: np.ndarray, v: np.ndarray, task: Task) -> None:
    """Two guarded joints inside their limit zones, moving towards the limits: they lock."""
    for name, side in (("right_elbow_joint", -1), ("left_wrist_pitch_joint", 1)):
        j = robot.joint_index(name)
        q[7 + j] = robot.lower_limits[j] + 0.05 if side < 0 else robot.upper_limits[j] - 0.05
        v[6 + j] = 0.4 * side


def _obstacle_near_the_hand(robot: RobotModel, q: np.ndarray, v: np.ndarray, task: Task) -> None:
    robot.update(q, v)
    task.set_obstacle(robot.frame_placement("right_hand").translation + [0.1, -0.05, 0.02], 0.05)


@dataclass
class Case:
    type: str
    config: dict
    coordinate: Callable[[Task, RobotModel], np.ndarray] = _error_coordinate
    #: the task rate from the coordinate's derivative (at t = 0), when they differ
    rate_from: Callable[[Task, RobotModel, np.ndarray], np.ndarray] | None = None
    prepare: Callable[[RobotModel, np.ndarray, np.ndarray, Task], None] | None = None
    rows: int | None = None  # expected row count, when it depends on the state
    id: str = field(default="")


CASES = [
    Case("com", {}),
    Case("com", {"axes": "xz"}, id="com-xz"),
    Case("position", {"frame": "right_hand"}),
    Case("position", {"frame": "right_tool", "axes": "xy"}, id="position-xy"),
    Case("force", {"frame": "right_tool", "axis": [0.0, 0.6, -0.8]}, coordinate=_along_axis),
    Case("orientation", {"frame": "torso"}),
    Case("pose", {"frame": "left_hand"}),
    Case("gaze", {}, coordinate=_gaze_axis, rate_from=_gaze_turn),
    Case("gaze", {"frame": "right_hand", "axis": [0.0, 0.6, 0.8]}, coordinate=_gaze_axis, rate_from=_gaze_turn,
         id="gaze-hand"),
    Case("posture", {"joints": ["waist_yaw_joint", "left_knee_joint", "right_elbow_joint"]}),
    Case("joint_limits", {"joints": ["right_elbow_joint", "left_wrist_pitch_joint", "left_knee_joint"]},
         prepare=_near_limits, rows=2),
    Case("obstacle", {"spheres": [{"frame": "right_hand", "offset": [0.02, 0.01, -0.03], "radius": 0.04},
                                  {"frame": "torso", "offset": [0.05, 0.0, 0.2], "radius": 0.1}]},
         coordinate=_distance, prepare=_obstacle_near_the_hand, rows=1),
    Case("self_collision", {"frame_a": "right_hand", "offset_a": [0.01, 0.0, 0.0], "radius_a": 0.03,
                            "frame_b": "torso", "offset_b": [0.05, 0.02, 0.15], "radius_b": 0.1},
         coordinate=_distance, rows=1),
    Case("object_position", {}),
    Case("object_orientation", {}),
    Case("dual_hand_tension", {}, coordinate=_minus_hand_distance),
]


def test_every_registered_task_type_is_covered() -> None:
    assert {case.type for case in CASES} == set(TASK_TYPES)


def _rate_mismatch(predicted: np.ndarray, measured: np.ndarray) -> float:
    return float(np.abs(predicted - measured).max() / max(1.0, np.abs(measured).max()))


@pytest.mark.parametrize("seed", SEEDS)
@pytest.mark.parametrize("case", CASES, ids=lambda c: c.id or c.type)
def test_jacobian_and_drift_match_finite_differences(robot: RobotModel, case: Case, seed: int) -> None:
    rng = np.random.default_rng(seed)
    q, v = random_state(robot, rng)
    task = TASK_TYPES[case.type].from_config(case.type, case.config, robot)
    if case.prepare is not None:
        case.prepare(robot, q, v, task)
    along(robot, q, v, 0.0)
    task.hold(robot)
    J, drift = (np.array(a) for a in task.compute_jacobian(robot))  # copies: some are views of model data
    assert J.shape == (case.rows if case.rows is not None else task.dim, robot.nv)
    assert drift.shape == (J.shape[0],)

    def coordinate(t: float) -> np.ndarray:
        along(robot, q, v, t)
        return case.coordinate(task, robot)

    def rate(t: float) -> np.ndarray:
        along(robot, q, v, t)
        return task.compute_jacobian(robot)[0] @ v

    measured_rate = (coordinate(EPS) - coordinate(-EPS)) / (2 * EPS)
    measured_drift = (rate(EPS_J) - rate(-EPS_J)) / (2 * EPS_J)
    if case.rate_from is not None:
        along(robot, q, v, 0.0)
        measured_rate = case.rate_from(task, robot, measured_rate)
    assert _rate_mismatch(J @ v, measured_rate) < RATE_TOLERANCE, (J @ v, measured_rate)
    assert _rate_mismatch(drift, measured_drift) < DRIFT_TOLERANCE, (drift, measured_drift)


#: The cases a primitive stacks (rows fixed), each free and velocity-capped (but a force-controlled
#: task's PID, which has no velocity cap).
STACKED = [pytest.param(case, capped, id=f"{case.id or case.type}-{'capped' if capped else 'free'}")
           for case in CASES if not TASK_TYPES[case.type].ROWS_VARY
           for capped in (False, True) if not (capped and TASK_TYPES[case.type].FORCE_CONTROL)]


@pytest.mark.parametrize(("case", "capped"), STACKED)
def test_evaluating_into_a_stack_gives_what_evaluate_gives(robot: RobotModel, case: Case, capped: bool) -> None:
    """``evaluate_into`` and ``evaluate`` (one compiled call for the standard tasks, ``COMPILED_ROWS``;
    for the others ``evaluate`` and a copy) against ``compose`` (``compute_jacobian``,
    ``compute_error`` and the policy) or the task's own ``evaluate``: the same numbers, bit for bit,
    with a goal off the current value, moving, and the PD's velocity cap."""
    task = TASK_TYPES[case.type].from_config(case.type, case.config, robot)
    rng = np.random.default_rng(7)
    q, v = random_state(robot, rng)
    robot.update(q, v)
    task.hold(robot)
    if task.goal_size:
        goal = task.goal_vector() + rng.normal(scale=0.1, size=task.goal_size)
        task.set_goal_vector(goal, rng.normal(size=task.goal_size), rng.normal(size=task.goal_size))
    if capped:
        assert isinstance(task.policy, PDPolicy)
        task.policy.max_velocity = 0.05
    level = task.compose(robot) if task.COMPILED_ROWS else task.evaluate(robot)
    expected = [np.array(a) for a in (level.jacobian, level.drift, level.reference, task.error, task.velocity_error)]
    jacobian, drift, reference = (np.full((task.dim, robot.nv), np.nan), np.full(task.dim, np.nan),
                                  np.full(task.dim, np.nan))
    task.evaluate_into(robot, jacobian, drift, reference)
    for name, got, want in zip(("jacobian", "drift", "reference", "error", "velocity error"),
                               (jacobian, drift, reference, task.error, task.velocity_error), expected):
        np.testing.assert_array_equal(got, want, err_msg=name)
    assert task.reference is reference
    level = task.evaluate(robot)  # a compiled task's own rows: the same numbers again
    for name, got, want in zip(("jacobian", "drift", "reference"), (level.jacobian, level.drift, level.reference),
                               expected):
        np.testing.assert_array_equal(got, want, err_msg=name)


def test_a_subclass_redefining_its_coordinates_composes_its_rows(robot: RobotModel) -> None:
    """The compiled rows a subclass would inherit compute its parent's coordinates: a subclass that
    redefines them evaluates by ``compose`` (and ``evaluate_into`` through it)."""
    class Offset(PositionTask):
        def compute_error(self, robot: RobotModel) -> np.ndarray:
            return super().compute_error(robot) + 1.0

    task = Offset("offset", frame="right_hand")
    robot.update(*random_state(robot, np.random.default_rng(8)))
    task.hold(robot)
    assert not Offset.COMPILED_ROWS and PositionTask.COMPILED_ROWS
    jacobian, drift, reference = np.zeros((3, robot.nv)), np.zeros(3), np.zeros(3)
    task.evaluate_into(robot, jacobian, drift, reference)
    np.testing.assert_array_equal(task.error, np.ones(3))  # its own error, not the parent's zero
    np.testing.assert_array_equal(task.evaluate(robot).reference, reference)
