"""Closed-loop internal forces (seed Eq 57-58 with the PI feedback the seed calls for after Eq 59).

Eq 57 gives the torques that make the *model's* internal forces equal their references. The
robot's real contact wrenches differ (model errors, the soft contact, a moving support), so the
internal forces the robot *senses* are fed back: per internal-force coordinate (each CoP moment,
normal moment and tension, ``internal_force_labels``)

    F_int,cmd = F_int,ref + Kp e + Ki ∫ e dt,    e = F_int,ref - W_int F_c,sensed

and ``F_int,cmd`` is what Eq 57 is asked for. Only the part of ``e`` that internal wrenches can
change is fed back (with two feet, one combination of the seven moments and tension is set by the
net moment, whatever the internal torques: integrating it would only wind up). The integral is
clamped (``limit``, anti-windup) and frozen while the command cannot be applied as asked (torques
saturated, or the request pulled back as infeasible by ``internal_force_planning``).

The coordinates are task-like: each has a reference, a model estimate (Eq 50 on the predicted
wrenches), a sensed value and an error, kept here for logs and telemetry (:meth:`coordinates`).

When a state adds contacts, the internal forces of the new contact set start where the robot is:
the reference begins at the sensed internal forces and blends into the state's references over
``blend`` seconds (minimum jerk), so nothing jumps from zero.
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields

import numpy as np

from wbosc.controller.torque_command import TorqueCommand
from wbosc.primitives.policies import PIDForcePolicy
from wbosc.primitives.trajectories import Ramp

#: Default clamp of each coordinate's integral term (N or N m).
DEFAULT_LIMIT = 20.0


@dataclass
class InternalForceGains:
    """Gains of the internal-force feedback, from the skill (``internal_forces: {kp, ki, limit}``)."""

    kp: float = 0.0
    ki: float = 0.0
    limit: float = DEFAULT_LIMIT

    def __post_init__(self) -> None:
        for name in INTERNAL_FORCE_GAIN_NAMES:
            value = getattr(self, name)
            if not (np.isfinite(value) and value >= 0):
                raise ValueError(f"internal_forces {name} must be finite and >= 0, got {value!r}")


#: The gains' names, in field order: the skill format, the wire protocol and the GUI name them so.
INTERNAL_FORCE_GAIN_NAMES: tuple[str, ...] = tuple(gain.name for gain in fields(InternalForceGains))


@dataclass
class InternalForceCoordinate:
    """One internal-force coordinate at the last tick, for logs and telemetry."""

    label: str
    reference: float
    model: float
    sensed: float | None
    correction: float

    @property
    def error(self) -> float | None:
        return None if self.sensed is None else self.reference - self.sensed


@dataclass
class InternalForceControl:
    """The PI feedback and the entry blend of one contact set's internal forces.

    Kept by the behavior across states: the integral (what the model gets wrong) carries over while
    the contact set is the same and restarts at zero when it changes.
    """

    gains: InternalForceGains = field(default_factory=InternalForceGains)
    period: float = 0.001
    labels: tuple[str, ...] = ()
    policy: PIDForcePolicy | None = None
    last: TorqueCommand | None = None
    _blend: Ramp | None = None
    _blend_time: float = 0.0
    _blend_duration: float = 0.0
    _correction: np.ndarray = field(default_factory=lambda: np.zeros(0))

    def set_gains(self, kp: float | None = None, ki: float | None = None, limit: float | None = None) -> None:
        """Change gains between ticks (invalid values raise and change nothing)."""
        self.gains = InternalForceGains(self.gains.kp if kp is None else float(kp),
                                        self.gains.ki if ki is None else float(ki),
                                        self.gains.limit if limit is None else float(limit))
        if self.policy is not None:
            self.policy.set_gains(kp=self.gains.kp, ki=self.gains.ki)
            self.policy.max_force = self.gains.limit if self.gains.limit > 0 else None

    def start_blend(self, duration: float) -> None:
        """The next tick's contact set is new: start its reference at the sensed internal forces."""
        self._blend_duration = max(0.0, float(duration))
        self._blend = None
        self._blend_time = 0.0

    @property
    def blend_pending(self) -> bool:
        return self._blend_duration > 0 and self._blend is None

    def begin_blend(self, sensed: np.ndarray, target: np.ndarray) -> None:
        """Fix the blend's start offset (sensed - target at the first tick of the new contact set)."""
        self._blend = Ramp(sensed - target, np.zeros_like(target), self._blend_duration)
        self._blend_time = 0.0

    def shift(self, size: int) -> np.ndarray | None:
        """Offset added to this tick's reference by the entry blend (None once it is over)."""
        if self._blend is None or self._blend.start.shape != (size,):
            return None
        if self._blend_time >= self._blend_duration:
            self._blend = None
            self._blend_duration = 0.0
            return None
        return self._blend.sample(self._blend_time)[0]

    def correction(self, size: int) -> np.ndarray | None:
        """The closed-loop term for the next tick, or None before the loop has sensed anything."""
        if self.policy is None or self.policy.dim != size:
            return None
        return self._correction

    def update(self, command: TorqueCommand) -> None:
        """Advance the loop with the tick just computed: its reference against what was sensed."""
        self.last = command
        self._blend_time += self.period
        labels = tuple(command.internal_labels)
        if labels != self.labels or self.policy is None:
            self.labels = labels
            self.policy = PIDForcePolicy(len(labels), kp=self.gains.kp, ki=self.gains.ki,
                                         max_force=self.gains.limit if self.gains.limit > 0 else None)
            self._correction = np.zeros(len(labels))
        if command.fault is not None or command.internal_sensed.shape != (len(labels),) or not labels:
            return
        plan = command.plan
        held = bool(command.saturated.any()) or (plan is not None and plan.applied_fraction < 1.0)
        error = command.internal_reference - command.internal_sensed
        if plan is not None:  # only what internal forces can change: the rest is the net wrench's
            error = plan.controllable @ error
        self._correction = self.policy.update(command.internal_reference - error, command.internal_reference,
                                              0.0 if held else self.period)

    def coordinates(self) -> list[InternalForceCoordinate]:
        """Reference, model estimate, sensed value and correction of each coordinate, last tick."""
        command = self.last
        if command is None or command.fault is not None:
            return []
        sensed = command.internal_sensed if command.internal_sensed.shape == command.internal_reference.shape else None
        return [
            InternalForceCoordinate(label, float(command.internal_reference[i]), float(command.internal_forces[i]),
                                    None if sensed is None else float(sensed[i]),
                                    float(command.internal_correction[i]))
            for i, label in enumerate(command.internal_labels)
        ]
