"""Control policies of task objects: from task error and velocity to a reference.

``PDPolicy`` is the motion policy of Corollary 1 (Eq 38, 41): a reference acceleration
``a_ref = ẍ_goal + kp e + kd (ẋ_goal - ẋ)``, optionally with Khatib's velocity saturation, which
caps the speed at which a large error is closed without changing small-error behaviour.
"""

from __future__ import annotations

import math
from typing import ClassVar

import numpy as np

from wbosc.controller.kernel_cache import njit
from wbosc.primitives.bound_arrays import InPlaceArray


def _as_gain(value: float | np.ndarray, dim: int, name: str) -> np.ndarray:
    """A gain as one value per coordinate: one number for all, or exactly ``dim`` numbers."""
    try:
        given = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a number or a list of {dim} numbers") from None
    if given.ndim > 1 or (given.ndim == 1 and given.size not in (1, dim)):
        raise ValueError(f"{name} must be one number or {dim} (one per coordinate of the task), "
                         f"got {given.size if given.ndim == 1 else given.shape}")
    gain = np.broadcast_to(given.reshape(-1), (dim,)).copy()
    if not np.all(np.isfinite(gain)) or np.any(gain < 0):
        bad = gain[~(np.isfinite(gain) & (gain >= 0))][0]
        raise ValueError(f"{name} must be finite and non-negative, got {bad:g}")
    return gain


#: Margins of the discrete PD loop at the servo period ``dt`` (unit task mass, Eq 41): the loop
#: stays stable and well damped for ``kp dt² <= KP_DT2`` and ``kd dt <= KD_DT`` (the sampled
#: loop goes unstable near ``kp dt² = 4 - 2 kd dt``; these are 40 and 4 times below).
KP_DT2 = 0.1
KD_DT = 0.5


def gain_limits(dt: float) -> tuple[float, float]:
    """Largest ``kp`` (1/s²) and ``kd`` (1/s) a servo loop of period ``dt`` runs safely."""
    return KP_DT2 / dt**2, KD_DT / dt


class GainPolicy:
    """What every policy shares: the names of the gains it really has (``GAINS``, the skill-file
    keys, what a GUI shows and an operator may set through ``set_gains``) and their values."""

    GAINS: ClassVar[tuple[str, ...]]

    def gains(self) -> dict[str, np.ndarray]:
        """Each gain of ``GAINS`` (one value per coordinate), copied."""
        return {name: getattr(self, name).copy() for name in self.GAINS}


@njit(cache=True)
def pd_reference_into(kp: np.ndarray, kd: np.ndarray, error: np.ndarray, velocity_error: np.ndarray,
                      feedforward: np.ndarray, max_velocity: float, reference: np.ndarray) -> None:
    """a_ref = ẍ_goal + kp e - kd ẋ_err, or with the speed capped at ``max_velocity`` (inf: no cap):
    ẍ_goal + kd (v_des - ẋ_err), v_des = (kp / kd) e scaled to at most ``max_velocity``; written
    into ``reference``. Gains have one entry per coordinate or a single one for all."""
    n = error.shape[0]
    kp_step = 1 if kp.shape[0] > 1 else 0
    kd_step = 1 if kd.shape[0] > 1 else 0
    ff_step = 1 if feedforward.shape[0] > 1 else 0
    capped = max_velocity < np.inf
    for i in range(kd.shape[0]):
        if not kd[i] > 0.0:
            capped = False
    if not capped:
        for i in range(n):
            reference[i] = feedforward[i * ff_step] + kp[i * kp_step] * error[i] - kd[i * kd_step] * velocity_error[i]
        return
    desired = np.empty(n)
    for i in range(n):
        desired[i] = kp[i * kp_step] / kd[i * kd_step] * error[i]
    speed = math.sqrt(desired @ desired)
    scale = max_velocity / speed if speed > max_velocity else 1.0
    for i in range(n):
        reference[i] = feedforward[i * ff_step] + kd[i * kd_step] * (desired[i] * scale - velocity_error[i])


