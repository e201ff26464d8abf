"""What a running skill is doing, read only: the read side of a :class:`BehaviorRunner`.

Telemetry, the GUI, headless metrics, experiments and tests read a run through these: its skill
and plant, clocks and state, transition and joint-limit logs, safety, the active state's tasks and
feasibility, measured contact forces and the gains an operator changed. Nothing here changes the
run; the runner (:mod:`~wbosc.behaviors.runtime.runner`) adds the lifecycle, the tick and the
operator API, and sets the attributes declared below.
"""

from __future__ import annotations

import numpy as np

from wbosc.behaviors.format.skill import Skill
from wbosc.behaviors.runtime.blocked import BlockedEpisode, BlockedTasks
from wbosc.behaviors.runtime.feasibility import INFEASIBLE_CONDITION, uncontrollable_directions
from wbosc.behaviors.runtime.joint_limits import JointLimitHit, JointLimitLog
from wbosc.behaviors.runtime.safety import SafetyMonitor, Trip
from wbosc.behaviors.runtime.skill_runtime import SkillRuntime
from wbosc.behaviors.runtime.state_machine import BreakpointHit
from wbosc.behaviors.runtime.transition_log import TransitionLog
from wbosc.controller.engine import WholeBodyController
from wbosc.controller.plant import Plant
from wbosc.controller.robot_model import RobotModel
from wbosc.controller.torque_command import TorqueCommand
from wbosc.primitives.action_primitive import ActionPrimitive
from wbosc.primitives.servo import ServoLoop, TickTiming
from wbosc.primitives.task import Task


