"""Goal trajectories for task objects: each sample gives position, velocity and acceleration.

Velocities and accelerations are exact derivatives, used as the PD policy's feedforward so a
moving goal is tracked without lag (Eq 41: ẍ = a_ref).

Skills sample their goals every servo tick, so the coefficients are computed once, when a
trajectory is made, and a sample is one compiled call per part: every trajectory gives its
sample as one (3, n) array of rows position, velocity, acceleration (``rows``), which
composites (``Sum``, ``FadeIn``) combine row-wise, and ``sample`` splits it. The benchmark's CoM
goal (a ramp plus a fading-in sway) took 11.4 µs a sample through numpy, op by op on 3-vectors,
and takes 3.6 µs as rows (repeated warm, same run). A trajectory is immutable once made: make a
new one to change it.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from wbosc.controller.kernel_cache import njit
from wbosc.controller.rotations import angular_to_rpy_rates, exp3, matrix_to_rpy, right_jacobian3, rpy_rates_to_angular

Sample = tuple[np.ndarray, np.ndarray, np.ndarray]


def _split(rows: np.ndarray, shape: tuple[int, ...]) -> Sample:
    """Position, velocity and acceleration (views of ``rows``) in the trajectory's shape."""
    if len(shape) == 1:
        return rows[0], rows[1], rows[2]
    return rows[0].reshape(shape), rows[1].reshape(shape), rows[2].reshape(shape)


@njit(cache=True)
def _quintic_rows(coefficients: np.ndarray, t: float) -> np.ndarray:
    """p(t) = Σ_k c_k t^k and its two derivatives, for each column of ``coefficients`` (6, n)."""
    t2 = t * t
    t3 = t2 * t
    n = coefficients.shape[1]
    rows = np.empty((3, n))
    for j in range(n):
        c0, c1, c2, c3 = coefficients[0, j], coefficients[1, j], coefficients[2, j], coefficients[3, j]
        c4, c5 = coefficients[4, j], coefficients[5, j]
        rows[0, j] = c0 + c1 * t + c2 * t2 + c3 * t3 + c4 * t2 * t2 + c5 * t3 * t2
        rows[1, j] = c1 + 2.0 * c2 * t + 3.0 * c3 * t2 + 4.0 * c4 * t3 + 5.0 * c5 * t2 * t2
        rows[2, j] = 2.0 * c2 + 6.0 * c3 * t + 12.0 * c4 * t2 + 20.0 * c5 * t3
    return rows


@njit(cache=True)
def _rotation_ramp_rows(start_rotation: np.ndarray, coefficients: np.ndarray, t: float) -> np.ndarray:
    """Roll, pitch, yaw of R0 exp(ξ(t)) and their rates (:class:`RotationRamp`), ξ the quintic
    ``coefficients`` (6, 3) in R0's axes."""
    tangent = _quintic_rows(coefficients, t)
    xi, xi_rate, xi_acceleration = tangent[0], tangent[1], tangent[2]
    rotation = start_rotation @ exp3(xi)
    jr = right_jacobian3(xi)
    body_acceleration = jr @ xi_acceleration
    turning = np.array([xi[1] * xi_rate[2] - xi[2] * xi_rate[1], xi[2] * xi_rate[0] - xi[0] * xi_rate[2],
                        xi[0] * xi_rate[1] - xi[1] * xi_rate[0]])
    if np.linalg.norm(turning) > 1e-12 * (1.0 + np.dot(xi, xi) + np.dot(xi_rate, xi_rate)):
        step = 1e-6  # J̇r ξ̇ by a central difference of Jr along ξ̇ (zero when ξ̇ is parallel to ξ)
        body_acceleration += (right_jacobian3(xi + step * xi_rate) - right_jacobian3(xi - step * xi_rate)) @ xi_rate / (
            2.0 * step)
    rows = np.empty((3, 3))
    rows[0] = matrix_to_rpy(rotation)
    rate, acceleration = angular_to_rpy_rates(rows[0], rotation @ (jr @ xi_rate), rotation @ body_acceleration)
    rows[1], rows[2] = rate, acceleration
    return rows


@njit(cache=True)
def _sinusoid_rows(center: np.ndarray, amplitude: np.ndarray, w: float, angle: float) -> np.ndarray:
    """center + A sin(angle) and its two time derivatives (angular rate ``w``)."""
    sine, cosine = math.sin(angle), math.cos(angle)
    rows = np.empty((3, center.shape[0]))
    for j in range(center.shape[0]):
        rows[0, j] = center[j] + amplitude[j] * sine
        rows[1, j] = amplitude[j] * w * cosine
        rows[2, j] = -amplitude[j] * w * w * sine
    return rows


