"""A skill's state machine on its own: the active state, its transitions, the operator's hold on
them and the transition log. It knows nothing of the robot (mc_rtc's FSM: states and transitions
decide, the controller runs).

The machine decides, it runs nothing. After each tick it is handed what the conditions read (a
:class:`~wbosc.behaviors.runtime.conditions.ConditionContext`) and answers which state to enter
next, if any (an :class:`Entry`): the first transition of the state whose condition holds, else
the state's timeout fallback. A transition marked ``confirm`` waits as :attr:`StateMachine.pending`
while step-by-step is on, until the operator confirms it. A timeout without a fallback marks the
run :attr:`~StateMachine.failed`; entering a terminal state marks it
:attr:`~StateMachine.completed`. Whoever runs the states enters the answer and tells the machine
(:meth:`StateMachine.entered`), so the log holds what really ran.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from wbosc.behaviors.format.skill import Skill, StateSpec
from wbosc.behaviors.runtime.conditions import ConditionContext, describe, holds, track_durations
from wbosc.behaviors.runtime.transition_log import TransitionLog, TransitionRecord


@dataclass(frozen=True)
class BreakpointHit:
    """A state's ``pause_when`` condition started to hold (the tick's time, after it ran)."""

    time: float
    state: str
    condition: str  # as :func:`~wbosc.behaviors.runtime.conditions.describe` words it

    def as_dict(self) -> dict[str, object]:
        return {"time": round(self.time, 6), "state": self.state, "condition": self.condition}


@dataclass(frozen=True)
class Entry:
    """A state to enter, and the cause the log gives for it."""

    to: str
    cause: str


class StateMachine:
    """The states of ``skill`` and the run through them (see the module docstring)."""

    def __init__(self, skill: Skill) -> None:
        self.skill = skill
        self.current: str | None = None  # None until the first entry (the start record has no 'from')
        self.time_in_state = 0.0
        self.step_by_step = False
        self.pending: str | None = None  # the target of a transition waiting for confirmation
        self._pending_cause = ""
        self.log = TransitionLog()  # bounded: the start and the newest entries (transition_log)
        self.completed = False
        self.failed: str | None = None
        self.breakpoints: list[BreakpointHit] = []  # every breakpoint that started to hold
        self._breakpoints_holding: set[int] = set()  # indices of the state's pause_when that hold

    @property
    def state(self) -> StateSpec:
        """The active state's specification."""
        return self.skill.states[self.current]  # type: ignore[index]  # read once a state was entered

    def continued(self, skill: Skill) -> StateMachine:
        """A machine for an edited ``skill`` that goes on from this one (a reload): the same
        active state, clock, flags and log (a copy: this machine is left as it is)."""
        machine = StateMachine(skill)
        machine.current, machine.time_in_state = self.current, self.time_in_state
        machine.step_by_step, machine.pending, machine._pending_cause = (self.step_by_step, self.pending,
                                                                         self._pending_cause)
        machine.log = self.log.copy()
        machine.completed, machine.failed = self.completed, self.failed
        machine.breakpoints = list(self.breakpoints)
        return machine

    def entered(self, time: float, name: str, cause: str) -> None:
        """State ``name`` was entered at ``time``: logged, its clock restarted, nothing pending."""
        self.log.append(TransitionRecord(time, self.current, name, cause))
        self.current = name
        self.time_in_state = 0.0
        self.pending = None
        self._breakpoints_holding = set()  # entering a state re-arms its breakpoints
        if name in self.skill.terminal:
            self.completed = True

    def advance(self, dt: float) -> None:
        """The active state ran one more tick."""
        self.time_in_state += dt

    def breakpoints_hit(self, context: ConditionContext, time: float) -> list[BreakpointHit]:
        """The active state's ``pause_when`` conditions that start to hold in the tick ``context``
        describes (noted in :attr:`breakpoints`). One that keeps holding is not hit again until it
        has stopped holding once."""
        hits = []
        for index, condition in enumerate(self.state.pause_when):
            track_durations(condition, context)
            if not holds(condition, context):
                self._breakpoints_holding.discard(index)
            elif index not in self._breakpoints_holding:
                self._breakpoints_holding.add(index)
                hits.append(BreakpointHit(time, self.state.name, describe(condition)))
        self.breakpoints += hits
        return hits

    def next_state(self, context: ConditionContext, timeout_note: Callable[[], str]) -> Entry | None:
        """Which state to enter after the tick ``context`` describes, if any. ``timeout_note`` gives
        what a timeout's cause adds (e.g. the joint limits hit during the state)."""
        state = self.state
        for transition in state.transitions:
            track_durations(transition.when, context)
        if self.pending is not None:
            return None
        for transition in state.transitions:
            if holds(transition.when, context):
                cause = describe(transition.when)
                if transition.confirm and self.step_by_step:
                    self.pending, self._pending_cause = transition.to, cause
                    return None
                return Entry(transition.to, cause)
        if state.timeout is not None and self.time_in_state >= state.timeout:
            if state.on_timeout:
                return Entry(state.on_timeout, f"timeout after {state.timeout:g} s{timeout_note()}")
            if self.failed is None:
                self.failed = f"state '{state.name}' timed out after {state.timeout:g} s{timeout_note()}"
        return None

    # -- the operator ------------------------------------------------------------------------
    def forced(self, to: str) -> Entry:
        """The operator's jump to state ``to`` (any runnable state)."""
        if to not in self.skill.states or self.skill.states[to].abstract:
            raise ValueError(f"unknown state '{to}'; states: {', '.join(self.skill.runnable_states())}")
        return Entry(to, "forced by operator")

    def confirmed(self) -> Entry:
        """The transition waiting for confirmation (step-by-step mode)."""
        if self.pending is None:
            raise ValueError("no transition is waiting for confirmation")
        return Entry(self.pending, f"{self._pending_cause} (confirmed)")

    def set_step_by_step(self, on: bool) -> Entry | None:
        """Wait for confirmation of ``confirm`` transitions from now on, or not; turning it off
        takes the transition that was waiting (returned)."""
        self.step_by_step = bool(on)
        return self.confirmed() if not on and self.pending is not None else None
