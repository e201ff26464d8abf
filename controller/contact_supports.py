"""What each contact touches: the surface normal and the motion of the support (seed Eq 5, 22).

The contact constraint of Eq 5 says the contact frame does not move: ``J_s ϑ̇ + J̇_s ϑ = 0``. A
contact on a moving support (a hand on a table that an operator lifts) instead moves with the
support's material point under it, so the constraint becomes

    J_s ϑ̇ + J̇_s ϑ = a_support                                              (Eq 5, moving support)

with ``a_support`` the classical acceleration of the support point at the contact (and, for a flat
contact, the support's angular acceleration). :func:`apply_supports` folds it into the drift the
contact-space operators use, so every operator downstream (Λ_s, J̄_s, the free acceleration, the
predicted contact wrenches of Eq 6) sees the moving support.

The surface frame of Eq 22 (z along the normal) of a point contact is the support's: the face of
the object it touches or an explicit normal, never the axes of the robot link. A flat contact is
held flat against its support, so its own frame already is the surface frame.

Support motion comes from poses the plant reports (as a motion-capture system would report a
table's pose): :class:`SupportMotionEstimator` differentiates them.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from wbosc.controller.contact_space import ContactGeometry
from wbosc.controller.kernel_cache import njit
from wbosc.controller.rotations import cross, rotation_error

#: Normal of a point contact with no declared support: the floor's.
FLOOR_NORMAL = np.array([0.0, 0.0, 1.0])


@dataclass(frozen=True)
class ContactSupport:
    """The support under one active contact, in world axes.

    ``normal``: unit surface normal pointing from the support into the robot (point contacts; None
    keeps the floor's). ``acceleration``: classical acceleration of the support's material point at
    the contact; ``angular_acceleration``: the support's angular acceleration (flat contacts).
    ``velocity`` / ``angular_velocity``: the same point's velocity and the support's angular
    velocity, for reporting the contact's slip relative to its support.
    """

    normal: np.ndarray | None = None
    velocity: np.ndarray = field(default_factory=lambda: np.zeros(3))
    acceleration: np.ndarray = field(default_factory=lambda: np.zeros(3))
    angular_velocity: np.ndarray = field(default_factory=lambda: np.zeros(3))
    angular_acceleration: np.ndarray = field(default_factory=lambda: np.zeros(3))


def surface_rotation(normal: np.ndarray) -> np.ndarray:
    """A rotation whose z column is ``normal`` (unit); x is world x (or y) made orthogonal to it.
    Point contacts get theirs every tick: one compiled call (``_surface_rotation``)."""
    return _surface_rotation(np.asarray(normal, dtype=np.float64))


@njit(cache=True)
def _surface_rotation(normal: np.ndarray) -> np.ndarray:
    z = normal / np.sqrt(normal @ normal)
    helper = np.array([1.0, 0.0, 0.0]) if abs(z[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    x = helper - (helper @ z) * z
    x /= np.sqrt(x @ x)
    rotation = np.empty((3, 3))
    rotation[:, 0] = x
    rotation[0, 1] = z[1] * x[2] - z[2] * x[1]  # y = z × x
    rotation[1, 1] = z[2] * x[0] - z[0] * x[2]
    rotation[2, 1] = z[0] * x[1] - z[1] * x[0]
    rotation[:, 2] = z
    return rotation


def apply_supports(geometry: ContactGeometry, supports: list[ContactSupport | None]) -> None:
    """Point-contact surface frames from the supports' normals (the floor's when none), and the
    supports' accelerations subtracted from the drift ``J̇_s v`` (Eq 5 on a moving support); in place."""
    for i, (contact, rows) in enumerate(zip(geometry.contacts, geometry.row_slices)):
        support = supports[i] if i < len(supports) else None
        if contact.kind != "flat":
            geometry.rotations[i] = surface_rotation(FLOOR_NORMAL if support is None or support.normal is None
                                                     else support.normal)
        if support is None:
            continue
        start = rows.start
        geometry.dJs_v[start : start + 3] -= support.acceleration
        if contact.kind == "flat":
            geometry.dJs_v[start + 3 : start + 6] -= support.angular_acceleration


@dataclass(frozen=True)
class SupportMotion:
    """Pose and motion of a rigid support at one instant (world axes, at the object's origin)."""

    position: np.ndarray
    rotation: np.ndarray
    velocity: np.ndarray
    angular_velocity: np.ndarray
    acceleration: np.ndarray
    angular_acceleration: np.ndarray

    def point_support(self, point: np.ndarray, normal: np.ndarray | None) -> ContactSupport:
        """The support under ``point``: its material point's velocity and classical acceleration
        ``a_o + α × r + ω × (ω × r)``, with ``normal`` for a point contact."""
        r = np.asarray(point, dtype=float) - self.position
        w = self.angular_velocity
        spin = cross(w, r)
        return ContactSupport(
            normal=normal,
            velocity=self.velocity + spin,
            acceleration=self.acceleration + cross(self.angular_acceleration, r) + cross(w, spin),
            angular_velocity=w.copy(),
            angular_acceleration=self.angular_acceleration.copy(),
        )


