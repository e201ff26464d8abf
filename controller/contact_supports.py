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

from collections import deque
from dataclasses import dataclass, field

import numpy as np
from numba import njit

from wbosc.controller.contact_space import ContactGeometry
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
    are zero. Samples at the same time replace each other; time going backwards (a plant reset)
    restarts the estimate. A teleported object reads as a few fast samples: accelerations are
    capped at :data:`MAX_ACCELERATION` (and :data:`MAX_ANGULAR_ACCELERATION`) so that a jump is no
    impulse in a controller.
    """

    def __init__(self) -> None:
        self._samples: deque[tuple[float, np.ndarray, np.ndarray]] = deque(maxlen=4)
        self._omegas: deque[tuple[float, np.ndarray]] = deque(maxlen=3)

    def add(self, time: float, position: np.ndarray, rotation: np.ndarray) -> SupportMotion:
        """Record the pose at ``time`` (rotation as a 3x3 matrix) and return the motion estimate."""
        position = np.asarray(position, dtype=float).copy()
        rotation = np.asarray(rotation, dtype=float).copy()
        if self._samples and time < self._samples[-1][0]:
            self._samples.clear()
            self._omegas.clear()
        elif self._samples and time == self._samples[-1][0]:
            self._samples.pop()
            if self._omegas and time <= self._omegas[-1][0]:
                self._omegas.pop()
        self._samples.append((float(time), position, rotation))
        if len(self._samples) >= 2:
            (t0, _, r0), (t1, _, r1) = self._samples[-2], self._samples[-1]
            self._omegas.append((0.5 * (t0 + t1), rotation_error(r1, r0) / (t1 - t0)))  # world axes
        velocity, acceleration = _derivatives([(t, p) for t, p, _ in self._samples])
        if len(self._omegas) >= 2:
            (ta, wa), (tb, wb) = self._omegas[-2], self._omegas[-1]
            alpha = (wb - wa) / (tb - ta)
            omega = wb + alpha * (time - tb)  # extrapolated from the mid-interval to now
        else:
            alpha = np.zeros(3)
            omega = self._omegas[-1][1] if self._omegas else np.zeros(3)
        return SupportMotion(position, rotation, velocity, omega, _capped(acceleration, MAX_ACCELERATION),
                             _capped(alpha, MAX_ANGULAR_ACCELERATION))


#: Caps on the magnitude of an estimated acceleration (10 g) and angular acceleration.
MAX_ACCELERATION = 100.0  # m/s²
MAX_ANGULAR_ACCELERATION = 1000.0  # rad/s²


def _capped(vector: np.ndarray, limit: float) -> np.ndarray:
    size = float(np.sqrt(vector @ vector))
    return vector * (limit / size) if size > limit else vector


#: Backward-difference weights of the cubic through four equally spaced samples (oldest first):
#: first and second derivative at the newest, times h and h² (h the spacing).
_VELOCITY_WEIGHTS = np.array([-2.0, 9.0, -18.0, 11.0]) / 6.0
_ACCELERATION_WEIGHTS = np.array([-1.0, 4.0, -5.0, 2.0])


def _derivatives(samples: list[tuple[float, np.ndarray]]) -> tuple[np.ndarray, np.ndarray]:
    """First and second time derivative at the last sample, from the polynomial through the samples
    (up to four: a cubic); zero where too few samples exist."""
    zero = np.zeros(3)
    if len(samples) < 2:
        return zero, zero
    times = np.array([t for t, _ in samples])
    values = np.array([p for _, p in samples])
    steps = np.diff(times)
    if len(samples) == 4 and np.ptp(steps) <= 1e-9 * steps[0]:  # the servo's fixed period: constant weights
        return _VELOCITY_WEIGHTS @ values / steps[0], _ACCELERATION_WEIGHTS @ values / steps[0] ** 2
    times -= times[-1]
    velocity = _polynomial_derivative(times, values, 1)
    acceleration = zero if len(samples) < 3 else _polynomial_derivative(times, values, 2)
    return velocity, acceleration


def _polynomial_derivative(times: np.ndarray, values: np.ndarray, order: int) -> np.ndarray:
    """``order``-th derivative at t = 0 of the interpolating polynomial through (times, values)."""
    scale = float(np.max(np.abs(times)))  # in units of the sample span: a well-conditioned solve
    vandermonde = np.vander(times / scale, len(times), increasing=True)
    coefficients = np.linalg.solve(vandermonde, values)
    return coefficients[order] * (1.0 if order == 1 else 2.0) / scale**order
