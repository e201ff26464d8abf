"""Goal trajectories: boundary conditions and exact derivatives."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from wbosc.primitives.trajectories import FadeIn, Ramp, RotationRamp, Sinusoid, Stacked


def numeric_derivative(f, t: float, h: float = 1e-6) -> np.ndarray:
    return (f(t + h) - f(t - h)) / (2 * h)


def test_ramp_takes_over_a_moving_goal_and_arrives_at_rest() -> None:
    v0, a0 = np.array([0.3, -0.1]), np.array([-2.0, 0.5])
    ramp = Ramp(np.array([1.0, 2.0]), np.array([0.0, 0.5]), 1.5, v0, a0)
    p, v, a = ramp.sample(0.0)
    assert np.allclose(p, [1.0, 2.0]) and np.allclose(v, v0) and np.allclose(a, a0)
    p, v, a = ramp.sample(1.5 - 1e-9)
    assert np.allclose(p, [0.0, 0.5], atol=1e-7) and np.allclose(v, 0, atol=1e-6) and np.allclose(a, 0, atol=1e-5)
    for t in (0.2, 0.7, 1.3):
        assert np.allclose(numeric_derivative(lambda s: ramp.sample(s)[0], t), ramp.sample(t)[1], atol=1e-6)
        assert np.allclose(numeric_derivative(lambda s: ramp.sample(s)[1], t), ramp.sample(t)[2], atol=1e-5)


def test_fade_in_starts_an_oscillation_at_rest() -> None:
    wave = FadeIn(Sinusoid(np.zeros(1), np.array([0.03]), 0.4), 0.0, 1.5)
    p, v, a = wave.sample(0.0)
    assert np.allclose([p, v, a], 0.0)
    for t in (0.5, 1.0, 2.0):
        assert np.allclose(numeric_derivative(lambda s: wave.sample(s)[0], t), wave.sample(t)[1], atol=1e-6)


def rotation(rpy: np.ndarray) -> np.ndarray:
    return pin.rpy.rpyToMatrix(*rpy)


def test_a_rotation_ramp_turns_about_one_axis_the_short_way_round() -> None:
    start, end = np.array([0.1, 0.2, 3.1]), np.array([-0.1, 0.3, -3.1])  # across yaw ±π
    ramp = RotationRamp(start, end, 1.0)
    expected = pin.log3(rotation(start).T @ rotation(end))
    assert ramp.angle == pytest.approx(np.linalg.norm(expected)) and ramp.angle < 0.3  # not the 6.2 rad of yaw
    assert np.allclose(rotation(ramp.sample(0.0)[0]), rotation(start), atol=1e-12)
    assert np.allclose(rotation(ramp.sample(1.0)[0]), rotation(end), atol=1e-12)
    assert np.allclose(ramp.sample(0.0)[1:], 0.0) and np.allclose(ramp.sample(1.0)[1:], 0.0)
    for t in (0.1, 0.35, 0.6, 0.9):  # on the geodesic: R0ᵀ R(t) = exp(s(t) log(R0ᵀ R1)), s the minimum-jerk profile
        s = Ramp(np.zeros(1), np.ones(1), 1.0).sample(t)[0][0]
        assert np.allclose(rotation(start).T @ rotation(ramp.sample(t)[0]), pin.exp3(s * expected), atol=1e-12)


def test_a_rotation_ramp_gives_exact_rates_and_takes_over_a_moving_goal() -> None:
    rate0, acceleration0 = np.array([0.5, -0.3, 0.2]), np.array([1.0, 0.5, -2.0])
    ramp = RotationRamp(np.array([0.1, 0.2, 0.5]), np.array([-0.4, 0.3, 1.3]), 0.8, rate0, acceleration0)
    p, v, a = ramp.sample(0.0)
    assert np.allclose(p, [0.1, 0.2, 0.5]) and np.allclose(v, rate0, atol=1e-12) and np.allclose(a, acceleration0,
                                                                                                   atol=1e-9)
    for t in (0.05, 0.3, 0.55, 0.75):  # rates are the time derivatives of the roll-pitch-yaw samples
        assert np.allclose(numeric_derivative(lambda s: ramp.sample(s)[0], t), ramp.sample(t)[1], atol=1e-6)
        assert np.allclose(numeric_derivative(lambda s: ramp.sample(s)[1], t), ramp.sample(t)[2], atol=1e-4)
    p, v, a = ramp.sample(0.8 - 1e-9)
    assert np.allclose(rotation(p), rotation([-0.4, 0.3, 1.3]), atol=1e-7) and np.allclose(v, 0.0, atol=1e-6)


def test_stacked_puts_parts_side_by_side() -> None:
    position = Ramp(np.zeros(3), np.ones(3), 1.0)
    turn = RotationRamp(np.zeros(3), np.array([0.0, 0.0, 0.5]), 1.0)
    stacked = Stacked((position, turn))
    assert stacked.shape == (6,)
    assert np.array_equal(stacked.rows(0.4), np.concatenate([position.rows(0.4), turn.rows(0.4)], axis=1))


def _pinocchio_rotation_rows(ramp: RotationRamp, t: float) -> np.ndarray:
    """The rotation ramp's rows through Pinocchio's calls (what the compiled kernel replaced)."""
    xi, xi_rate, xi_acceleration = ramp._tangent.sample(t)
    rotation = ramp._start_rotation @ pin.exp3(xi)
    jr = pin.Jexp3(xi)
    step = 1e-6
    body_acceleration = jr @ xi_acceleration + (pin.Jexp3(xi + step * xi_rate)
                                                - pin.Jexp3(xi - step * xi_rate)) @ xi_rate / (2.0 * step)
    rpy = pin.rpy.matrixToRpy(rotation)
    jacobian = pin.rpy.computeRpyJacobian(rpy, pin.ReferenceFrame.WORLD)
    rate = np.linalg.solve(jacobian, rotation @ (jr @ xi_rate))
    jacobian_rate = pin.rpy.computeRpyJacobianTimeDerivative(rpy, rate, pin.ReferenceFrame.WORLD)
    return np.array([rpy, rate, np.linalg.solve(jacobian, rotation @ body_acceleration - jacobian_rate @ rate)])


def test_the_compiled_rotation_ramp_samples_what_pinocchios_calls_give() -> None:
    rng = np.random.default_rng(3)
    for _ in range(5):
        start, end = rng.uniform([-3, -1.4, -3], [3, 1.4, 3], size=(2, 3))
        ramp = RotationRamp(start, end, 0.9, rng.normal(size=3), rng.normal(size=3))
        for t in (0.0, 0.1, 0.45, 0.8):
            got = np.array(ramp.sample(t))
            assert np.allclose(got, _pinocchio_rotation_rows(ramp, t), atol=1e-8, rtol=0), (start, end, t)
