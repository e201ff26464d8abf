"""Running one state of a skill: its live tasks, their goals, its tension references and the action
primitive built from them (seed Fig. 11: a state is an action primitive).

Tasks are live objects kept by name across states: a task the next state also has (same type and
configuration) keeps its goal, gains and filters (no posture reset, no gap), a new one is built
from its spec. :meth:`ActiveState.enter` builds the state a transition enters from the one it
leaves; per tick, :meth:`ActiveState.drive_goals` samples the moving goals and tensions. The
operator's edits of the state (a goal, a tension) go through here too, checked before anything
changes. Gains the operator tuned are remembered per (state, task) in :class:`GainOverrides`.
"""

from __future__ import annotations

import copy
from collections.abc import Callable
from dataclasses import dataclass, field, fields, is_dataclass
from typing import Any, cast

import numpy as np

from wbosc.behaviors.format.skill import ContactForce, Skill, StateSpec, TaskSpec, walk_conditions
from wbosc.behaviors.runtime.conditions import ConditionContext
from wbosc.behaviors.runtime.goals import GoalTrack, goal_track, value_track
from wbosc.controller.internal_forces import InternalForceReference
from wbosc.controller.robot_description import ContactSurface
from wbosc.primitives.action_primitive import ActionPrimitive, ContactSupportSpec
from wbosc.primitives.goal_limits import LIVE_COM_MARGIN, check_goal, ramp_duration
from wbosc.primitives.internal_force_control import InternalForceControl, InternalForceGains
from wbosc.primitives.registry import TASK_TYPES
from wbosc.primitives.servo import ServoLoop
from wbosc.primitives.task import Task
from wbosc.primitives.tasks.posture_task import PostureTask

#: How a state takes over a task it keeps from the state before: as it is (a transition) or as a
#: copy (a reload, which must leave the running state untouched until it is swapped in).
Reuse = Callable[[Task], Task]


def same_object(task: Task) -> Task:
    """:data:`Reuse` of a transition: the kept task goes on as the same object."""
    return task


def copied(task: Task) -> Task:
    """:data:`Reuse` of a reload: the kept task goes on as a copy (goal, gains, filters and all)."""
    return copy.deepcopy(task)


def spec_gains(spec: TaskSpec, names: tuple[str, ...]) -> dict[str, Any]:
    """The gains ``names`` (a policy's ``GAINS``) as a state's task spec sets them: ``kp`` and
    ``kd`` from the spec, the type-specific ones (a force task's ``ki``, ``kv``) from its
    configuration or, when the file leaves them out, the type's schema default."""
    common = {"kp": spec.kp, "kd": spec.kd}
    defaults = TASK_TYPES[spec.type].CONFIG_SCHEMA["properties"]
    return {name: common[name] if name in common else spec.config.get(name, defaults.get(name, {}).get("default", 0.0))
            for name in names}


def goal_key(goal: object) -> object:
    """A goal spec without its source spans: equal keys mean the same goal."""
    if is_dataclass(goal) and not isinstance(goal, type):
        return (type(goal).__name__,) + tuple(goal_key(getattr(goal, f.name)) for f in fields(goal) if f.name != "span")
    if isinstance(goal, dict):
        return tuple(sorted((k, goal_key(v)) for k, v in goal.items()))
    if isinstance(goal, (list, tuple)):
        return tuple(goal_key(v) for v in goal)
    return goal


def state_task_specs(state: StateSpec) -> list[TaskSpec]:
    """A state's tasks in priority order, its residual posture last."""
    return list(state.tasks) + ([state.posture] if state.posture is not None else [])


