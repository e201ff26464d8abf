"""The behavior runner: a skill's state machine executed on the engine, tick by tick.

Each state is an action primitive (seed Fig. 11). A tick samples the goals, computes the
torques, steps the physics, then evaluates the active state's transitions in order; the first
that holds switches state before the next tick, so control never skips a tick. Every transition is
logged with its time and cause.

The runner composes the parts that do the work, each in its own module: the state machine
(:mod:`~wbosc.behaviors.runtime.state_machine`), the active state's tasks, goals and primitive
(:mod:`~wbosc.behaviors.runtime.state_runtime`), the scene drives
(:mod:`~wbosc.behaviors.runtime.scene_drives`), the joint-limit log
(:mod:`~wbosc.behaviors.runtime.joint_limits`), the safety monitor
(:mod:`~wbosc.behaviors.runtime.safety`) and the telemetry
(:mod:`~wbosc.behaviors.runtime.telemetry`); what a run is doing is read through its read side,
:class:`~wbosc.behaviors.runtime.run_view.RunView`. Everything that follows from the skill file is one
:class:`~wbosc.behaviors.runtime.skill_runtime.SkillRuntime`; a reload builds the next one beside
it and swaps it in with one assignment.

Operator API (single-threaded: a GUI or network service must call it from the servo thread,
between ticks): ``force_transition``, ``confirm``, ``pause``/``resume``, ``reset``,
``set_step_by_step``, ``post_event``, ``set_gains``, ``set_task_goal``, ``set_tension``,
``set_internal_force_gains``, ``teleop_move``, ``reload``; the wire protocol's commands map onto
it in :mod:`~wbosc.behaviors.runtime.commands`.
Pausing freezes the simulation (no physics, no control); the robot is held exactly where it is.
"""

from __future__ import annotations

import numpy as np

from wbosc.behaviors.format.skill import Skill
from wbosc.behaviors.runtime.blocked import BlockedTasks
from wbosc.behaviors.runtime.initial_state import initial_configuration
from wbosc.behaviors.runtime.joint_limits import JointLimitLog
from wbosc.behaviors.runtime.run_view import RunView
from wbosc.behaviors.runtime.safety import SATURATION_TIME, SafetyMonitor, Trip
from wbosc.behaviors.runtime.skill_runtime import SkillRuntime
from wbosc.behaviors.runtime.state_machine import Entry
from wbosc.behaviors.runtime.telemetry import internal_force_telemetry, snapshot
from wbosc.behaviors.runtime.tick_checks import all_finite, any_set
from wbosc.behaviors.runtime.tick_checks import load_kernels as load_tick_kernels
from wbosc.controller.internal_forces import InternalForceReference
from wbosc.controller.plant import Plant, simulated_plant
from wbosc.controller.torque_command import TorqueCommand
from wbosc.primitives.internal_force_control import InternalForceGains
from wbosc.primitives.kernel_warm_up import warm_up_kernels
from wbosc.primitives.servo import ServoLoop

#: Distinct event names one visit of a state holds (posted events clear when the state changes).
MAX_PENDING_EVENTS = 64


