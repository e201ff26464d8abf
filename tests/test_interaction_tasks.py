"""Dual-arm augmented object (seed Sec. 4.3, Eq 60-69) and the force policy of Eq 42: Jacobians
against finite differences on the real G1 model, the seed's operator identities, and a two-hand
grasp of a free box in MuJoCo (torque motors only, force sensed from the simulated contacts)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from robot_states import along, random_state

from wbosc.controller.mujoco_plant import MujocoPlant
from wbosc.controller.robot_description import load_robot
from wbosc.controller.robot_model import RobotModel
from wbosc.controller.scene import SceneObject
from wbosc.primitives.action_primitive import ActionPrimitive
from wbosc.primitives.policies import PIDForcePolicy
from wbosc.primitives.registry import TASK_TYPES
from wbosc.primitives.servo import ServoLoop
from wbosc.primitives.tasks.com_task import CoMTask
from wbosc.primitives.tasks.dual_hand_tension_task import DualHandTensionTask
from wbosc.primitives.tasks.hand_pair import hand_pair_state, measured_tension, orientation_rows, tension_row
from wbosc.primitives.tasks.object_orientation_task import ObjectOrientationTask
from wbosc.primitives.tasks.object_position_task import ObjectPositionTask
from wbosc.primitives.tasks.orientation_task import OrientationTask
from wbosc.primitives.tasks.position_task import PositionTask
from wbosc.primitives.tasks.posture_task import PostureTask
from wbosc.primitives.trajectories import Ramp

EPS = 1e-6
H = 1e-4
FEET = ["left_foot", "right_foot"]


def hands(robot: RobotModel):
    return hand_pair_state(robot, "right_hand", "left_hand")


# -- Jacobians and identities -----------------------------------------------------------------------
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_object_orientation_jacobian_and_drift(robot: RobotModel, seed: int) -> None:
    """Eq 62-66: J_ori v is the (x_v, z_v) components of the line's angular velocity
    ω = u × u̇ (u̇ by central differences), and J̇_ori v = d/dt (J_ori(q)) v."""
    q, v = random_state(robot, np.random.default_rng(seed))
    task = ObjectOrientationTask("object_ori")
    along(robot, q, v, 0.0)
    s = hands(robot)
    J, drift = task.compute_jacobian(robot)
    along(robot, q, v, EPS)
    u_plus = hands(robot).u
    along(robot, q, v, -EPS)
    u_minus = hands(robot).u
    u_dot = (u_plus - u_minus) / (2 * EPS)
    omega = np.cross(s.u, u_dot)
    assert np.allclose(J @ v, [s.x @ omega, s.z @ omega], atol=1e-6)
    rows = {}
    for t in (EPS, -EPS):
        along(robot, q, v, t)
        rows[t] = orientation_rows(hands(robot))[0] @ v
    assert np.allclose(drift, (rows[EPS] - rows[-EPS]) / (2 * EPS), atol=1e-4, rtol=1e-4)


def test_object_orientation_matches_the_seed_operators(robot: RobotModel) -> None:
    """The two rows span the seed's 3-row Jacobian ⁰R_v S_xz ᵛR_0 Q_rl J_rl (Eq 63-64, with the
    hand positions taken about the object centre and Eq 66's norm squared), and J v equals the
    x_v, z_v components of ω = ½ (ω_rh + ω_lh) (Eq 65-66)."""
    q, v = random_state(robot, np.random.default_rng(7))
    robot.update(q, v)
    s = hands(robot)
    centre = 0.5 * (s.p_rh + s.p_lh)

    def hat(p: np.ndarray) -> np.ndarray:
        return np.array([[0.0, -p[2], p[1]], [p[2], 0.0, -p[0]], [-p[1], p[0], 0.0]])

    r_rh, r_lh = s.p_rh - centre, s.p_lh - centre
    Q = 0.5 * np.hstack([hat(r_rh) / (r_rh @ r_rh), hat(r_lh) / (r_lh @ r_lh)])  # Eq 64
    J_rl = np.vstack([s.J_rh, s.J_lh])
    R = s.rotation  # ⁰R_v, Eq 62
    assert np.allclose(R.T @ R, np.eye(3)) and np.linalg.det(R) == pytest.approx(1.0)
    assert R[:, 2][2] > 0 and abs(R[:, 2] @ s.u) < 1e-12  # z_v up, normal to the hand line
    S_xz = np.diag([1.0, 0.0, 1.0])
    seed_J = R @ S_xz @ R.T @ Q @ J_rl  # Eq 63
    J, _ = orientation_rows(s)
    assert np.linalg.matrix_rank(seed_J, tol=1e-9) == 2
    assert np.allclose(seed_J, R[:, [0, 2]] @ J, atol=1e-10)  # rotated back to the world frame
    v_rh, v_lh = s.J_rh @ v, s.J_lh @ v
    omega = 0.5 * (np.cross(r_rh, v_rh) / (r_rh @ r_rh) + np.cross(r_lh, v_lh) / (r_lh @ r_lh))  # Eq 65-66
    assert np.allclose(J @ v, [R[:, 0] @ omega, R[:, 2] @ omega], atol=1e-10)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_tension_jacobian_and_drift(robot: RobotModel, seed: int) -> None:
    """Eq 67-68: J_tension = S_y ᵛR_0 Δ_rl J_rl is the rate of -|p_lh - p_rh|."""
    q, v = random_state(robot, np.random.default_rng(20 + seed))
    along(robot, q, v, 0.0)
    s = hands(robot)
    J, drift = tension_row(s)
    Delta = np.hstack([np.eye(3), -np.eye(3)])  # Eq 68
    seed_J = (s.rotation.T @ Delta @ np.vstack([s.J_rh, s.J_lh]))[1:2]  # S_y ᵛR_0 Δ_rl J_rl
    assert np.allclose(J, seed_J, atol=1e-12)
    x = {}
    for t in (EPS, -EPS, H, -H, 0.0):
        along(robot, q, v, t)
        x[t] = -hands(robot).length
    assert (J @ v)[0] == pytest.approx((x[EPS] - x[-EPS]) / (2 * EPS), abs=1e-6)
    assert drift[0] == pytest.approx((x[H] - 2 * x[0.0] + x[-H]) / H**2, abs=1e-4, rel=1e-4)


def test_tension_force_squeezes_and_measurement_sign(robot: RobotModel) -> None:
    """Γ = J_tensionᵀ F with F > 0 is the generalized force of +F u on the right hand and -F u on
    the left (a squeeze); measured_tension is positive for a squeeze, like the engine's tensions."""
    q, v = random_state(robot, np.random.default_rng(5))
    robot.update(q, v)
    s = hands(robot)
    J, _ = tension_row(s)
    F = 7.0
    assert np.allclose(J.T[:, 0] * F, s.J_rh.T @ (F * s.u) + s.J_lh.T @ (-F * s.u))
    # the object pushes each hand outwards with 7 N
    assert measured_tension(s.p_rh, s.p_lh, -F * s.u, F * s.u) == pytest.approx(F)