def warm_up_task_types(skill: Skill, loop: ServoLoop, loaded: set[str]) -> None:
    """Compile or load now every kernel a task type of the skill's states evaluates with: one
    throwaway task per type not in ``loaded`` (sensed, held and evaluated once where the robot
    is), instead of at the first tick of the first state that uses one (measured with numba's
    cache: reach.yaml's hand ramp took 11 ms, carry.yaml's first object task 9 ms). ``loaded``
    gains the types done. (Entering a state evaluates its tasks: :meth:`ActiveState.enter` adds
    the types it loaded so, those that do not sense the world.)"""
    robot = loop.robot
    specs = {spec.type: spec for state in skill.states.values() if not state.abstract
             for spec in state_task_specs(state) if spec.type not in loaded}
    for kind, spec in specs.items():
        task = TASK_TYPES[kind].from_config(spec.name, spec.full_config(), robot)
        if task.SENSES_WORLD:
            task.sense(loop, robot)
        task.hold(robot)
        task.evaluate(robot)
        loaded.add(kind)


@dataclass
class GainOverrides:
    """Gains the operator changed: per (state, task) the task's gains, per state the internal-force
    feedback gains. A state entered again gets them back; "save gains" writes them into the file."""

    tasks: dict[tuple[str, str], dict[str, np.ndarray]] = field(default_factory=dict)
    internal: dict[str, InternalForceGains] = field(default_factory=dict)
    #: The gain names the operator set, per (state, task): what "save gains" may write.
    changed: dict[tuple[str, str], frozenset[str]] = field(default_factory=dict)

    def copy(self) -> GainOverrides:
        return GainOverrides(dict(self.tasks), dict(self.internal), dict(self.changed))


