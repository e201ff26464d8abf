"""The closed-form rotations of controller/rotations.py agree with Pinocchio's at random inputs;
roll-pitch-yaw goals ramp the short way across ±π."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from wbosc.controller import rotations
from wbosc.primitives.tasks.orientation_task import OrientationTask
from wbosc.primitives.tasks.pose_task import PoseTask

RNG = np.random.default_rng(5)
RPYS = [RNG.uniform([-np.pi, -1.5, -np.pi], [np.pi, 1.5, np.pi]) for _ in range(20)]


@pytest.mark.parametrize("rpy", RPYS)
def test_rpy_forms_match_pinocchio(rpy: np.ndarray) -> None:
    expected = pin.rpy.rpyToMatrix(*rpy)
    assert np.allclose(rotations.rpy_to_matrix(rpy), expected, atol=1e-15)
    w, x, y, z = rotations.rpy_to_quat_wxyz(rpy)
    assert np.allclose(pin.Quaternion(w, x, y, z).toRotationMatrix(), expected, atol=1e-15)
    assert np.allclose(rotations.quat_wxyz_to_matrix(2 * w, 2 * x, 2 * y, 2 * z), expected, atol=1e-15)  # any norm


def test_cross_products_and_skew() -> None:
    a, b = RNG.normal(size=(2, 7, 3))
    assert np.allclose(rotations.cross(a[0], b[0]), np.cross(a[0], b[0]), atol=1e-15)
    assert np.allclose(rotations.skew(a[0]) @ b[0], np.cross(a[0], b[0]), atol=1e-15)
    assert np.allclose(rotations.skew(a[0]), pin.skew(a[0]), atol=0)


@pytest.mark.parametrize("angle", [0.0, 1e-9, 1e-5, 1e-4, 0.3, 2.0, np.pi - 1e-3, np.pi - 1e-5, np.pi - 1e-9, np.pi])
def test_rotation_error_is_pinocchios_log3(angle: float) -> None:
    for axis in RNG.normal(size=(5, 3)):
        axis /= np.linalg.norm(axis)
        rotation = pin.exp3(RNG.normal(size=3))
        goal = pin.exp3(angle * axis) @ rotation
        expected = pin.log3(goal @ rotation.T)
        error = rotations.rotation_error(goal, rotation)
        if angle > np.pi - 1e-4:  # ±axis at π: the same rotation; conditioned as 1/sin θ near it
            assert np.allclose(pin.exp3(error), pin.exp3(expected), atol=1e-9)
            assert abs(np.linalg.norm(error) - np.linalg.norm(expected)) < 1e-9
        else:
            assert np.allclose(error, expected, rtol=0, atol=1e-12)


def test_an_orientation_ramp_across_plus_minus_pi_turns_the_short_way() -> None:
    """A tool pointing down is roll ±π, yaw ±π, on either side as it is read back: a ramp from
    [-3.13, 0.01, -3.13] to [π, 0, π] (0.02 rad apart) must not turn through 0 (the long way,
    about 2π on two angles: the fig4 skill's robot fell lifting off its first screw)."""
    start, end = np.array([-3.13, 0.01, -3.13]), np.array([np.pi, 0.0, np.pi])
    apart = np.linalg.norm(pin.log3(pin.rpy.rpyToMatrix(*start).T @ pin.rpy.rpyToMatrix(*end)))
    tasks = ((OrientationTask("tool", frame="right_hand"), []), (PoseTask("tool", frame="right_hand"), [0.3] * 3))
    for task, pad in tasks:
        ramp = task.goal_ramp(np.r_[pad, start], np.r_[pad, end], 1.0)
        for t in np.linspace(0.0, 1.0, 21):
            sample = ramp.sample(t)[0]
            to_end = np.linalg.norm(pin.log3(pin.rpy.rpyToMatrix(*sample[len(pad):]).T @ pin.rpy.rpyToMatrix(*end)))
            assert to_end <= apart + 1e-9, (type(task).__name__, t, to_end)
            assert np.allclose(sample[: len(pad)], pad)



def world_angular_velocity(rotation_at, t: float, h: float = 1e-6) -> np.ndarray:
    """ω of R(t) by a central difference on SO(3): R(t) log(R(t-h)ᵀ R(t+h)) / 2h."""
    return rotation_at(t) @ pin.log3(rotation_at(t - h).T @ rotation_at(t + h)) / (2 * h)


@pytest.mark.parametrize("rpy", RPYS[:8])
def test_rpy_rates_convert_to_the_angular_velocity_and_acceleration_and_back(rpy: np.ndarray) -> None:
    rate, acceleration = RNG.normal(size=(2, 3))

    def rotation_at(t: float) -> np.ndarray:  # φ(t) = φ + φ̇ t + φ̈ t²/2 around t = 0
        return pin.rpy.rpyToMatrix(*(rpy + rate * t + 0.5 * acceleration * t * t))

    omega, alpha = rotations.rpy_rates_to_angular(rpy, rate, acceleration)
    assert np.allclose(omega, world_angular_velocity(rotation_at, 0.0), atol=1e-8)
    h = 1e-4
    angular_acceleration = (world_angular_velocity(rotation_at, h) - world_angular_velocity(rotation_at, -h)) / (2 * h)
    assert np.allclose(alpha, angular_acceleration, atol=1e-6)
    back_rate, back_acceleration = rotations.angular_to_rpy_rates(rpy, omega, alpha)
    assert np.allclose(back_rate, rate, atol=1e-12) and np.allclose(back_acceleration, acceleration, atol=1e-10)


def test_no_rpy_rates_at_gimbal_lock() -> None:
    rate, acceleration = rotations.angular_to_rpy_rates(np.array([0.2, np.pi / 2, -0.4]), np.ones(3), np.ones(3))
    assert np.array_equal(rate, np.zeros(3)) and np.array_equal(acceleration, np.zeros(3))


@pytest.mark.parametrize("size", [0.0, 1e-9, 1e-5, 9e-4, 1.1e-3, 0.3, 2.0, 3.1])
def test_compiled_exp3_and_its_right_jacobian_are_pinocchios(size: float) -> None:
    for axis in RNG.normal(size=(5, 3)):
        v = size * axis / np.linalg.norm(axis)
        assert np.allclose(rotations.exp3(v), pin.exp3(v), atol=1e-15, rtol=0)
        assert np.allclose(rotations.right_jacobian3(v), pin.Jexp3(v), atol=1e-14, rtol=0)


@pytest.mark.parametrize("rpy", RPYS)
def test_compiled_matrix_to_rpy_and_rpy_jacobians_are_pinocchios(rpy: np.ndarray) -> None:
    rotation = pin.rpy.rpyToMatrix(*rpy)
    assert np.allclose(rotations.matrix_to_rpy(rotation), pin.rpy.matrixToRpy(rotation), atol=1e-13, rtol=0)
    assert np.allclose(rotations.matrix_to_rpy(rotation), rpy, atol=1e-13, rtol=0)  # pitch within ±1.5 here
    rate = RNG.normal(size=3)
    assert np.allclose(rotations.rpy_jacobian(rpy), pin.rpy.computeRpyJacobian(rpy, pin.ReferenceFrame.WORLD),
                       atol=1e-15, rtol=0)
    assert np.allclose(rotations.rpy_jacobian_rate(rpy, rate),
                       pin.rpy.computeRpyJacobianTimeDerivative(rpy, rate, pin.ReferenceFrame.WORLD),
                       atol=1e-15, rtol=0)


@pytest.mark.parametrize("pitch", [np.pi / 2, -np.pi / 2])
def test_compiled_matrix_to_rpy_at_gimbal_lock_gives_the_same_rotation(pitch: float) -> None:
    rotation = pin.rpy.rpyToMatrix(0.7, pitch, -0.4)
    rpy = rotations.matrix_to_rpy(rotation)
    assert rpy[2] == 0.0 and rpy[1] == pytest.approx(pitch, abs=1e-12)
    assert np.allclose(pin.rpy.rpyToMatrix(*rpy), rotation, atol=1e-12)


@pytest.mark.parametrize("rpy", RPYS[:8])
def test_a_moving_rpy_goal_sets_pinocchios_rotation_and_the_angular_rates_of_its_rpy_jacobian(rpy: np.ndarray) -> None:
    rate, acceleration = RNG.normal(size=3), RNG.normal(size=3)
    jacobian = pin.rpy.computeRpyJacobian(rpy, pin.ReferenceFrame.WORLD)
    jacobian_rate = pin.rpy.computeRpyJacobianTimeDerivative(rpy, rate, pin.ReferenceFrame.WORLD)
    rotation, omega, alpha = rotations.rpy_goal(rpy, rate, acceleration)
    assert np.allclose(rotation, pin.rpy.rpyToMatrix(*rpy), atol=1e-15, rtol=0)
    assert np.allclose(omega, jacobian @ rate, atol=1e-14, rtol=0)
    assert np.allclose(alpha, jacobian @ acceleration + jacobian_rate @ rate, atol=1e-14, rtol=0)
    turn = OrientationTask("turn", "f")
    turn.set_goal_vector(rpy, rate, acceleration)
    assert np.allclose(turn.goal, pin.rpy.rpyToMatrix(*rpy), atol=1e-15, rtol=0)
    assert np.allclose(turn.goal_velocity, omega, atol=1e-15, rtol=0)
    assert np.allclose(turn.goal_acceleration, alpha, atol=1e-15, rtol=0)
    pose = PoseTask("pose", "f")
    position, linear_rate, linear_acceleration = RNG.normal(size=(3, 3))
    pose.set_goal_vector(np.r_[position, rpy], np.r_[linear_rate, rate], np.r_[linear_acceleration, acceleration])
    assert np.array_equal(pose.goal_position, position)
    assert np.allclose(pose.goal_rotation, pin.rpy.rpyToMatrix(*rpy), atol=1e-15, rtol=0)
    assert np.allclose(pose.goal_velocity, np.r_[linear_rate, omega], atol=1e-15, rtol=0)
    assert np.allclose(pose.goal_acceleration, np.r_[linear_acceleration, alpha], atol=1e-15, rtol=0)
    pose.set_goal_vector(np.r_[position, rpy])  # at rest: no feedforward
    assert not pose.goal_velocity.any() and not pose.goal_acceleration.any()