class SupportMotionEstimator:
    """Velocity and acceleration of an object from its sampled poses (backward differences), as a
    tracker would estimate them: for the supports of contacts and for obstacles alike.

    Position: derivatives at the last sample of the cubic through the last four samples (exact for
    motions up to a cubic in time). Rotation: angular velocities of the last sample intervals,
    differenced (lagging by about one sample). Before enough samples exist the missing derivatives
    are zero. A sample at the time of the last one replaces it (and the angular velocity computed
    with it); time going backwards (a plant reset) restarts the estimate. A teleported object reads
    as a few fast samples: accelerations are capped at :data:`MAX_ACCELERATION` (and
    :data:`MAX_ANGULAR_ACCELERATION`) so that a jump is no impulse in a controller.
    The samples live in fixed buffers and each one is taken in one compiled call
    (:func:`_add_sample`): one object's estimate took 42-57 µs of a runner tick as numpy calls,
    23-26 µs so.
    """

    def __init__(self) -> None:
        self._times = np.zeros(SAMPLES)
        self._positions = np.zeros((SAMPLES, 3))
        self._rotations = np.zeros((SAMPLES, 3, 3))
        self._omega_times = np.zeros(SAMPLES - 1)
        self._omegas = np.zeros((SAMPLES - 1, 3))
        self._counts = np.zeros(2, dtype=np.int64)  # samples kept, angular velocities kept

    def add(self, time: float, position: np.ndarray, rotation: np.ndarray) -> SupportMotion:
        """Record the pose at ``time`` (rotation as a 3x3 matrix) and return the motion estimate."""
        position = np.array(position, dtype=float).reshape(3)
        rotation = np.array(rotation, dtype=float).reshape(3, 3)
        velocity, acceleration, omega, alpha = _add_sample(
            self._times, self._positions, self._rotations, self._omega_times, self._omegas, self._counts,
            float(time), position, rotation, MAX_ACCELERATION, MAX_ANGULAR_ACCELERATION)
        return SupportMotion(position, rotation, velocity, omega, acceleration, alpha)


#: Samples kept: four, for the cubic through them.
SAMPLES = 4
#: Caps on the magnitude of an estimated acceleration (10 g) and angular acceleration.
MAX_ACCELERATION = 100.0  # m/s²
MAX_ANGULAR_ACCELERATION = 1000.0  # rad/s²

#: Backward-difference weights of the cubic through four equally spaced samples (oldest first):
#: first and second derivative at the newest, times h and h² (h the spacing).
_VELOCITY_WEIGHTS = np.array([-2.0, 9.0, -18.0, 11.0]) / 6.0
_ACCELERATION_WEIGHTS = np.array([-1.0, 4.0, -5.0, 2.0])


@njit(cache=True)
def _add_sample(times, positions, rotations, omega_times, omegas, counts, time, position, rotation,
                max_acceleration, max_angular_acceleration):
    """``SupportMotionEstimator.add`` on its buffers (``counts``: samples and angular velocities
    kept, oldest first); returns velocity, acceleration, angular velocity, angular acceleration."""
    n, m = counts[0], counts[1]
    if n > 0 and time < times[n - 1]:  # time went back: start afresh
        n = m = 0
    elif n > 0 and time == times[n - 1]:  # the same instant again: replaces the last sample
        if n >= 2:
            m -= 1  # and the angular velocity of the interval ending at it
        n -= 1
    if n == times.shape[0]:  # full: drop the oldest
        times[:-1], positions[:-1], rotations[:-1] = times[1:].copy(), positions[1:].copy(), rotations[1:].copy()
        n -= 1
    times[n], positions[n], rotations[n] = time, position, rotation
    n += 1
    if n >= 2:
        if m == omega_times.shape[0]:
            omega_times[:-1], omegas[:-1] = omega_times[1:].copy(), omegas[1:].copy()
            m -= 1
        t0, t1 = times[n - 2], times[n - 1]
        omega_times[m] = 0.5 * (t0 + t1)
        omegas[m] = rotation_error(rotations[n - 1], rotations[n - 2]) / (t1 - t0)  # world axes
        m += 1
    counts[0], counts[1] = n, m
    velocity, acceleration = _derivatives(times[:n], positions[:n])
    if m >= 2:
        alpha = (omegas[m - 1] - omegas[m - 2]) / (omega_times[m - 1] - omega_times[m - 2])
        omega = omegas[m - 1] + alpha * (time - omega_times[m - 1])  # extrapolated from the mid-interval to now
    else:
        alpha = np.zeros(3)
        omega = omegas[m - 1].copy() if m else np.zeros(3)
    return velocity, _capped(acceleration, max_acceleration), omega, _capped(alpha, max_angular_acceleration)


@njit(cache=True)
def _capped(vector: np.ndarray, limit: float) -> np.ndarray:
    size = np.sqrt(vector @ vector)
    return vector * (limit / size) if size > limit else vector


@njit(cache=True)
def _derivatives(times: np.ndarray, values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """First and second time derivative at the last sample, from the polynomial through the samples
    (up to four: a cubic); zero where too few samples exist."""
    n = times.shape[0]
    if n < 2:
        return np.zeros(3), np.zeros(3)
    steps = times[1:] - times[:-1]
    if n == 4 and steps.max() - steps.min() <= 1e-9 * steps[0]:  # the servo's fixed period: constant weights
        return _VELOCITY_WEIGHTS @ values / steps[0], _ACCELERATION_WEIGHTS @ values / steps[0] ** 2
    offsets = times - times[-1]
    velocity = _polynomial_derivative(offsets, values, 1)
    acceleration = np.zeros(3) if n < 3 else _polynomial_derivative(offsets, values, 2)
    return velocity, acceleration


@njit(cache=True)
def _polynomial_derivative(times: np.ndarray, values: np.ndarray, order: int) -> np.ndarray:
    """``order``-th derivative at t = 0 of the interpolating polynomial through (times, values)."""
    scale = np.max(np.abs(times))  # in units of the sample span: a well-conditioned solve
    n = times.shape[0]
    vandermonde = np.ones((n, n))  # columns: powers 0 .. n-1 of the scaled times
    for j in range(1, n):
        vandermonde[:, j] = vandermonde[:, j - 1] * (times / scale)
    coefficients = np.linalg.solve(vandermonde, values)
    return coefficients[order] * (1.0 if order == 1 else 2.0) / scale**order