class RunView:
    """Read-only accessors over a run's parts (set by :class:`BehaviorRunner`)."""

    robot: RobotModel  # the run's one model of the robot
    dt: float  # the servo period (s)
    paused: bool
    fallen: bool  # as sensed at the end of the last tick
    last_command: TorqueCommand | None
    last_torques: np.ndarray | None  # what the last tick sent (safe mode included)
    condition_numbers: dict[str, float]  # κ per task (Eq 45) of the last tick
    _plant: Plant
    _loop: ServoLoop
    _safety: SafetyMonitor
    _limits: JointLimitLog
    _blocked: BlockedTasks
    _runtime: SkillRuntime

    @property
    def skill(self) -> Skill:
        """The skill running (the latest reloaded version)."""
        return self._runtime.skill

    @property
    def plant(self) -> Plant:
        """The world the run acts on (what probes and tests measure on)."""
        return self._plant

    @property
    def time(self) -> float:
        return self._plant.time

    @property
    def current_state(self) -> str:
        return self._runtime.machine.current  # type: ignore[return-value]  # set once the runner has started

    @property
    def time_in_state(self) -> float:
        return self._runtime.machine.time_in_state

    @property
    def pending(self) -> str | None:
        """The state a transition waiting for confirmation goes to (step-by-step mode)."""
        return self._runtime.machine.pending

    @property
    def step_by_step(self) -> bool:
        return self._runtime.machine.step_by_step

    @property
    def log(self) -> TransitionLog:
        """The states entered, with time and cause: the start first, then the newest (bounded:
        :mod:`~wbosc.behaviors.runtime.transition_log`)."""
        return self._runtime.machine.log

    @property
    def completed(self) -> bool:
        """A terminal state was entered."""
        return self._runtime.machine.completed

    @property
    def failed(self) -> str | None:
        """Why the skill failed (a state timed out without a fallback, or the run was cut short)."""
        return self._runtime.machine.failed

    @property
    def trip(self) -> Trip | None:
        """Why and since when the run is in safe mode (None: it is not)."""
        return self._safety.trip

    @property
    def in_safe_mode(self) -> bool:
        return self._safety.tripped

    @property
    def safe_mode(self) -> str:
        """The safe mode a trip switches to (:mod:`~wbosc.behaviors.runtime.safety`)."""
        return self._safety.mode

    @property
    def saturation_time(self) -> float:
        """Seconds a torque may sit at its limit before the run trips."""
        return self._safety.saturation_time

    @property
    def breakpoints(self) -> list[BreakpointHit]:
        """Every breakpoint (a state's ``pause_when``) that started to hold, in order."""
        return self._runtime.machine.breakpoints

    @property
    def limit_hits(self) -> list[JointLimitHit]:
        """Every arrival of a joint at a position limit, in time order."""
        return self._limits.hits

    @property
    def blocked_tasks(self) -> dict[str, tuple[str, ...]]:
        """The tasks blocked in the last tick, each with the joints blocking it
        (:mod:`~wbosc.behaviors.runtime.blocked`)."""
        return self._blocked.current

    @property
    def blocked_episodes(self) -> list[BlockedEpisode]:
        """Every time a task was blocked in this run, in order."""
        return self._blocked.episodes

    def joints_at_limit(self) -> list[tuple[str, str]]:
        """(joint, "lower"/"upper") of the joints at a position limit in the last sensed state."""
        return self._limits.at_limit()

    @property
    def last_timing(self) -> TickTiming:
        """How long the last tick's control took, and its parts."""
        return self._loop.last_timing

    @property
    def model_period(self) -> int:
        """Servo ticks per update of the dynamic model (the skill's ``model_rate``)."""
        return self._loop.model_period

    @property
    def primitive(self) -> ActionPrimitive:
        """The active state's action primitive (a new object at each state entry and reload)."""
        return self._runtime.active.primitive

    def tasks(self) -> list[Task]:
        """The active state's tasks in priority order, its residual posture last."""
        return list(self._runtime.active.primitive.tasks())

    def task(self, name: str) -> Task:
        """A task of the active state by name (ValueError when it has none)."""
        return self._runtime.active.task(name)

    def priority_of(self, name: str) -> int:
        """The level of a task of the active state (0 the highest; the residual posture last)."""
        return self._runtime.active.primitive.priority_of(name)

    @property
    def controller(self) -> WholeBodyController:
        """The engine that computed :attr:`last_command` (its operators are read right after a tick)."""
        return self._loop.controller

    def condition_limit(self, name: str) -> float:
        """κ above which task ``name`` counts as infeasible: the skill's smallest ``infeasible``
        condition on it (:func:`~wbosc.behaviors.runtime.feasibility.condition_limits`)."""
        return self._runtime.condition_limits.get(name, INFEASIBLE_CONDITION)

    def uncontrollable(self, name: str) -> np.ndarray:
        """The task-space directions task ``name`` could not move in at the last tick, weakest
        first (seed Fig. 10; none while it is feasible or not a task of the state):
        :func:`~wbosc.behaviors.runtime.feasibility.uncontrollable_directions`."""
        kappa = self.condition_numbers.get(name)
        if kappa is None:
            return np.zeros((0, 0))
        return uncontrollable_directions(self.primitive, self._loop.controller, self.last_command, name, kappa,
                                         self.condition_limit(name))

    def tension_references(self) -> dict[str, float]:
        """The internal tension reference of each contact pair of the state (N, Eq 51), this tick."""
        return dict(self._runtime.active.primitive.internal.tensions)

    def teleop_targets(self) -> list[str]:
        return self._runtime.drives.targets()

    def measured_contact_forces(self) -> dict[str, float]:
        """Magnitude of the contact force the simulation applies on each contact body (N)."""
        contacts = self.robot.robot.contacts
        bodies = [c.body for c in contacts.values()]
        points = [self.robot.frame_placement(f"contact:{name}").translation for name in contacts]
        wrenches = self._plant.contact_wrenches(bodies, points)
        return {name: float(np.linalg.norm(w[:3])) for name, w in zip(contacts, wrenches)}

    # -- what the operator changed ------------------------------------------------------------
    @property
    def pending_events(self) -> frozenset[str]:
        """The events posted in this visit of the state (what ``event`` conditions see)."""
        return frozenset(self._runtime.active.context.events)

    def tuned_gains(self) -> dict[tuple[str, str], dict[str, np.ndarray]]:
        """Gains the operator changed, by (state, task): what "save gains" writes back."""
        return dict(self._runtime.overrides.tasks)

    def changed_gains(self) -> dict[tuple[str, str], dict[str, np.ndarray]]:
        """Of :meth:`tuned_gains`, only the gains the operator set (not those a task kept): what
        "save gains" writes, so a save changes no number nobody touched."""
        overrides = self._runtime.overrides
        return {key: {name: value for name, value in gains.items() if name in overrides.changed.get(key, ())}
                for key, gains in overrides.tasks.items()}

    def tuned_internal_force_gains(self) -> dict[str, dict[str, float]]:
        """Internal-force gains the operator changed, by state: what "save gains" writes back."""
        return self._runtime.tuned_internal_force_gains()