def test_pid_force_policy_is_eq_42_and_integral_only_is_eq_69() -> None:
    dt = 0.001
    pid = PIDForcePolicy(1, kp=2.0, ki=10.0, kv=0.5, derivative_filter=0.0)
    pid.update(np.array([1.0]), np.array([4.0]), dt)
    force = pid.update(np.array([2.0]), np.array([4.0]), dt)
    rate = (2.0 - 1.0) / dt
    integral = -10.0 * ((1.0 - 4.0) + (2.0 - 4.0)) * dt
    assert force[0] == pytest.approx(-2.0 * (2.0 - 4.0) - 0.5 * rate + integral)
    integral_only = PIDForcePolicy(1, ki=20.0, max_force=5.0)
    for _ in range(10_000):  # a large, constant error winds the integral up to the clamp only
        out = integral_only.update(np.zeros(1), np.array([10.0]), dt)
    assert out[0] == pytest.approx(5.0) and integral_only.integral_force[0] == pytest.approx(5.0)
    task = DualHandTensionTask("t", ki=20.0)
    assert task.FORCE_CONTROL and task.policy.kp[0] == 0 and task.policy.kd[0] == 0  # purely integral


def test_registry_and_config(robot: RobotModel) -> None:
    for name in ("object_position", "object_orientation", "dual_hand_tension"):
        assert TASK_TYPES[name].TYPE == name
    tension = TASK_TYPES["dual_hand_tension"].from_config("t", {"ki": 30.0, "max_force": 40.0, "kp": 0.5}, robot)
    assert isinstance(tension, DualHandTensionTask) and tension.policy.ki[0] == 30.0 and tension.policy.kp[0] == 0.5
    orientation = TASK_TYPES["object_orientation"].from_config("o", {"right": "right_hand", "left": "left_hand"}, robot)
    assert orientation.dim == 2
    with pytest.raises(ValueError):
        ObjectPositionTask.from_config("p", {"right": "left_hand", "left": "left_hand"}, robot)


# -- physics: holding a free box between the hands ---------------------------------------------------
BOX_CENTRE = np.array([0.25, 0.0, 0.85])
BOX_SIZE = (0.06, 0.20, 0.08)  # depth x, width y (between the palms), height z
PALM_HALF_THICKNESS = 0.023  # half thickness of the G1 rubber hand (its mesh's bounding box)


def settle_grip_friction(plant: MujocoPlant) -> None:
    """Test-side simulation setup for a sustained grasp: MuJoCo's soft friction creeps under a
    steady load; ``impratio`` 10 and 5 no-slip iterations stop it. (The hands' collision boxes
    come from the robot description.)"""
    plant.model.opt.impratio = 10.0
    plant.model.opt.noslip_iterations = 5


