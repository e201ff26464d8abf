"""Goal trajectories for task objects: each sample gives position, velocity and acceleration.

Velocities and accelerations are exact derivatives, used as the PD policy's feedforward so a
moving goal is tracked without lag (Eq 41: ẍ = a_ref).

Skills sample their goals every servo tick, so the coefficients are computed once, when a
trajectory is made, and a sample is a few operations on Python floats and one small matrix
product (a minimum-jerk ramp with a fading-in sway, sampled with numpy on 3-vectors: 160-190 µs
on a loaded machine, 26-31 µs now in the same run). A trajectory is immutable once made: make a
new one to change it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

Sample = tuple[np.ndarray, np.ndarray, np.ndarray]


@dataclass(frozen=True)
class Constant:
    value: np.ndarray

    def sample(self, t: float) -> Sample:
        value = np.asarray(self.value, dtype=float)
        return value.copy(), np.zeros_like(value), np.zeros_like(value)


@dataclass(frozen=True)
class Ramp:
    """Quintic move from ``start`` to ``end`` over ``duration`` seconds, then hold.

    It leaves with ``start_velocity`` and ``start_acceleration`` (default zero: the
    minimum-jerk profile) and arrives at rest, so taking over from a moving goal (a sinusoid, a
    ramp cut short) keeps the reference's position, velocity and acceleration continuous.
    """

    start: np.ndarray
    end: np.ndarray
    duration: float
    start_velocity: np.ndarray | None = None
    start_acceleration: np.ndarray | None = None
    _coefficients: np.ndarray = field(init=False, repr=False, compare=False)  # (6, n): p(t) = Σ c_k t^k
    _shape: tuple[int, ...] = field(init=False, repr=False, compare=False)
    _end: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        p0 = np.asarray(self.start, float)
        delta = np.asarray(self.end, float) - p0
        T = float(self.duration)
        coefficients = np.zeros((6, delta.size))
        coefficients[0] = p0.reshape(-1)
        if T > 0:
            v0 = np.zeros_like(delta) if self.start_velocity is None else np.asarray(self.start_velocity, float)
            a0 = np.zeros_like(delta) if self.start_acceleration is None else np.asarray(self.start_acceleration, float)
            coefficients[1] = v0.reshape(-1)
            coefficients[2] = 0.5 * a0.reshape(-1)
            coefficients[3] = ((20 * delta - 12 * v0 * T - 3 * a0 * T**2) / (2 * T**3)).reshape(-1)
            coefficients[4] = ((-30 * delta + 16 * v0 * T + 3 * a0 * T**2) / (2 * T**4)).reshape(-1)
            coefficients[5] = ((12 * delta - 6 * v0 * T - a0 * T**2) / (2 * T**5)).reshape(-1)
        object.__setattr__(self, "_coefficients", coefficients)
        object.__setattr__(self, "_shape", delta.shape)
        object.__setattr__(self, "_end", p0 + delta)

    def sample(self, t: float) -> Sample:
        if self.duration <= 0 or t >= self.duration:
            end = self._end
            return end.copy(), np.zeros_like(end), np.zeros_like(end)
        t = max(t, 0.0)
        t2 = t * t
        t3 = t2 * t
        basis = np.array([[1.0, t, t2, t3, t2 * t2, t3 * t2],
                          [0.0, 1.0, 2.0 * t, 3.0 * t2, 4.0 * t3, 5.0 * t2 * t2],
                          [0.0, 0.0, 2.0, 6.0 * t, 12.0 * t2, 20.0 * t3]])
        position, velocity, acceleration = basis @ self._coefficients
        shape = self._shape
        return position.reshape(shape), velocity.reshape(shape), acceleration.reshape(shape)


@dataclass(frozen=True)
class Sinusoid:
    """center + amplitude * sin(2π f t + phase), per coordinate."""

    center: np.ndarray
    amplitude: np.ndarray
    frequency: float
    phase: float = 0.0

    def sample(self, t: float) -> Sample:
        w = 2 * math.pi * self.frequency
        angle = w * t + self.phase
        sine, cosine = math.sin(angle), math.cos(angle)
        amp = np.asarray(self.amplitude, float)
        return np.asarray(self.center, float) + amp * sine, amp * (w * cosine), amp * (-w * w * sine)


@dataclass(frozen=True)
class Sum:
    """Superposition: the first trajectory plus the offsets of the others around zero."""

    parts: tuple

    def sample(self, t: float) -> Sample:
        position, velocity, acceleration = self.parts[0].sample(t)
        for part in self.parts[1:]:
            p, v, a = part.sample(t)
            position, velocity, acceleration = position + p, velocity + v, acceleration + a
        return position, velocity, acceleration


@dataclass(frozen=True)
class FadeIn:
    """A trajectory around zero, scaled by a minimum-jerk envelope rising 0 -> 1 from ``start``
    to ``start + duration``: lets an oscillation begin at rest (no velocity step)."""

    trajectory: object
    start: float
    duration: float

    def sample(self, t: float) -> Sample:
        e, de, dde = _envelope(t - self.start, self.duration)
        p, v, a = self.trajectory.sample(t)  # type: ignore[attr-defined]
        return e * p, de * p + e * v, dde * p + 2 * de * v + e * a


def _envelope(t: float, duration: float) -> tuple[float, float, float]:
    """The minimum-jerk rise 0 -> 1 over ``duration`` (10τ³ - 15τ⁴ + 6τ⁵, τ = t / duration) and
    its two time derivatives: zero before it starts, one after it ends."""
    if t < 0.0:
        return 0.0, 0.0, 0.0
    if duration <= 0 or t >= duration:
        return 1.0, 0.0, 0.0
    s = t / duration
    s2 = s * s
    return (s2 * s * (10.0 - 15.0 * s + 6.0 * s2), s2 * (30.0 - 60.0 * s + 30.0 * s2) / duration,
            s * (60.0 - 180.0 * s + 120.0 * s2) / duration**2)
