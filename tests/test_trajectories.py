"""Goal trajectories: boundary conditions and exact derivatives."""

from __future__ import annotations

import numpy as np

from wbosc.primitives.trajectories import FadeIn, Ramp, Sinusoid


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
