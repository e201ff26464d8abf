"""Goal trajectories for task objects: each sample gives position, velocity and acceleration.

Velocities and accelerations are exact derivatives, used as the PD policy's feedforward so a
moving goal is tracked without lag (Eq 41: ẍ = a_ref).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np


class Trajectory(Protocol):
    def sample(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(position, velocity, acceleration) at time t (s) since the trajectory started."""


@dataclass
class Constant:
    value: np.ndarray

    def sample(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        zero = np.zeros_like(self.value, dtype=float)
        return np.asarray(self.value, dtype=float), zero, zero


@dataclass
class Ramp:
    """Minimum-jerk move from ``start`` to ``end`` over ``duration`` seconds, then hold."""

    start: np.ndarray
    end: np.ndarray
    duration: float

    def sample(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        start, delta = np.asarray(self.start, float), np.asarray(self.end, float) - np.asarray(self.start, float)
        if self.duration <= 0 or t >= self.duration:
            return start + delta, np.zeros_like(delta), np.zeros_like(delta)
        s = max(t, 0.0) / self.duration
        pos = 10 * s**3 - 15 * s**4 + 6 * s**5
        vel = (30 * s**2 - 60 * s**3 + 30 * s**4) / self.duration
        acc = (60 * s - 180 * s**2 + 120 * s**3) / self.duration**2
        return start + pos * delta, vel * delta, acc * delta

    @property
    def finished_at(self) -> float:
        return self.duration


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
