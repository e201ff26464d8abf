"""The MuJoCo plant against Pinocchio and against physics, with real MuJoCo (no mocks).

Velocity coordinates: MuJoCo's free joint uses the base linear velocity in world axes, Pinocchio
in base axes; everything else is equal. So ``qvel = T v`` with ``T = blockdiag(R, I)`` (R the
base rotation), and the comparisons below map MuJoCo quantities into Pinocchio coordinates:

* mass matrix (kinetic energy is invariant): ``M_pin = T^T M_mj T``;
* generalized forces (power is invariant): ``tau_pin = T^T tau_mj``;
* bias forces: MuJoCo's ``qfrc_bias`` is the force at ``qacc = 0``, which is not Pinocchio's
  ``a = 0`` because ``T`` moves: ``qacc = T a + Tdot v`` with ``Tdot v = [R (w x v_lin); 0]``.
  Hence ``nle = T^T (qfrc_bias + M_mj Tdot v)``;
* Jacobians (``pdot = J_mj qvel = J_mj T v``): ``J_pin(LOCAL_WORLD_ALIGNED) = J_mj T``.
"""

from __future__ import annotations

import mujoco
import numpy as np
import pinocchio as pin
import pytest

from wbosc.controller.mujoco_plant import MujocoPlant
from wbosc.controller.pinocchio_model import build_pinocchio_model
from wbosc.controller.robot_description import load_robot
from wbosc.controller.rotations import quat_wxyz_to_matrix
from wbosc.controller.scene import SceneObject
from wbosc.controller.state_conversion import mujoco_to_pinocchio, pinocchio_state, pinocchio_to_mujoco

FEET = ["left_ankle_roll_link", "right_ankle_roll_link"]


@pytest.fixture(scope="module")
def robot():
    return load_robot("g1")


@pytest.fixture(scope="module")
def plant(robot):
    return MujocoPlant(robot)


@pytest.fixture(scope="module")
def pin_model(robot):
    return build_pinocchio_model(robot)