class BehaviorRunner(RunView):
    """Runs a validated :class:`Skill` on a plant with the WBOSC engine.

    ``plant``: the robot and its world (:class:`~wbosc.controller.plant.Plant`), built by the
    caller for the skill's robot and scene; by default the simulated one
    (:func:`~wbosc.controller.plant.simulated_plant`). The runner reads the world only through it.
    ``seed``: start from a reproducibly perturbed posture (:mod:`~wbosc.behaviors.runtime.initial_state`);
    None (the default) starts exactly at home.
    """

    def __init__(self, skill: Skill, plant: Plant | None = None, seed: int | None = None, *,
                 safe_mode: str = "damping", saturation_time: float = SATURATION_TIME) -> None:
        self.seed = seed
        self.robot = skill.loaded_robot.robot_model()  # the run's one model of the robot
        if plant is None:
            plant = simulated_plant(skill.loaded_robot.description, skill.scene_objects(), physics=skill.physics,
                                    joint_order=self.robot.joint_names)
        self._plant = plant
        self._loop = ServoLoop(plant, self.robot, model_rate=skill.model_rate)
        self.dt = plant.timestep
        self._loop.track_supports(sorted({decl.on for state in skill.states.values()
                                          for decl in state.supports.values() if decl.on is not None}))
        self._safety = SafetyMonitor(self.dt, safe_mode, saturation_time)
        #: Pause (and go step by step) when a breakpoint (a state's ``pause_when``) starts to hold:
        #: live runs; a headless run only notes the hits (:attr:`breakpoints`).
        self.pause_at_breakpoints = False
        self._limits = JointLimitLog(self.robot)
        self._blocked = BlockedTasks(self.robot, self.dt)
        self._loaded_types: set[str] = set()  # task types whose kernels are loaded
        warm_up_kernels(self.robot.robot)  # every kernel a tick can call (engine, task table, trajectories)
        load_tick_kernels()
        self._start(skill)

    # -- lifecycle ---------------------------------------------------------------------------
    def reset(self) -> None:
        """Back to the initial state with the robot at home (perturbed by the seed, if any, see
        :mod:`~wbosc.behaviors.runtime.initial_state`), out of safe mode; logs and tuned gains are
        cleared."""
        self._start(self.skill)

    def _start(self, skill: Skill) -> None:
        """``skill`` from its initial state, the robot at home (:meth:`reset`)."""
        contacts = skill.states[skill.initial_state].contacts
        self._plant.reset(initial_configuration(self.robot, self._plant.home_configuration(), contacts, self.seed))
        self._loop.sense()
        self._safety.reset()
        self._limits.clear()
        self._blocked.clear()
        self.last_torques: np.ndarray | None = None  # what the last tick sent (safe mode included)
        self.paused = False
        self.last_command: TorqueCommand | None = None
        self.condition_numbers: dict[str, float] = {}  # κ per task (Eq 45) of the last tick
        self.fallen = False  # as sensed at the end of the last tick
        self._runtime = SkillRuntime.start(skill, self._loop, self._loaded_types)

    def reload(self, skill: Skill) -> str:
        """Swap in an edited skill between ticks; returns what happened.

        The robot and scene must be unchanged (they define the simulation); the current state is
        kept when the new skill still has it, otherwise the initial state is entered. The new
        version is built beside the running one (:meth:`SkillRuntime.reloaded`) and swapped in
        with one assignment: should building it raise, the previous version runs on untouched.
        """
        if (skill.robot, skill.scene_objects(), skill.physics, skill.model_rate) != (
                self.skill.robot, self.skill.scene_objects(), self.skill.physics, self.skill.model_rate):
            raise ValueError("robot, scene, physics or model_rate changed: restart the run to apply")
        self._runtime = self._runtime.reloaded(skill)
        return f"reloaded; continuing in '{self.current_state}'"

    # -- the tick ----------------------------------------------------------------------------
    def tick(self) -> TorqueCommand | None:
        """One servo tick; returns the command sent (None while paused or in safe mode, see
        :mod:`wbosc.behaviors.runtime.safety`)."""
        if self.paused:
            return None
        if self._safety.tripped:
            self.last_torques = self._loop.tick_safe(self._safety.mode)
            return None
        runtime = self._runtime
        machine, state = runtime.machine, runtime.active
        runtime.drives.apply(self._plant, self.time)
        state.drive_goals(machine.time_in_state)
        sensed_at = self.time
        command = self._loop.tick(state.primitive)
        self.last_command = command
        self._limits.check(sensed_at, machine.current)  # type: ignore[arg-type]  # a state is active
        self._blocked.check(sensed_at, machine.current, state.primitive,  # type: ignore[arg-type]  # a state is active
                            self._limits.at_limit_mask() | command.saturated)
        self.last_torques = command.torques
        self.condition_numbers = state.primitive.condition_numbers(command)
        self.fallen = self._plant.fallen()
        machine.advance(self.dt)
        self._check_transitions()
        self._safety.check(self.time, all_finite(self.robot.q, self.robot.v), self.fallen, any_set(command.saturated),
                           command, self.robot.joint_names)
        return command

    def _check_transitions(self) -> None:
        runtime = self._runtime
        machine, state = runtime.machine, runtime.active
        context = state.context
        context.time_in_state = machine.time_in_state
        context.condition_numbers = self.condition_numbers
        context.blocked = self._blocked.current
        if state.needs_contact_forces:  # a simulated force sensor read: only when a condition uses it
            context.contact_forces = self.measured_contact_forces()
        context.fallen = self.fallen
        if machine.breakpoints_hit(context, self.time) and self.pause_at_breakpoints:
            self.paused = True  # in the tick the breakpoint starts to hold, before any transition
            machine.step_by_step = True
            return
        entry = machine.next_state(context, lambda: self._limits.note_since(machine.log[-1].time,
                                                                            machine.current))  # type: ignore[arg-type]  # a state is active
        if entry is not None:
            runtime.enter(entry)

    # -- what the run is doing: the read side is RunView's ------------------------------------
    def fail(self, reason: str) -> None:
        """Mark the run failed for ``reason`` (a caller cutting it short says why: :attr:`failed`)."""
        self._runtime.machine.failed = reason

    def report_internal_error(self, detail: str) -> Trip:
        """An exception escaped a tick (a bug): the run goes to safe mode (a live engine stays up
        to report it and to be reset)."""
        return self._safety.internal_error(self.time, detail)

    def snapshot(self) -> dict:
        """JSON-able picture of the run for telemetry and GUIs (:func:`telemetry.snapshot`)."""
        return snapshot(self)

    def internal_force_telemetry(self) -> dict:
        """The internal-force coordinates, gains and feasibility of the last tick."""
        return internal_force_telemetry(self._runtime.control, self.last_command)

    def set_internal_force_reference(self, reference: InternalForceReference) -> None:
        """Replace the active state's internal-force references (Eq 51-57) until the state changes
        (experiments); the state's own tension ramps and sinusoids go on writing their pairs."""
        self._runtime.active.primitive.internal = reference

    # -- operator API ------------------------------------------------------------------------
    def force_transition(self, to: str) -> None:
        self._runtime.enter(self._runtime.machine.forced(to))

    def confirm(self) -> None:
        """Take the transition waiting for confirmation (step-by-step mode)."""
        self._runtime.enter(self._runtime.machine.confirmed())

    def pause(self) -> None:
        self.paused = True

    def step(self) -> TorqueCommand | None:
        """While paused: run exactly one tick and stay paused (the operator steps tick by tick)."""
        if not self.paused:
            raise ValueError("step runs one tick of a paused run: pause first")
        self.paused = False
        try:
            return self.tick()
        finally:
            self.paused = True

    def resume(self) -> None:
        self.paused = False

    def set_step_by_step(self, on: bool) -> None:
        """Wait for the operator on ``confirm`` transitions, or not (which takes one waiting)."""
        entry: Entry | None = self._runtime.machine.set_step_by_step(on)
        if entry is not None:
            self._runtime.enter(entry)

    def post_event(self, name: str) -> None:
        """An operator or teleop event; visible to ``event`` conditions until the state changes.
        A state visit holds at most :data:`MAX_PENDING_EVENTS` distinct names: one more is refused
        (ValueError), so a flood of unique names cannot grow the engine."""
        events, name = self._runtime.active.context.events, str(name)
        if name not in events and len(events) >= MAX_PENDING_EVENTS:
            raise ValueError(f"'name': state '{self.current_state}' already holds {MAX_PENDING_EVENTS} distinct "
                             "events, the most it keeps (they clear when the state changes)")
        events.add(name)

    def set_gains(self, task: str, **gains: object) -> None:
        """Change some of a task's gains from the next tick on; remembered for this state
        (:meth:`SkillRuntime.set_gains`: what is refused)."""
        self._runtime.set_gains(task, gains)

    def _refuse_in_safe_mode(self, what: str) -> None:
        """In safe mode no behavior runs: a goal, tension or teleop step would be acknowledged and
        never pursued, so it is refused with the reason (ValueError)."""
        trip = self._safety.trip
        if trip is not None:
            raise ValueError(f"{what} refused: the run is in {trip.describe()}; nothing moves until a reset")

    def set_task_goal(self, task: str, value: object) -> None:
        """Fix a task's goal, given as numbers (:meth:`ActiveState.set_task_goal`); refused in safe mode."""
        self._refuse_in_safe_mode(f"goal of '{task}'")
        self._runtime.active.set_task_goal(task, value, self._loop, self.time_in_state)

    def set_tension(self, pair: str, value: float) -> None:
        """Set the internal tension between two contacts of the state from the next tick on
        (:meth:`ActiveState.set_tension`); refused in safe mode."""
        self._refuse_in_safe_mode(f"tension of '{pair}'")
        self._runtime.active.set_tension(pair, value)

    def teleop_move(self, target: str, delta_xyz: object, delta_yaw: float = 0.0) -> None:
        """Move a teleoperable (mocap) scene object by a step in x, y, z and yaw: at once, or, for an
        object contacts rest on, smoothly (a hand on a table stays on it). Steps between two ticks
        add up (:meth:`SceneDrives.move`). Refused in safe mode (the behavior that follows the
        object does not run)."""
        self._refuse_in_safe_mode(f"teleop of '{target}'")
        self._runtime.drives.move(target, delta_xyz, delta_yaw, self.time, self.robot)

    def set_internal_force_gains(self, kp: float | None = None, ki: float | None = None,
                                 limit: float | None = None) -> InternalForceGains:
        """Change the internal-force feedback gains from the next tick on; remembered for this
        state. Returns the gains in force."""
        return self._runtime.set_internal_force_gains(kp, ki, limit)