@njit(cache=True)
def _faded_rows(inner: np.ndarray, t: float, duration: float) -> np.ndarray:
    """e(t) x(t) and its two derivatives, e the minimum-jerk rise 0 -> 1 over ``duration``
    (10τ³ - 15τ⁴ + 6τ⁵, τ = t / duration: zero before it starts, one after it ends)."""
    if t < 0.0:
        return np.zeros_like(inner)
    if duration <= 0.0 or t >= duration:
        return inner.copy()
    s = t / duration
    s2 = s * s
    e = s2 * s * (10.0 - 15.0 * s + 6.0 * s2)
    de = s2 * (30.0 - 60.0 * s + 30.0 * s2) / duration
    dde = s * (60.0 - 180.0 * s + 120.0 * s2) / (duration * duration)
    rows = np.empty_like(inner)
    for j in range(inner.shape[1]):
        p, v, a = inner[0, j], inner[1, j], inner[2, j]
        rows[0, j] = e * p
        rows[1, j] = de * p + e * v
        rows[2, j] = dde * p + 2.0 * de * v + e * a
    return rows


class Trajectory(ABC):
    """What every trajectory here is: ``rows(t)``, its (3, n) position, velocity and acceleration
    rows, and ``shape``, the shape of one sample; ``sample(t)`` splits the rows in that shape."""

    @property
    @abstractmethod
    def shape(self) -> tuple[int, ...]:
        """The shape of one sample's position (and velocity, and acceleration)."""

    @abstractmethod
    def rows(self, t: float) -> np.ndarray:
        """Position, velocity and acceleration at ``t`` as the rows of one (3, n) array."""

    def sample(self, t: float) -> Sample:
        return _split(self.rows(t), self.shape)


@dataclass(frozen=True)
class Constant(Trajectory):
    value: np.ndarray
    _rows: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        value = np.asarray(self.value, dtype=float)
        rows = np.zeros((3, value.size))
        rows[0] = value.reshape(-1)
        object.__setattr__(self, "_rows", rows)

    @property
    def shape(self) -> tuple[int, ...]:
        return np.shape(self.value)

    def rows(self, t: float) -> np.ndarray:
        return self._rows.copy()


@dataclass(frozen=True)
class Ramp(Trajectory):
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
    _end: np.ndarray = field(init=False, repr=False, compare=False)  # the rows once arrived: at rest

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
        end = np.zeros((3, delta.size))
        end[0] = (p0 + delta).reshape(-1)
        object.__setattr__(self, "_coefficients", coefficients)
        object.__setattr__(self, "_shape", delta.shape)
        object.__setattr__(self, "_end", end)

    @property
    def shape(self) -> tuple[int, ...]:
        return self._shape

    def rows(self, t: float) -> np.ndarray:
        if self.duration <= 0 or t >= self.duration:
            return self._end.copy()
        return _quintic_rows(self._coefficients, max(t, 0.0))


@dataclass(frozen=True)
class RotationRamp(Trajectory):
    """Smooth move of a rotation from ``start`` to ``end`` (roll, pitch, yaw) along the shortest
    rotation between them, then hold: an orientation goal's ramp.

    Ramping roll, pitch and yaw one by one would turn about a wandering axis, the long way round
    across yaw ±π (3.1 -> -3.1 rad is 0.08 rad, not 6.2), with rates nobody fed forward. Here
    ``R(t) = R0 exp(ξ(t))``, ``ξ`` the quintic (``Ramp``) from 0 to ``log(R0ᵀ R1)`` in R0's axes,
    leaving with ``start_velocity`` and ``start_acceleration`` (roll-pitch-yaw rates, as a goal
    sample gives them; default zero: a minimum-jerk turn about one fixed axis) and arriving at
    rest. The angular velocity is ``R Jr(ξ) ξ̇`` (``Jr``: SO(3)'s right Jacobian, ``right_jacobian3``)
    and the acceleration ``R (Jr ξ̈ + J̇r ξ̇)``; ``J̇r ξ̇`` is zero when ``ξ̇`` is parallel to ``ξ``
    (from rest) and is taken by a central difference of ``Jr`` along ``ξ̇`` otherwise. Samples
    are roll, pitch, yaw with their exact rates (``angular_to_rpy_rates``), what the task's
    ``set_goal_vector`` turns back into angular feedforward."""

    start: np.ndarray
    end: np.ndarray
    duration: float
    start_velocity: np.ndarray | None = None
    start_acceleration: np.ndarray | None = None
    _start_rotation: np.ndarray = field(init=False, repr=False, compare=False)
    _tangent: Ramp = field(init=False, repr=False, compare=False)  # ξ(t), in R0's axes
    _end: np.ndarray = field(init=False, repr=False, compare=False)  # the rows once arrived: at rest

    def __post_init__(self) -> None:
        start = np.asarray(self.start, float).reshape(3)
        r0 = pin.rpy.rpyToMatrix(*start)
        r1 = pin.rpy.rpyToMatrix(*np.asarray(self.end, float).reshape(3))
        rate = np.zeros(3) if self.start_velocity is None else np.asarray(self.start_velocity, float).reshape(3)
        acceleration = (np.zeros(3) if self.start_acceleration is None
                        else np.asarray(self.start_acceleration, float).reshape(3))
        omega, alpha = rpy_rates_to_angular(start, rate, acceleration)
        # at ξ = 0, Jr = I and J̇r ξ̇ = -½ ξ̇ × ξ̇ = 0: ξ̇(0), ξ̈(0) are the body rates of R0
        tangent = Ramp(np.zeros(3), pin.log3(r0.T @ r1), float(self.duration), r0.T @ omega, r0.T @ alpha)
        end = np.zeros((3, 3))
        end[0] = pin.rpy.matrixToRpy(r1)
        object.__setattr__(self, "_start_rotation", r0)
        object.__setattr__(self, "_tangent", tangent)
        object.__setattr__(self, "_end", end)

    @property
    def shape(self) -> tuple[int, ...]:
        return (3,)

    @property
    def angle(self) -> float:
        """The angle turned (rad), about the axis ``log(R0ᵀ R1)``."""
        return float(np.linalg.norm(self._tangent.end))

    def rows(self, t: float) -> np.ndarray:
        if self.duration <= 0 or t >= self.duration:
            return self._end.copy()
        return _rotation_ramp_rows(self._start_rotation, self._tangent._coefficients, max(t, 0.0))