def random_state(model: pin.Model, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Random Pinocchio (q, v): joints within limits, any base pose, any velocities."""
    q = np.empty(model.nq)
    q[:3] = rng.uniform(-1.0, 1.0, 3)
    quat = rng.normal(size=4)
    q[3:7] = quat / np.linalg.norm(quat)
    q[7:] = rng.uniform(model.lowerPositionLimit[7:], model.upperPositionLimit[7:])
    return q, rng.normal(size=model.nv)


def velocity_map(q: np.ndarray) -> np.ndarray:
    """T with qvel_mujoco = T v_pinocchio."""
    T = np.eye(len(q) - 1)
    T[:3, :3] = quat_wxyz_to_matrix(q[6], *q[3:6])
    return T


def set_plant_state(plant: MujocoPlant, q: np.ndarray, v: np.ndarray) -> None:
    qpos, qvel = pinocchio_to_mujoco(q, v)
    plant.data.qpos[:] = qpos
    plant.data.qvel[:] = qvel
    mujoco.mj_forward(plant.model, plant.data)


def mujoco_point_jacobian(
    plant: MujocoPlant, link: str, point_in_link: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """World position and 6 x nv world Jacobian (MuJoCo coordinates) of a point of a URDF link."""
    body, offset, rotation = plant.link_body(link)
    body_rotation = plant.data.xmat[body].reshape(3, 3)
    point = plant.data.xpos[body] + body_rotation @ (offset + rotation @ point_in_link)
    jac = np.zeros((6, plant.model.nv))
    mujoco.mj_jac(plant.model, plant.data, jac[:3], jac[3:], point, body)
    return point, jac


# ---------------------------------------------------------------- (a) conversions
def test_state_conversion_round_trip_and_conventions():
    rng = np.random.default_rng(0)
    for _ in range(20):
        q = np.concatenate([rng.normal(size=3), rng.normal(size=4), rng.normal(size=29)])
        q[3:7] /= np.linalg.norm(q[3:7])
        v = rng.normal(size=35)
        qpos, qvel = pinocchio_to_mujoco(q, v)
        np.testing.assert_allclose(qpos[3:7], [q[6], q[3], q[4], q[5]])
        rotation = pin.Quaternion(q[6], q[3], q[4], q[5]).toRotationMatrix()  # ctor takes w, x, y, z
        np.testing.assert_allclose(qvel[:3], rotation @ v[:3], atol=1e-12)
        np.testing.assert_allclose(qvel[3:], v[3:])
        q2, v2 = mujoco_to_pinocchio(qpos, qvel)
        np.testing.assert_allclose(q2, q, atol=1e-12)
        np.testing.assert_allclose(v2, v, atol=1e-12)
        # the servo tick's compiled read: the joints in another order in MuJoCo, objects after them
        order = rng.permutation(29)
        mj_qpos, mj_qvel = (np.concatenate([qpos[:7], rng.normal(size=36)]),
                            np.concatenate([qvel[:6], rng.normal(size=35)]))
        mj_qpos[7 + order], mj_qvel[6 + order] = q[7:], v[6:]
        q3, v3 = pinocchio_state(mj_qpos, mj_qvel, 7 + order, 6 + order)
        np.testing.assert_allclose(q3, q, atol=1e-12)
        np.testing.assert_allclose(v3, v, atol=1e-12)


# ---------------------------------------------------------------- (b) dynamics agree
def test_dynamics_and_kinematics_match_pinocchio(plant, pin_model, robot):
    m, d = plant.model, plant.data
    pdata = pin_model.createData()
    rng = np.random.default_rng(1)
    hand = robot.frames["right_hand"]
    sole = robot.contacts["left_foot"]
    checks = [  # (Pinocchio frame, URDF link, point in the link)
        ("right_hand", hand.body, hand.position),
        ("contact:left_foot", sole.body, sole.center),
    ]
    M_mj = np.zeros((m.nv, m.nv))
    for _ in range(10):
        q, v = random_state(pin_model, rng)
        T = velocity_map(q)
        R = T[:3, :3]
        set_plant_state(plant, q, v)
        mujoco.mj_fullM(m, d, M_mj)

        M_pin = pin.crba(pin_model, pdata, q)
        np.testing.assert_allclose(T.T @ M_mj @ T, M_pin, atol=1e-8)

        Tdot_v = np.zeros(m.nv)
        Tdot_v[:3] = R @ np.cross(v[3:6], v[:3])
        nle = pin.nonLinearEffects(pin_model, pdata, q, v)
        np.testing.assert_allclose(T.T @ (d.qfrc_bias + M_mj @ Tdot_v), nle, atol=1e-8)

        com = d.subtree_com[plant.link_body(robot.root_body)[0]]
        np.testing.assert_allclose(com, pin.centerOfMass(pin_model, pdata, q), atol=1e-8)

        pin.computeJointJacobians(pin_model, pdata, q)
        pin.updateFramePlacements(pin_model, pdata)
        for frame, link, point_in_link in checks:
            frame_id = pin_model.getFrameId(frame)
            point, J_mj = mujoco_point_jacobian(plant, link, point_in_link)
            np.testing.assert_allclose(point, pdata.oMf[frame_id].translation, atol=1e-8)
            link_position, link_rotation = plant.link_pose(link)  # what the experiments measure
            np.testing.assert_allclose(link_position + link_rotation @ point_in_link, point, atol=1e-12)
            np.testing.assert_allclose(link_rotation, pdata.oMf[frame_id].rotation, atol=1e-8)
            J_pin = pin.getFrameJacobian(pin_model, pdata, frame_id, pin.LOCAL_WORLD_ALIGNED)
            np.testing.assert_allclose(J_mj @ T, J_pin, atol=1e-8)

        d.qvel[:] = 0.0
        mujoco.mj_forward(m, d)
        gravity = pin.computeGeneralizedGravity(pin_model, pdata, q)
        np.testing.assert_allclose(T.T @ d.qfrc_bias, gravity, atol=1e-8)


# ---------------------------------------------------------------- (c) model structure
def test_model_is_torque_controlled_and_consistent(plant, pin_model):
    m = plant.model
    assert plant.joint_names == list(pin_model.names)[2:]
    assert m.nu == 29 and plant.effort_limit.shape == (29,)
    assert all(m.actuator(i).name == name for i, name in enumerate(plant.joint_names))
    assert np.all(m.actuator_trntype == mujoco.mjtTrn.mjTRN_JOINT)
    assert np.all(m.actuator_dyntype == mujoco.mjtDyn.mjDYN_NONE)
    assert np.all(m.actuator_gaintype == mujoco.mjtGain.mjGAIN_FIXED)
    assert np.all(m.actuator_gainprm[:, 0] == 1.0)
    assert np.all(m.actuator_biastype == mujoco.mjtBias.mjBIAS_NONE)
    assert np.all(m.actuator_trnid[:, 0] == np.arange(1, 30))  # hinge i drives joint i+1
    assert np.all(m.actuator_ctrllimited == 1)
    np.testing.assert_array_equal(m.actuator_ctrlrange[:, 1], pin_model.effortLimit[6:])
    np.testing.assert_array_equal(m.actuator_ctrlrange[:, 0], -pin_model.effortLimit[6:])
    np.testing.assert_array_equal(plant.effort_limit, pin_model.effortLimit[6:])
    assert m.neq == 0
    assert m.opt.integrator == mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    assert m.opt.timestep == 0.001
    np.testing.assert_array_equal(m.dof_armature, pin_model.armature)
    assert np.all(pin_model.armature[6:] > 0)


# ---------------------------------------------------------------- (d) home, no hidden servo
def test_home_starts_in_contact_and_falls_without_torque(plant):
    q_home = plant.home_configuration()
    assert q_home.shape == (36,)
    np.testing.assert_array_equal(q_home[[0, 1, 3, 4, 5, 6]], [0, 0, 0, 0, 0, 1])
    plant.reset()
    q, v = plant.state()
    np.testing.assert_allclose(q, q_home, atol=1e-12)
    assert not np.any(v) and plant.time == 0.0
    np.testing.assert_array_less(0.0, plant.contact_wrenches(FEET, [np.zeros(3)] * 2)[:, 2])
    assert not plant.fallen()

    zero = np.zeros(29)
    while plant.time < 2.0 and not plant.fallen():
        plant.step(zero)
    assert plant.fallen()
    assert plant.state()[0][2] < q_home[2] - 0.2


def test_fallen_detects_non_foot_floor_contact(plant):
    upside_down = plant.home_configuration()
    upside_down[2] = 0.5  # pelvis above the height threshold, head in the floor
    upside_down[3:7] = [1.0, 0.0, 0.0, 0.0]  # 180 degrees about x (Pinocchio x, y, z, w)
    plant.reset(upside_down)
    assert plant.data.ncon > 0 and plant.fallen()
    plant.reset()
    assert not plant.fallen()


def test_step_rejects_non_finite_torques(plant):
    plant.reset()
    tau = np.zeros(29)
    tau[3] = np.nan
    with pytest.raises(ValueError):
        plant.step(tau)
    with pytest.raises(ValueError):
        plant.step(np.zeros(28))
    assert plant.time == 0.0 and not np.any(np.isnan(plant.data.ctrl))


# ---------------------------------------------------------------- (e) contact wrenches
@pytest.mark.parametrize("cone", [mujoco.mjtCone.mjCONE_ELLIPTIC, mujoco.mjtCone.mjCONE_PYRAMIDAL])
def test_contact_wrenches_sign_and_moments(plant, cone):
    """Both cone types: elliptic forces are read from efc_force, pyramidal ones via mj_contactForce."""
    shipped, plant.model.opt.cone = plant.model.opt.cone, cone
    try:
        check_contact_wrenches(plant)
    finally:
        plant.model.opt.cone = shipped
        plant.reset()


def check_contact_wrenches(plant):
    plant.reset()
    for _ in range(5):
        plant.step(np.zeros(29))
    points = [np.array([0.3, -0.2, 0.5]), np.array([-0.1, 0.4, 0.0])]  # arbitrary moment points
    wrenches = plant.contact_wrenches(FEET, points)
    assert np.all(np.isfinite(wrenches))
    assert np.all(wrenches[:, 2] > 0)

    # The wrenches, mapped through the Jacobians of their points, are exactly the generalized
    # contact forces MuJoCo applied (no joint limit is active at home): checks signs and moments.
    m, d = plant.model, plant.data
    assert all(d.efc_type[i] != mujoco.mjtConstraint.mjCNSTR_LIMIT_JOINT for i in range(d.nefc))
    generalized = np.zeros(m.nv)
    for link, point, wrench in zip(FEET, points, wrenches):
        jac = np.zeros((6, m.nv))
        mujoco.mj_jac(m, d, jac[:3], jac[3:], point, plant.link_body(link)[0])
        generalized += jac.T @ wrench
    np.testing.assert_allclose(generalized, d.qfrc_constraint, atol=1e-8)


# ---------------------------------------------------------------- (f) scene objects
def test_scene_objects_build_and_behave(robot):
    declared = [
        {"name": "table", "shape": "box", "size": [0.6, 0.8, 0.7], "position": [2.0, 0.0, 0.35]},
        {"name": "box", "shape": "box", "size": [0.1, 0.1, 0.1], "position": [2.0, 0.0, 0.8],
         "mobility": "free", "mass": 0.5},
        {"name": "drill", "shape": "cylinder", "size": [0.03, 0.2], "position": [2.2, 0.2, 0.85],
         "mobility": "free"},
        {"name": "door", "shape": "box", "size": [0.05, 0.8, 1.8], "position": [0.0, 3.0, 0.91],
         "mobility": "hinged", "hinge_anchor": [0.0, -0.4, 0.0]},
        {"name": "obstacle", "shape": "sphere", "size": [0.1], "position": [-2.0, 0.0, 1.0],
         "mobility": "mocap", "rpy": [0.0, 0.0, 0.3]},
        {"name": "ghost", "shape": "box", "size": [0.6, 0.8, 0.7], "position": [2.0, -2.0, 0.35], "collide": False},
        {"name": "ball", "shape": "sphere", "size": [0.05], "position": [2.0, -2.0, 0.8], "mobility": "free"},
    ]
    scene = [SceneObject.from_dict(d) for d in declared]
    plant = MujocoPlant(robot, scene)
    assert plant.object_names() == ["table", "box", "drill", "door", "obstacle", "ghost", "ball"]
    np.testing.assert_allclose(plant.object_pose("table")[0], [2.0, 0.0, 0.35])
    quat = plant.object_pose("obstacle")[1]
    np.testing.assert_allclose(quat, [np.cos(0.15), 0, 0, np.sin(0.15)], atol=1e-12)
    assert plant.state()[0].shape == (36,)  # robot coordinates come first

    target = np.array([-1.5, 0.5, 1.2])
    plant.set_mocap_pose("obstacle", target, np.array([1.0, 0.0, 0.0, 0.0]))
    zero = np.zeros(29)
    for _ in range(1000):
        plant.step(zero)
    box_pos, box_quat = plant.object_pose("box")
    np.testing.assert_allclose(box_pos, [2.0, 0.0, 0.75], atol=2e-3)  # resting on the table top
    assert abs(abs(box_quat[0]) - 1.0) < 1e-3
    box_vel = plant.data.qvel[plant.model.jnt_dofadr[plant.model.joint("box").id]:][:6]
    assert np.linalg.norm(box_vel) < 1e-2
    assert plant.object_pose("drill")[0][2] > 0.7  # on the table, not through it
    assert plant.object_pose("ball")[0][2] < 0.06  # through the marker (collide: false), on the floor
    np.testing.assert_allclose(plant.object_pose("obstacle")[0], target)
    with pytest.raises(ValueError):
        plant.set_mocap_pose("box", target)
    with pytest.raises(KeyError):
        plant.object_pose("nothing")


@pytest.mark.parametrize(
    "bad, key",
    [
        ({"shape": "box", "size": [1, 1, 1], "position": [0, 0, 0]}, "name"),
        ({"name": "a", "shape": "cone", "size": [1], "position": [0, 0, 0]}, "shape"),
        ({"name": "a", "shape": "box", "size": [1, 1], "position": [0, 0, 0]}, "size"),
        ({"name": "a", "shape": "sphere", "size": [1], "position": [0, 0]}, "position"),
        ({"name": "a", "shape": "sphere", "size": [1], "position": [0, 0, 0], "mobility": "fly"}, "mobility"),
        ({"name": "a", "shape": "sphere", "size": [1], "position": [0, 0, 0], "mass": -1}, "mass"),
        ({"name": "a", "shape": "sphere", "size": [1], "position": [0, 0, 0], "colour": 1}, "colour"),
    ],
)
def test_scene_object_from_dict_names_the_bad_key(bad, key):
    with pytest.raises(ValueError, match=key):
        SceneObject.from_dict(bad)