@njit(cache=True)
def pd_reference(kp: np.ndarray, kd: np.ndarray, error: np.ndarray, velocity_error: np.ndarray,
                 feedforward: np.ndarray, max_velocity: float) -> np.ndarray:
    """``pd_reference_into`` returning a new array."""
    reference = np.empty(error.shape[0])
    pd_reference_into(kp, kd, error, velocity_error, feedforward, max_velocity, reference)
    return reference


@njit(cache=True)
def pd_motion_into(kp: np.ndarray, kd: np.ndarray, error: np.ndarray, jacobian: np.ndarray, v: np.ndarray,
                   goal_velocity: np.ndarray, feedforward: np.ndarray, max_velocity: float,
                   velocity_error: np.ndarray, reference: np.ndarray) -> None:
    """The velocity error ẋ_err = J v - ẋ_goal and ``pd_reference_into`` of it, written into
    ``velocity_error`` and ``reference`` (the tasks' compiled evaluations end with it)."""
    rows, columns = jacobian.shape
    for i in range(rows):
        rate = 0.0
        for j in range(columns):
            rate += jacobian[i, j] * v[j]
        velocity_error[i] = rate - goal_velocity[i]
    pd_reference_into(kp, kd, error, velocity_error, feedforward, max_velocity, reference)


@njit(cache=True)
def pd_motion(kp: np.ndarray, kd: np.ndarray, error: np.ndarray, jacobian: np.ndarray, v: np.ndarray,
              goal_velocity: np.ndarray, feedforward: np.ndarray, max_velocity: float) -> tuple[np.ndarray, np.ndarray]:
    """``pd_motion_into`` returning new arrays (a task's evaluation enters compiled code once)."""
    velocity_error = np.empty(jacobian.shape[0])
    reference = np.empty(jacobian.shape[0])
    pd_motion_into(kp, kd, error, jacobian, v, goal_velocity, feedforward, max_velocity, velocity_error, reference)
    return velocity_error, reference


def critical_damping(kp: float | np.ndarray) -> float | np.ndarray:
    """The default ``kd`` of a ``kp``: ``2 sqrt(kp)``, critical damping of the unit-mass task
    dynamics that Eq 41 produces (the one home of this default: policies, the skill loader and
    the gain saver all take it from here)."""
    return 2.0 * np.sqrt(kp)