def test_two_hands_hold_lift_and_squeeze_a_free_box() -> None:
    """Seed Sec. 4.3 / Fig. 14 on the G1. A free 0.3 kg box rests on a post in front of the chest.
    (1) Position tasks bring the palms to the box sides (hands turned to point forward).
    (2) Grasp: object position and orientation (PD), then the dual-hand tension (Eq 69, integral
    on the squeeze force measured from MuJoCo's contact wrenches, 10 N), then the hands'
    orientations; feet are the only contacts of the model. (3) The object goal rises 5 cm in
    1 s and holds. The tension tracks, the object follows, the box comes along, nobody falls."""
    box = SceneObject("box", "box", BOX_SIZE, tuple(BOX_CENTRE), mobility="free", mass=0.3)
    post_height = BOX_CENTRE[2] - BOX_SIZE[2] / 2
    post = SceneObject("post", "box", [0.05, 0.05, post_height], (BOX_CENTRE[0], 0.0, post_height / 2))
    plant = MujocoPlant(load_robot("g1"), [box, post])
    settle_grip_friction(plant)
    loop = ServoLoop(plant)
    robot = loop.robot
    com = CoMTask("com", kp=400.0)
    pelvis = OrientationTask("pelvis", frame="pelvis", kp=400.0)
    posture = PostureTask("posture", robot, kp=50.0)
    right = PositionTask("right", frame="right_hand", kp=100.0)
    left = PositionTask("left", frame="left_hand", kp=100.0)
    right_ori = OrientationTask("right_ori", frame="right_hand", kp=1000.0)  # stiff: the palms carry moments
    left_ori = OrientationTask("left_ori", frame="left_hand", kp=1000.0)
    approach = ActionPrimitive("approach", FEET, [[com], [pelvis], [right, left], [right_ori, left_ori]], posture)
    loop.hold_all(approach)
    posture.set_goal(robot.home_joint_positions())

    # (1) approach: palms 5 mm off the box sides, hands pitched from hanging to pointing forward
    offset = np.array([0.0, BOX_SIZE[1] / 2 + PALM_HALF_THICKNESS + 0.005, 0.0])
    ramps = [(right, Ramp(right.goal.copy(), BOX_CENTRE - offset, 1.5)),
             (left, Ramp(left.goal.copy(), BOX_CENTRE + offset, 1.5))]
    pitch = Ramp(np.zeros(1), np.array([-1.147]), 1.5)
    home_rotations = [(right_ori, right_ori.goal.copy()), (left_ori, left_ori.goal.copy())]
    for _ in range(1800):
        for task, ramp in ramps:
            task.set_goal(ramp.sample(loop.time)[0])
            task.set_feedforward(*ramp.sample(loop.time)[1:])
        angle, rate, acceleration = pitch.sample(loop.time)
        for task, rotation in home_rotations:
            task.set_goal(pin.rpy.rpyToMatrix(0.0, angle[0], 0.0) @ rotation)
            task.set_feedforward(np.r_[0.0, rate[0], 0.0], np.r_[0.0, acceleration[0], 0.0])
        assert loop.tick(approach).fault is None
    assert not plant.fallen()

    # (2)+(3) grasp, then lift the object goal by 5 cm
    target_tension = 10.0
    obj = ObjectPositionTask("object", kp=1000.0)
    obj_ori = ObjectOrientationTask("object_ori", kp=200.0)
    tension = DualHandTensionTask("tension", ki=20.0)
    tension.set_goal(target_tension)
    grasp = ActionPrimitive("grasp", FEET, [[com], [pelvis], [obj], [obj_ori], [tension], [right_ori, left_ori]],
                            posture)
    obj.hold(robot)
    obj_ori.hold(robot)
    box_start = plant.object_pose("box")[0]
    t0 = loop.time
    lift = Ramp(obj.goal.copy(), obj.goal + np.array([0.0, 0.0, 0.05]), 1.0)
    log = []
    for _ in range(3500):
        t = loop.time - t0
        if t > 1.0:
            position, velocity, acceleration = lift.sample(t - 1.0)
            obj.set_goal(position)
            obj.set_feedforward(velocity, acceleration)
        assert loop.tick(grasp).fault is None  # the loop senses the squeeze (tension.sense)
        measured = float(tension.measured[0])
        log.append((t, measured, np.linalg.norm(obj.error), np.linalg.norm(obj_ori.error),
                    plant.object_pose("box")[0][2] - box_start[2]))
    log = np.array(log)
    settled = log[log[:, 0] > log[-1, 0] - 1.0]  # the last second, goal 5 cm up and still
    tension_error = np.abs(settled[:, 1] - target_tension).max()
    object_error = settled[:, 2].max()
    lift_height = settled[-1, 4]
    print(f"tension error max {tension_error:.4f} N, object error max {object_error * 1e3:.2f} mm, "
          f"orientation error max {settled[:, 3].max():.2e} rad, box lifted {lift_height * 1e3:.1f} mm")
    assert tension_error < 0.1
    assert object_error < 5e-3
    assert settled[:, 3].max() < 0.01
    assert lift_height > 0.035  # off the post and carried (some slip while lifting)
    assert np.ptp(settled[:, 4]) < 2e-3  # and not slipping any more
    assert not plant.fallen()
