"""One version of a running skill: what a hot reload replaces, built beside the running one.

A :class:`SkillRuntime` is everything that follows from the skill file: the state machine, the
active state (tasks, goals, primitive), the scene drives, the internal-force feedback and the gains
the operator tuned. The runner holds one and swaps it for another in a single assignment:
:meth:`SkillRuntime.reloaded` builds the new version from copies of what it keeps (the machine's
log, the kept tasks, the feedback's integrators, the drives' offsets), so should building it raise,
the running version has not been touched and goes on as it was.
"""

from __future__ import annotations

import copy
from dataclasses import asdict
from typing import cast

import numpy as np

from wbosc.behaviors.format.skill import Skill
from wbosc.behaviors.runtime.feasibility import condition_limits
from wbosc.behaviors.runtime.scene_drives import SceneDrives
from wbosc.behaviors.runtime.state_machine import Entry, StateMachine
from wbosc.behaviors.runtime.state_runtime import (
    ActiveState,
    GainOverrides,
    Reuse,
    copied,
    same_object,
    warm_up_task_types,
)
from wbosc.primitives.internal_force_control import InternalForceControl, InternalForceGains
from wbosc.primitives.policies import gain_limits
from wbosc.primitives.servo import ServoLoop


class SkillRuntime:
    """A skill run on ``loop``: machine, active state, drives, internal-force feedback, tuned gains.

    Build one with :meth:`start` (the initial state) or :meth:`reloaded` (an edit, same state).
    ``loaded_types``: the task types whose kernels are loaded (:func:`warm_up_task_types`),
    shared by every version of one run.
    """

    def __init__(self, skill: Skill, loop: ServoLoop, machine: StateMachine, drives: SceneDrives,
                 control: InternalForceControl, overrides: GainOverrides, loaded_types: set[str]) -> None:
        self.skill = skill
        self.loop = loop
        self.machine = machine
        self.drives = drives
        self.control = control
        self.overrides = overrides
        self.loaded_types = loaded_types
        self.state: ActiveState | None = None
        #: κ above which the skill counts each task it names in an ``infeasible`` condition infeasible
        self.condition_limits = condition_limits(skill)

    @classmethod
    def start(cls, skill: Skill, loop: ServoLoop, loaded_types: set[str]) -> SkillRuntime:
        """``skill`` from its initial state, nothing tuned."""
        runtime = cls(skill, loop, StateMachine(skill), SceneDrives(skill),
                      InternalForceControl(period=loop.plant.timestep), GainOverrides(), loaded_types)
        runtime.enter(Entry(skill.initial_state, "start"))
        loaded_types.update(task.TYPE for task in runtime.active.tasks.values() if not task.SENSES_WORLD)
        warm_up_task_types(skill, loop, loaded_types)  # the types of the states entered later
        return runtime

    def reloaded(self, skill: Skill) -> SkillRuntime:
        """A new version running the edited ``skill`` from where this one is: the current state
        when the edit still has it (its goals go on without a jump), else the edit's initial state.
        This version is left untouched (everything kept is copied), so it runs on should this raise."""
        runtime = SkillRuntime(skill, self.loop, self.machine.continued(skill), SceneDrives(skill, self.drives),
                               copy.deepcopy(self.control), self.overrides.copy(), self.loaded_types)
        warm_up_task_types(skill, self.loop, self.loaded_types)  # the types the edit adds: now, not mid-run
        current = self.machine.current
        target = current if current in skill.states else skill.initial_state
        elapsed = self.machine.time_in_state
        runtime.enter(Entry(target, "skill reloaded"), previous=self.state, reuse=copied)
        if target == current:
            runtime.machine.time_in_state = elapsed
            runtime.active.continue_goals(self.active, elapsed, self.loop)
        return runtime

    @property
    def active(self) -> ActiveState:
        """The state being run."""
        assert self.state is not None
        return self.state

    def enter(self, entry: Entry, previous: ActiveState | None = None, reuse: Reuse = same_object) -> None:
        """Enter ``entry.to`` from ``previous`` (default: the state being run)."""
        machine = self.machine
        before = self.state if previous is None else previous
        name = entry.to
        self.drives.start(self.skill.states[name].start_motion, self.loop.time)
        state = ActiveState.enter(self.skill, name, before, machine.time_in_state, self.loop, self.overrides,
                                  self.control, reuse)
        machine.entered(self.loop.time, name, entry.cause)
        self.state = state

    # -- the operator ------------------------------------------------------------------------
    def set_gains(self, task: str, gains: dict[str, object]) -> None:
        """Change some of a task's gains (names from its policy's ``GAINS``: ``kp``/``kd`` for motion
        tasks, ``ki``/``kp``/``kv`` for a force task) from the next tick on; remembered for this
        state. A gain the task does not have is refused, and so are motion gains above what the
        servo period keeps stable (:func:`~wbosc.primitives.policies.gain_limits`); nothing changes."""
        live = self.active.task(task)
        names = live.policy.GAINS
        unknown = [name for name in gains if name not in names]
        if unknown:
            raise ValueError(f"task '{task}' has no gain {', '.join(map(repr, unknown))}; "
                             f"its gains: {', '.join(names)}")
        dt = self.loop.plant.timestep
        if "kd" in names:  # a motion policy (PD, repulsion): its loop runs at the servo period
            for name, limit in zip(("kp", "kd"), gain_limits(dt)):
                value = gains.get(name)
                if value is not None and float(np.max(np.asarray(value, dtype=float))) > limit:
                    raise ValueError(f"{name} {float(np.max(np.asarray(value, dtype=float))):g} of '{task}' is above "
                                     f"{limit:g}, the most a {1.0 / dt:.0f} Hz servo keeps stable")
        try:
            live.policy.set_gains(**{name: value for name, value in gains.items()  # type: ignore[arg-type]  # set_gains checks the operator's values
                                     if value is not None})
        except ValueError as exc:
            raise ValueError(f"gains of '{task}': {exc}") from None
        key = (cast(str, self.machine.current), task)  # a state is active (self.active above)
        self.overrides.tasks[key] = live.policy.gains()
        self.overrides.changed[key] = self.overrides.changed.get(key, frozenset()) | {
            name for name, value in gains.items() if value is not None}

    def set_internal_force_gains(self, kp: float | None, ki: float | None, limit: float | None) -> InternalForceGains:
        """Change the internal-force feedback gains from the next tick on (invalid values raise and
        change nothing); remembered for this state, as task gains are. Returns the gains in force."""
        self.control.set_gains(kp, ki, limit)
        self.overrides.internal[self.machine.current] = self.control.gains  # type: ignore[index]  # a state is active
        return self.control.gains

    def tuned_internal_force_gains(self) -> dict[str, dict[str, float]]:
        """Internal-force gains the operator changed, by state: what "save gains" writes back."""
        return {state: asdict(gains) for state, gains in self.overrides.internal.items()}