class ActiveState:
    """The state being run (built by :meth:`enter`): its spec, live tasks by name with the specs
    they serve, the goal and tension tracks that move during the state, the action primitive and
    the conditions' context of this visit (its events, settle times and durations)."""

    def __init__(self, spec: StateSpec, tasks: dict[str, Task], specs: dict[str, TaskSpec], kept: frozenset[str],
                 primitive: ActionPrimitive, context: ConditionContext) -> None:
        self.spec = spec
        self.tasks = tasks
        self.specs = specs
        self.kept = kept  # the tasks taken over from the state before
        self.primitive = primitive
        self.context = context
        self.tracks: dict[str, GoalTrack] = {}  # moving goals, by task
        self.tension_tracks: dict[str, GoalTrack] = {}  # moving tensions, by pair
        self.needs_contact_forces = any(
            isinstance(condition, ContactForce)
            for when in (*(transition.when for transition in spec.transitions), *spec.pause_when)
            for condition in walk_conditions(when))

    @classmethod
    def enter(cls, skill: Skill, name: str, previous: ActiveState | None, elapsed: float, loop: ServoLoop,
              overrides: GainOverrides, control: InternalForceControl, reuse: Reuse = same_object) -> ActiveState:
        """State ``name`` of ``skill`` entered from ``previous`` (None at the start), which ran
        ``elapsed`` seconds. Kept tasks are taken over through ``reuse``; ``control`` (the
        internal-force feedback) gets the state's gains or the operator's for it, and starts
        blending when the state adds contacts."""
        state = skill.states[name]
        robot = loop.robot
        before_tasks = previous.tasks if previous is not None else {}
        before_specs = previous.specs if previous is not None else {}
        previous_goals = {task: track.sample(elapsed) for task, track in previous.tracks.items()} if previous else {}
        specs = state_task_specs(state)
        tasks: dict[str, Task] = {}
        kept: set[str] = set()
        for spec in specs:
            old = before_specs.get(spec.name)
            tuned = overrides.tasks.get((name, spec.name))
            if spec.name in before_tasks and old is not None and old.type == spec.type and old.config == spec.config:
                live = reuse(before_tasks[spec.name])
                kept.add(spec.name)
                live.policy.set_gains(**(tuned or spec_gains(spec, live.policy.GAINS)))
                live.policy.max_velocity = spec.max_velocity
            else:  # built with the spec's gains
                live = TASK_TYPES[spec.type].from_config(spec.name, spec.full_config(), robot)
                if tuned is not None:
                    live.policy.set_gains(**tuned)
            tasks[spec.name] = live
        for live in tasks.values():
            live.new_command()
        internal = state.internal_forces
        previous_tensions = previous.primitive.internal.tensions if previous is not None else {}
        tension_tracks = {pair: value_track(value, previous_tensions.get(pair, 0.0))
                          for pair, value in internal.tensions.items()}
        gains = overrides.internal.get(name) or InternalForceGains(internal.kp, internal.ki, internal.limit)
        control.set_gains(gains.kp, gains.ki, gains.limit)
        # the contacts the robot had come from the running primitive: after a reload the previous
        # state may no longer be in the skill
        if previous is not None and set(state.contacts) - set(previous.primitive.contacts):
            control.start_blend(internal.blend)  # new contacts: start from the internal forces sensed now
        posture = tasks[state.posture.name] if state.posture is not None else None
        objects = {entry.name: entry.object for entry in skill.scene}
        primitive = ActionPrimitive(
            name,
            list(state.contacts),
            [[tasks[spec.name] for spec in level] for level in state.levels],
            posture if isinstance(posture, PostureTask) else None,
            InternalForceReference(
                {pair: float(track.sample(0.0)[0][0]) for pair, track in tension_tracks.items()},
                dict(internal.normal_moments),
                dict(internal.cop),
                internal.auto_all,
                frozenset(internal.auto_pairs),
            ),
            {contact: ContactSupportSpec(objects[decl.on] if decl.on is not None else None,
                                         np.array(decl.normal) if decl.normal is not None else None)
             for contact, decl in state.supports.items()},
            control,
            sense_contacts=True,
            guarded=skill.guard,
        )
        context = ConditionContext(0.0, primitive, {}, {}, set(), False)
        entered = cls(state, tasks, {spec.name: spec for spec in specs}, frozenset(kept), primitive, context)
        entered.tension_tracks = tension_tracks
        loop.sense()  # the model at the entry state: goals read frames, errors refreshed
        for spec in specs:
            live = tasks[spec.name]
            track = goal_track(spec.goal, live, robot, loop.plant, spec.name in kept,
                               previous_goals.get(spec.name) if spec.name in kept else None)
            if track is not None:
                live.set_goal_vector(*track.sample(0.0))
                if track.moving:
                    entered.tracks[spec.name] = track
                context.goals_settle_at[spec.name] = track.settles_at
            elif spec.name not in kept:
                live.hold(robot)
            else:  # kept without a new goal: hold the last goal still (no feedforward left over)
                live.set_feedforward()
            live.evaluate(robot)  # error and speed against the new goal
        return entered

    def continue_goals(self, before: ActiveState, elapsed: float, loop: ServoLoop) -> None:
        """After a reload within this state (``before`` the state as it ran, ``elapsed`` seconds
        into it): goals go on without a jump. A task kept with an unchanged goal spec keeps its
        goal and track (same time base); a changed goal starts now (its track's time is shifted
        to the reload instant)."""
        robot = loop.robot
        settles = self.context.goals_settle_at
        before_settle = before.context.goals_settle_at
        for name, task in self.tasks.items():
            if not task.HAS_GOAL:  # a constraint (joint limits, an obstacle): no goal to go on with
                task.evaluate(robot)
                continue
            old = before.specs.get(name)
            if name in self.kept and old is not None and goal_key(old.goal) == goal_key(self.specs[name].goal):
                if name in before.tracks:
                    self.tracks[name] = before.tracks[name]
                    task.set_goal_vector(*before.tracks[name].sample(elapsed))
                else:
                    self.tracks.pop(name, None)
                    task.set_goal_vector(before.tasks[name].goal_vector())
                if name in before_settle:
                    settles[name] = before_settle[name]
                else:
                    settles.pop(name, None)
            elif name in self.tracks:
                track = self.tracks[name]
                self.tracks[name] = GoalTrack(lambda t, s=track.sample: s(t - elapsed), True,  # type: ignore[misc]  # defaults bind now; called as f(t)
                                              track.settles_at + elapsed)
                settles[name] = track.settles_at + elapsed
            elif name in settles:
                settles[name] += elapsed
            task.evaluate(robot)

    # -- per tick ----------------------------------------------------------------------------
    def drive_goals(self, time_in_state: float) -> None:
        """The moving goals and tensions (ramps, sinusoids, objects) at ``time_in_state``."""
        for name, track in self.tracks.items():
            if track.moving:
                self.tasks[name].set_goal_vector(*track.sample(time_in_state))
        for pair, track in self.tension_tracks.items():
            if track.moving:  # e.g. a sinusoidal tension (seed Fig. 12)
                self.primitive.internal.tensions[pair] = float(track.sample(time_in_state)[0][0])

    # -- the operator's edits ----------------------------------------------------------------
    def task(self, name: str) -> Task:
        try:
            return self.tasks[name]
        except KeyError:
            raise ValueError(f"state '{self.spec.name}' has no task '{name}'") from None

    def contacts(self, loop: ServoLoop) -> list[ContactSurface]:
        """The robot's contact surfaces active in this state."""
        return [loop.robot.robot.contacts[name] for name in self.primitive.contacts]

    def set_task_goal(self, name: str, value: object, loop: ServoLoop, time_in_state: float) -> None:
        """Fix a task's goal, given as numbers (its goal vector, see primitives.task; a task may
        accept a shorter form, e.g. a pose a position alone). Checked before anything changes,
        against the task and the robot too (:mod:`wbosc.primitives.goal_limits`). A motion task
        gets there by a ramp (from where its goal is now, at the speed it moves) limited in speed
        and acceleration (:func:`~wbosc.primitives.goal_limits.ramp_duration`), never a step."""
        live = self.task(name)
        if not live.HAS_GOAL:
            raise ValueError(f"task '{name}' is a constraint: it has no goal to set")
        vector = np.asarray(value, dtype=float).reshape(-1)
        if not np.all(np.isfinite(vector)):
            raise ValueError(f"goal of '{name}' must be finite")
        vector = live.goal_from_value(vector, loop.robot)
        if vector.shape != (live.goal_size,):
            raise ValueError(f"goal of '{name}' takes {live.goal_size} values, got {np.size(cast(Any, value))}")
        point = vector[:3] if live.point_goal() is not None else None
        check_goal(live, point, vector, loop.robot, self.contacts(loop), com_margin=LIVE_COM_MARGIN)
        track = self.tracks.pop(name, None)
        if "kd" in live.policy.GAINS:  # a motion task: a ramp from the goal's present sample
            start, velocity, acceleration = (track.sample(time_in_state) if track is not None else
                                             (live.goal_vector(), None, None))
            duration = ramp_duration(live, start, vector)
            ramp = live.goal_ramp(start, vector, duration, velocity, acceleration)
            self.tracks[name] = GoalTrack(lambda t, r=ramp, t0=time_in_state: r.sample(t - t0), True,  # type: ignore[misc]  # defaults bind now; called as f(t)
                                          time_in_state + duration)
            self.context.goals_settle_at[name] = time_in_state + duration
            live.set_goal_vector(*ramp.sample(0.0))
        else:  # a force reference: set as given
            live.set_goal_vector(vector)
        for other in self.tasks.values():
            other.new_command()

    def set_tension(self, pair: str, value: float) -> None:
        """Set the internal tension between two contacts of the state (``"a-b"``, N, positive when
        squeezing them together, Eq 51); it replaces the state's reference for that pair (a ramp
        or sinusoid stops) until the state changes."""
        a, _, b = str(pair).partition("-")
        contacts = self.primitive.contacts
        if a not in contacts or b not in contacts or a == b:
            raise ValueError(f"'{pair}' is not a pair of the state's contacts ({', '.join(contacts)}); write it 'a-b'")
        value = float(value)
        if not np.isfinite(value):
            raise ValueError(f"tension of '{pair}' must be finite")
        tensions = self.primitive.internal.tensions
        for key in (f"{a}-{b}", f"{b}-{a}"):
            tensions.pop(key, None)
            self.tension_tracks.pop(key, None)
        tensions[f"{a}-{b}"] = value
