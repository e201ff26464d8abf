"""Fall and fault detection, and the safe mode a run switches to (live and headless).

:class:`SafetyMonitor` looks at every tick and *trips* on the first of:

* ``fell``: the plant reports a fall (:meth:`Plant.fallen <wbosc.controller.plant.Plant.fallen>`:
  the root body low, or a link other than a foot on the floor);
* ``non-finite state``: a joint position or velocity of the plant is NaN or infinite;
* ``controller fault``: the engine refused its own command (non-finite torques, a singular
  contact space) for longer than :data:`FAULT_TIME`;
* ``saturated``: some joint torque sat at its effort limit for longer than ``saturation_time``
  without a break (default :data:`SATURATION_TIME`);
* ``internal error``: an exception escaped a tick of a live engine (a bug;
  :meth:`SafetyMonitor.internal_error`): the engine stays up, reports it and can be reset.

Once tripped, the behavior stops (no goals, no transitions, no whole-body control) and every tick
sends the safe-mode torques instead (:meth:`ServoLoop.tick_safe <wbosc.primitives.servo.ServoLoop.tick_safe>`):

* ``damping`` (default): ``τ_i = −c · τmax_i · q̇_i`` with ``c =`` :data:`~wbosc.primitives.safe_mode.DAMPING`
  s/rad, clipped to the effort limits — every joint brakes, the robot settles without a kick;
* ``zero``: no torque at all (the robot goes limp).

(:mod:`wbosc.primitives.safe_mode`.) This module imports nothing heavy, so command lines can
offer its options quickly.

With a non-finite state nothing is stepped while it lasts (MuJoCo itself resets a diverged
simulation, so this is usually one tick). Only a reset (live: the ``reset`` command) clears the
trip. Transitions of the skill on ``{fallen: true}`` are still
evaluated in the tick of the fall (and logged); safe mode follows.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

from wbosc.primitives.safe_mode import SAFE_MODES

if TYPE_CHECKING:
    from wbosc.controller.torque_command import TorqueCommand

FAULT_TIME = 0.05  # s
SATURATION_TIME = 1.0  # s


@dataclass(frozen=True)
class Trip:
    """Why and when the run went to safe mode."""

    reason: str  # "fell", "non-finite state", "controller fault", "saturated", "internal error"
    detail: str
    time: float
    mode: str

    def as_dict(self) -> dict[str, object]:
        return {"reason": self.reason, "detail": self.detail, "time": round(self.time, 6), "mode": self.mode}

    def describe(self) -> str:
        return f"safe mode ({self.mode}) since t = {self.time:.3f} s: {self.reason} ({self.detail})"


class SafetyMonitor:
    """Watches each tick of a run; :attr:`trip` is set on the first fault (see the module docstring)."""

    def __init__(self, dt: float, mode: str = "damping", saturation_time: float = SATURATION_TIME) -> None:
        if mode not in SAFE_MODES:
            raise ValueError(f"unknown safe mode {mode!r}; modes: {', '.join(SAFE_MODES)}")
        if not saturation_time > 0:
            raise ValueError(f"saturation_time must be positive, got {saturation_time!r}")
        self.dt, self.mode, self.saturation_time = dt, mode, saturation_time
        self.reset()

    def reset(self) -> None:
        self.trip: Trip | None = None
        self._saturated_for = 0.0
        self._faulted_for = 0.0

    @property
    def tripped(self) -> bool:
        return self.trip is not None

    def internal_error(self, time: float, detail: str) -> Trip:
        """Trip on an exception that escaped a tick (a bug): the robot goes to safe mode, and a
        live engine, which calls this, stays up to report it and to be reset."""
        if self.trip is None:
            self.trip = Trip("internal error", detail, time, self.mode)
        return self.trip

    def check(self, time: float, finite: bool, fallen: bool, saturated: bool, command: TorqueCommand,
              joint_names: list[str]) -> Trip | None:
        """Look at the tick that just ran: whether the sensed state was ``finite`` (no NaN or
        infinity in q, v), the robot ``fallen``, some torque ``saturated`` (``command.saturated``
        has one set: the caller reads these, compiled); returns the trip if this tick caused one."""
        if self.trip is not None:
            return None
        self._saturated_for = self._saturated_for + self.dt if saturated else 0.0
        self._faulted_for = self._faulted_for + self.dt if command.fault is not None else 0.0
        if not finite:
            self.trip = Trip("non-finite state", "the simulated joint state is NaN or infinite", time, self.mode)
        elif fallen:
            self.trip = Trip("fell", "the robot is on the floor", time, self.mode)
        elif self._faulted_for > FAULT_TIME:
            self.trip = Trip("controller fault", str(command.fault), time, self.mode)
        elif self._saturated_for > self.saturation_time:
            joints = [name for name, s in zip(joint_names, command.saturated) if s]
            listed = ", ".join(joints[:3]) + (f" and {len(joints) - 3} more" if len(joints) > 3 else "")
            self.trip = Trip("saturated", f"{listed} at the effort limit for {self._saturated_for:.2f} s", time,
                             self.mode)
        return self.trip
