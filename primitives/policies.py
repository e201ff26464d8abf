"""Control policies of task objects: from task error and velocity to a reference.

``PDPolicy`` is the motion policy of Corollary 1 (Eq 38, 41): a reference acceleration
``a_ref = ẍ_goal + kp e + kd (ẋ_goal - ẋ)``, optionally with Khatib's velocity saturation, which
caps the speed at which a large error is closed without changing small-error behaviour.
"""

from __future__ import annotations

import numpy as np


def _as_gain(value: float | np.ndarray, dim: int, name: str) -> np.ndarray:
    gain = np.broadcast_to(np.asarray(value, dtype=float), (dim,)).copy()
    if not np.all(np.isfinite(gain)) or np.any(gain < 0):
        raise ValueError(f"{name} must be finite and non-negative, got {value!r}")
    return gain


class PDPolicy:
    """Proportional-derivative motion policy with optional velocity saturation.

    ``kd`` defaults to ``2 sqrt(kp)`` (critical damping of the unit-mass task dynamics that
    Eq 41 produces).
    """

    def __init__(self, dim: int, kp: float | np.ndarray, kd: float | np.ndarray | None = None,
                 max_velocity: float | None = None) -> None:
        self.dim = dim
        self.kp = _as_gain(kp, dim, "kp")
        self.kd = _as_gain(2.0 * np.sqrt(self.kp) if kd is None else kd, dim, "kd")
        self.max_velocity = max_velocity

    @property
    def max_velocity(self) -> float | None:
        return self._max_velocity

    @max_velocity.setter
    def max_velocity(self, value: float | None) -> None:
        if value is not None and not (np.isfinite(value) and value > 0):
            raise ValueError(f"max_velocity must be positive, got {value!r}")
        self._max_velocity = value

    def set_gains(self, kp: float | np.ndarray | None = None, kd: float | np.ndarray | None = None) -> None:
        """Change gains between ticks; invalid values raise and leave the gains unchanged."""
        new_kp = self.kp if kp is None else _as_gain(kp, self.dim, "kp")
        new_kd = self.kd if kd is None else _as_gain(kd, self.dim, "kd")
        self.kp, self.kd = new_kp, new_kd

    def reference(self, error: np.ndarray, velocity_error: np.ndarray, feedforward: np.ndarray) -> np.ndarray:
        """a_ref from the error (goal - x), velocity error (ẋ - ẋ_goal) and ẍ_goal."""
        if self._max_velocity is None or not np.all(self.kd > 0):
            return feedforward + self.kp * error - self.kd * velocity_error
        desired_velocity = (self.kp / self.kd) * error
        speed = float(np.sqrt(desired_velocity @ desired_velocity))
        if speed > self._max_velocity:
            desired_velocity *= self._max_velocity / speed
        return feedforward + self.kd * (desired_velocity - velocity_error)