class PDPolicy(GainPolicy):
    """Proportional-derivative motion policy with optional velocity saturation.

    ``kd`` defaults to ``critical_damping(kp)``. The gains and the cap are arrays written in place
    (``InPlaceArray``): a primitive's task table may hold views of them.
    """

    GAINS = ("kp", "kd")
    kp = InPlaceArray()
    kd = InPlaceArray()
    #: (1,) ``max_velocity`` as the compiled policies take it (inf: no cap)
    cap = InPlaceArray()

    def __init__(self, dim: int, kp: float | np.ndarray, kd: float | np.ndarray | None = None,
                 max_velocity: float | None = None) -> None:
        self.dim = dim
        self.kp = _as_gain(kp, dim, "kp")
        self.kd = _as_gain(critical_damping(self.kp) if kd is None else kd, dim, "kd")
        self.max_velocity = max_velocity

    @property
    def max_velocity(self) -> float | None:
        return self._max_velocity

    @max_velocity.setter
    def max_velocity(self, value: float | None) -> None:
        if value is not None and not (np.isfinite(value) and value > 0):
            raise ValueError(f"max_velocity must be positive, got {value!r}")
        self._max_velocity = value
        self.cap = np.array([np.inf if value is None else float(value)])

    @property
    def velocity_cap(self) -> float:
        """``max_velocity`` as the compiled policies take it (inf: no cap)."""
        return float(self.cap[0])

    def set_gains(self, kp: float | np.ndarray | None = None, kd: float | np.ndarray | None = None) -> None:
        """Change gains between ticks; invalid values raise and leave the gains unchanged."""
        new_kp = self.kp if kp is None else _as_gain(kp, self.dim, "kp")
        new_kd = self.kd if kd is None else _as_gain(kd, self.dim, "kd")
        self.kp, self.kd = new_kp, new_kd

    def motion(self, error: np.ndarray, jacobian: np.ndarray, v: np.ndarray, goal_velocity: np.ndarray,
               feedforward: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The velocity error ``J v - ẋ_goal`` and a_ref from it (compiled: ``pd_motion``)."""
        return pd_motion(self.kp, self.kd, error, jacobian, v, goal_velocity, feedforward, self.velocity_cap)

    def reference(self, error: np.ndarray, velocity_error: np.ndarray, feedforward: np.ndarray) -> np.ndarray:
        """a_ref from the error (goal - x), velocity error (ẋ - ẋ_goal) and ẍ_goal (compiled:
        ``pd_reference``)."""
        return pd_reference(self.kp, self.kd, error, velocity_error, feedforward, self.velocity_cap)


class RepulsionPolicy(GainPolicy):
    """One-sided repulsion field on a distance coordinate (seed Sec. 3.3, Fig. 9, 13).

    For a distance ``d`` (robot to obstacle, or between two robot bodies) with rate ``ḋ``, inside
    the influence distance ``d_i`` the reference acceleration is

        a_ref = kp max(d_s - d, 0) - s(d) kd min(ḋ, 0),   s(d) = clip((d_i - d) / (d_i - d_s), 0, 1)

    a spring that only pushes (towards the safety distance ``d_s``, never pulls towards the
    obstacle) plus a damper that only brakes an approach, faded in across the influence band so
    the reference starts from zero when the task activates. Approaches slower than about
    ``kd (d_i - d_s) / 2`` stop before reaching ``d_s``; faster ones are pushed back out by the
    spring. Outside ``d_i`` the task has no rows (see the distance tasks).
    """

    GAINS = ("kp", "kd")

    def __init__(self, kp: float, kd: float | None, safety_distance: float, influence_distance: float) -> None:
        self.kp = _as_gain(kp, 1, "kp")
        self.kd = _as_gain(critical_damping(self.kp) if kd is None else kd, 1, "kd")
        if not influence_distance > safety_distance:
            raise ValueError(f"influence_distance ({influence_distance}) must exceed "
                             f"safety_distance ({safety_distance})")
        self.safety_distance = float(safety_distance)
        self.influence_distance = float(influence_distance)
        #: accepted for interface compatibility with PDPolicy; the repulsion field does not use it
        self.max_velocity: float | None = None

    def set_gains(self, kp: float | np.ndarray | None = None, kd: float | np.ndarray | None = None) -> None:
        """Same contract as :meth:`PDPolicy.set_gains` (one coordinate; invalid values raise)."""
        new_kp = self.kp if kp is None else _as_gain(kp, 1, "kp")
        new_kd = self.kd if kd is None else _as_gain(kd, 1, "kd")
        self.kp, self.kd = new_kp, new_kd

    def reference(self, distance: float, rate: float) -> float:
        """a_ref for distance ``d`` and its rate ``ḋ`` (only meaningful inside the influence band)."""
        band = self.influence_distance - self.safety_distance
        fade = min(max((self.influence_distance - distance) / band, 0.0), 1.0)
        return float(self.kp[0] * max(self.safety_distance - distance, 0.0) - fade * self.kd[0] * min(rate, 0.0))


@njit(cache=True)
def pid_force_step(measured: np.ndarray, desired: np.ndarray, dt: float, kp: np.ndarray, ki: np.ndarray,
                   kv: np.ndarray, integral: np.ndarray, force_rate: np.ndarray, last_measured: np.ndarray,
                   has_last: bool, alpha: float, max_force: float,
                   feedforward: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """One step of ``PIDForcePolicy.update`` per coordinate, in one call: the filtered force rate
    (when a last measurement exists), the integral (clipped to ±``max_force``) and the commanded
    force ``feedforward + integral - kp e - kv ḟ`` (clipped too; ``max_force = inf``: no limit).
    Returns force, integral, force rate."""
    n = measured.shape[0]
    force = np.empty(n)
    new_integral = np.empty(n)
    new_rate = np.empty(n)
    for i in range(n):
        error = measured[i] - desired[i]
        rate = force_rate[i]
        if has_last and dt > 0:
            raw = (measured[i] - last_measured[i]) / dt
            rate = rate + alpha * (raw - rate)
        held = min(max(integral[i] - ki[i] * error * dt, -max_force), max_force)
        new_rate[i] = rate
        new_integral[i] = held
        force[i] = min(max(feedforward[i] + held - kp[i] * error - kv[i] * rate, -max_force), max_force)
    return force, new_integral, new_rate


class PIDForcePolicy(GainPolicy):
    """Force feedback of Corollary 2 (seed Eq 42) for force-controlled task levels:

        F = F_ff - Kp (F_k - F_des) - Kv Ḟ_k - Ki ∫_0^t (F_k - F_des) dt

    ``F_k`` is the measured force at the operational point, ``F_des`` the desired one; ``F_ff`` an
    optional feedforward (0 in the seed). With ``kp = kv = 0`` it is the purely integral law of the
    dual-hand tension task (Eq 69). ``Ḟ_k`` is a first-order filtered finite difference of the
    measurements (time constant ``derivative_filter``), the integral is clamped to
    ``|Ki ∫| <= max_force`` (anti wind-up) when ``max_force`` is given, and so is the output.
    Its gains are ``ki``, ``kp`` and ``kv`` (no ``kd``: ``kd`` is accepted as an alias of ``kv``).
    """

    GAINS = ("ki", "kp", "kv")

    def __init__(self, dim: int, kp: float | np.ndarray = 0.0, ki: float | np.ndarray = 0.0,
                 kv: float | np.ndarray = 0.0, max_force: float | None = None,
                 derivative_filter: float = 0.01) -> None:
        self.dim = dim
        self.kp = _as_gain(kp, dim, "kp")
        self.ki = _as_gain(ki, dim, "ki")
        self.kv = _as_gain(kv, dim, "kv")
        if max_force is not None and not (np.isfinite(max_force) and max_force > 0):
            raise ValueError(f"max_force must be positive, got {max_force!r}")
        self.max_force = max_force
        self.max_velocity: float | None = None  # interface compatibility with PDPolicy; unused
        self.derivative_filter = float(derivative_filter)
        self.reset()

    def reset(self, integral_force: np.ndarray | float | None = None) -> None:
        """Forget the history; optionally start the integral term at a given force Ki ∫."""
        self.integral_force = np.zeros(self.dim) if integral_force is None else (
            np.broadcast_to(np.asarray(integral_force, dtype=float), (self.dim,)).copy())
        self._last_measured: np.ndarray | None = None
        self.force_rate = np.zeros(self.dim)
        self._no_feedforward = np.zeros(self.dim)

    @property
    def kd(self) -> np.ndarray:
        """Alias of ``kv`` (the derivative gain), for the PDPolicy-shaped gain interface."""
        return self.kv

    def set_gains(self, kp: float | np.ndarray | None = None, kd: float | np.ndarray | None = None,
                  ki: float | np.ndarray | None = None, kv: float | np.ndarray | None = None) -> None:
        """Change gains between ticks (``kd`` is an alias of Eq 42's Kv, ``kv`` wins); invalid
        values raise, nothing changes."""
        kv = kd if kv is None else kv
        new = [getattr(self, n) if v is None else _as_gain(v, self.dim, n)
               for n, v in (("kp", kp), ("kv", kv), ("ki", ki))]
        self.kp, self.kv, self.ki = new

    def update(self, measured: np.ndarray, desired: np.ndarray, dt: float,
               feedforward: np.ndarray | float | None = None) -> np.ndarray:
        """Advance by ``dt`` with the latest measurement and return the commanded force (compiled:
        ``pid_force_step``)."""
        measured = np.ascontiguousarray(measured, dtype=float).reshape(self.dim)
        desired = np.ascontiguousarray(desired, dtype=float).reshape(self.dim)
        last = self._last_measured
        alpha = dt / (dt + self.derivative_filter) if dt > 0 else 0.0
        feedforward = (self._no_feedforward if feedforward is None else
                       np.ascontiguousarray(np.broadcast_to(np.asarray(feedforward, dtype=float), (self.dim,))))
        force, self.integral_force, self.force_rate = pid_force_step(
            measured, desired, float(dt), self.kp, self.ki, self.kv, self.integral_force, self.force_rate,
            measured if last is None else last, last is not None, alpha,
            np.inf if self.max_force is None else float(self.max_force), feedforward)
        self._last_measured = measured.copy()
        return force
