"""Goal trajectories for task objects: each sample gives position, velocity and acceleration.

Velocities and accelerations are exact derivatives, used as the PD policy's feedforward so a
moving goal is tracked without lag (Eq 41: ẍ = a_ref).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass
class Constant:
    value: np.ndarray

    def sample(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        zero = np.zeros_like(self.value, dtype=float)
        return np.asarray(self.value, dtype=float), zero, zero


@dataclass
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

    def sample(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        p0 = np.asarray(self.start, float)
        delta = np.asarray(self.end, float) - p0
        if self.duration <= 0 or t >= self.duration:
            return p0 + delta, np.zeros_like(delta), np.zeros_like(delta)
        T = self.duration
        v0 = np.zeros_like(delta) if self.start_velocity is None else np.asarray(self.start_velocity, float)
        a0 = np.zeros_like(delta) if self.start_acceleration is None else np.asarray(self.start_acceleration, float)
        c3 = (20 * delta - 12 * v0 * T - 3 * a0 * T**2) / (2 * T**3)
        c4 = (-30 * delta + 16 * v0 * T + 3 * a0 * T**2) / (2 * T**4)
        c5 = (12 * delta - 6 * v0 * T - a0 * T**2) / (2 * T**5)
        t = max(t, 0.0)
        position = p0 + v0 * t + 0.5 * a0 * t**2 + c3 * t**3 + c4 * t**4 + c5 * t**5
        velocity = v0 + a0 * t + 3 * c3 * t**2 + 4 * c4 * t**3 + 5 * c5 * t**4
        acceleration = a0 + 6 * c3 * t + 12 * c4 * t**2 + 20 * c5 * t**3
        return position, velocity, acceleration


@dataclass
class Sinusoid:
    """center + amplitude * sin(2π f t + phase), per coordinate."""

    center: np.ndarray
    amplitude: np.ndarray
    frequency: float
    phase: float = 0.0

    def sample(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        w = 2 * np.pi * self.frequency
        angle = w * t + self.phase
        amp = np.asarray(self.amplitude, float)
        return (
            np.asarray(self.center, float) + amp * np.sin(angle),
            amp * w * np.cos(angle),
            -amp * w * w * np.sin(angle),
        )


@dataclass
class Sum:
    """Superposition: the first trajectory plus the offsets of the others around zero."""

    parts: list

    def sample(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        samples = [part.sample(t) for part in self.parts]
        return tuple(np.sum([s[i] for s in samples], axis=0) for i in range(3))  # type: ignore[return-value]


@dataclass
class FadeIn:
    """A trajectory around zero, scaled by a minimum-jerk envelope rising 0 -> 1 from ``start``
    to ``start + duration``: lets an oscillation begin at rest (no velocity step)."""

    trajectory: object
    start: float
    duration: float

    def sample(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        e, de, dde = Ramp(np.zeros(1), np.ones(1), self.duration).sample(t - self.start)
        if t < self.start:
            e, de, dde = np.zeros(1), np.zeros(1), np.zeros(1)
        p, v, a = self.trajectory.sample(t)
        return e[0] * p, de[0] * p + e[0] * v, dde[0] * p + 2 * de[0] * v + e[0] * a