@dataclass(frozen=True)
class Stacked(Trajectory):
    """Trajectories of consecutive parts of one vector side by side (a pose goal: its position's
    ``Ramp``, then its orientation's ``RotationRamp``)."""

    parts: tuple
    _shape: tuple[int, ...] = field(init=False, repr=False, compare=False)  # every sample's: once, not per tick

    def __post_init__(self) -> None:
        object.__setattr__(self, "_shape", (sum(math.prod(part.shape) for part in self.parts),))

    @property
    def shape(self) -> tuple[int, ...]:
        return self._shape

    def rows(self, t: float) -> np.ndarray:
        return np.concatenate([part.rows(t) for part in self.parts], axis=1)


@dataclass(frozen=True)
class Sinusoid(Trajectory):
    """center + amplitude * sin(2π f t + phase), per coordinate."""

    center: np.ndarray
    amplitude: np.ndarray
    frequency: float
    phase: float = 0.0
    _center: np.ndarray = field(init=False, repr=False, compare=False)  # both broadcast and flat
    _amplitude: np.ndarray = field(init=False, repr=False, compare=False)
    _shape: tuple[int, ...] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        center, amplitude = np.broadcast_arrays(np.asarray(self.center, float), np.asarray(self.amplitude, float))
        object.__setattr__(self, "_center", np.ascontiguousarray(center).reshape(-1))
        object.__setattr__(self, "_amplitude", np.ascontiguousarray(amplitude).reshape(-1))
        object.__setattr__(self, "_shape", center.shape)

    @property
    def shape(self) -> tuple[int, ...]:
        return self._shape

    def rows(self, t: float) -> np.ndarray:
        w = 2 * math.pi * self.frequency
        return _sinusoid_rows(self._center, self._amplitude, w, w * t + self.phase)


@dataclass(frozen=True)
class Sum(Trajectory):
    """Superposition: the first trajectory plus the offsets of the others around zero."""

    parts: tuple

    @property
    def shape(self) -> tuple[int, ...]:
        return self.parts[0].shape

    def rows(self, t: float) -> np.ndarray:
        rows = self.parts[0].rows(t)
        for part in self.parts[1:]:
            rows = rows + part.rows(t)
        return rows


@dataclass(frozen=True)
class FadeIn(Trajectory):
    """A trajectory around zero, scaled by a minimum-jerk envelope rising 0 -> 1 from ``start``
    to ``start + duration``: lets an oscillation begin at rest (no velocity step)."""

    trajectory: Trajectory
    start: float
    duration: float

    @property
    def shape(self) -> tuple[int, ...]:
        return self.trajectory.shape

    def rows(self, t: float) -> np.ndarray:
        return _faded_rows(self.trajectory.rows(t), t - self.start, float(self.duration))


def load_kernels() -> None:
    """Sample each compiled part once (a ramp under way, a rotation ramp, a sinusoid, a fade-in):
    numba compiles a kernel, or loads it from its cache, on its first call, and a runner makes that
    call at its start rather than when a state first starts a ramp (measured with the cache: reach.yaml's tick
    that starts the hand's ramp took 5.4 ms, 1.3 ms after this)."""
    FadeIn(Sinusoid(np.zeros(1), np.ones(1), 1.0), 0.0, 1.0).sample(0.5)
    Ramp(np.zeros(1), np.ones(1), 1.0).sample(0.5)
    RotationRamp(np.zeros(3), np.array([0.1, 0.2, 0.3]), 1.0, np.array([0.1, 0.0, 0.0])).sample(0.5)
