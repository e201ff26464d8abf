"""The behavior runner: a skill's state machine executed on the engine, tick by tick.

Each state is an action primitive (seed Fig. 11). A tick samples the goals, computes the
torques, steps the physics, then evaluates the active state's transitions in order; the first
that holds switches state before the next tick, so control never skips a tick. Tasks are live
objects kept by name across states: a task that the next state also has (same type and
configuration) keeps its goal, gains and filters — no posture reset, no gap. Every transition is
logged with its time and cause.

Operator API (single-threaded: a GUI or network service must call it from the servo thread,
between ticks): ``force_transition``, ``confirm``, ``pause``/``resume``, ``reset``,
``set_step_by_step``, ``post_event``, ``set_gains``, ``set_task_goal``, ``set_tension``, ``teleop_move``,
``reload``.
Pausing freezes the simulation (no physics, no control); the robot is held exactly where it is.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, fields, is_dataclass

import numpy as np
import pinocchio as pin

from wbosc.behaviors.format.skill import ContactForce, Skill, StateSpec, TaskSpec, walk_conditions
from wbosc.behaviors.runtime.conditions import ConditionContext, describe, holds, track_durations
from wbosc.behaviors.runtime.goals import GoalTrack, goal_track, value_track
from wbosc.behaviors.runtime.initial_state import initial_configuration
from wbosc.behaviors.runtime.rollback import restore, snapshot
from wbosc.behaviors.runtime.safety import SATURATION_TIME, SafetyMonitor
from wbosc.controller.engine import TorqueCommand
from wbosc.controller.internal_forces import InternalForceReference
from wbosc.controller.plant import Plant, simulated_plant
from wbosc.controller.robot_description import ContactSurface, load_robot
from wbosc.controller.rotations import rpy_to_quat_wxyz
from wbosc.primitives.action_primitive import ActionPrimitive, ContactSupportSpec
from wbosc.primitives.goal_limits import check_goal, check_point
from wbosc.primitives.internal_force_control import InternalForceControl, InternalForceGains
from wbosc.primitives.kernel_warm_up import warm_up_kernels
from wbosc.primitives.policies import gain_limits
from wbosc.primitives.registry import TASK_TYPES
from wbosc.primitives.servo import ServoLoop
from wbosc.primitives.task import Task
from wbosc.primitives.tasks.posture_task import PostureTask
from wbosc.primitives.trajectories import Ramp

#: Condition number (Eq 45) above which a task is shown as infeasible.
INFEASIBLE_CONDITION = 1e3
#: Seconds over which a teleop step moves an object that contacts rest on (a table): smoothly, so
#: what rests on it can follow. Other objects jump.
TELEOP_STEP_DURATION = 0.3
#: A joint within this angle of a position limit, or beyond it, has hit the limit (rad).
JOINT_LIMIT_TOLERANCE = 1e-3


class ObjectDrive:
    """Where a driven (mocap) scene object is: its scripted motion (started at ``start``, None while
    it waits for a state's ``start_motion``) plus a teleop offset (x, y, z, yaw) that reaches each
    new operator step over ``glide`` seconds, with pose and velocity continuous (0: at once)."""

    def __init__(self, position: np.ndarray, quat: np.ndarray, motion: GoalTrack | None, start: float | None,
                 glide: float) -> None:
        self.position, self.quat = np.asarray(position, dtype=float), np.asarray(quat, dtype=float)
        self.motion, self.start, self.glide = motion, start, glide
        self._offset = Ramp(np.zeros(4), np.zeros(4), 0.0)
        self._offset_since = 0.0

    def nudge(self, now: float, delta: np.ndarray) -> None:
        """Add an operator step (dx, dy, dz, dyaw), reached over ``glide`` seconds."""
        p, v, a = self._offset.sample(now - self._offset_since)
        self._offset = Ramp(p, self._offset.end + delta, self.glide, v, a)
        self._offset_since = now

    def sample(self, now: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Position, wxyz quaternion, linear and angular velocity (world) at ``now``."""
        position, velocity = self.position, np.zeros(3)
        if self.motion is not None:
            p, v, _ = self.motion.sample(0.0 if self.start is None else max(now - self.start, 0.0))
            position, velocity = p, (np.zeros(3) if self.start is None else v)
        offset, rate, _ = self._offset.sample(now - self._offset_since)
        quat = self.quat
        if offset[3] != 0.0:
            half = 0.5 * offset[3]
            yaw = pin.Quaternion(np.cos(half), 0.0, 0.0, np.sin(half)) * pin.Quaternion(*self.quat)
            quat = np.array([yaw.w, yaw.x, yaw.y, yaw.z])
        return position + offset[:3], quat, velocity + rate[:3], np.array([0.0, 0.0, rate[3]])

    def destination(self, now: float, delta: np.ndarray) -> np.ndarray:
        """Where the object ends up once its teleop steps and one more step ``delta`` (x, y, z) are
        reached (its scripted motion as at ``now``)."""
        offset = self._offset.sample(now - self._offset_since)[0]
        return self.sample(now)[0] + self._offset.end[:3] - offset[:3] + delta


@dataclass(frozen=True)
class JointLimitHit:
    """A joint reached a position limit (as sensed on the plant) during a state."""

    time: float
    state: str
    joint: str
    side: str  # "lower" or "upper"

    def __str__(self) -> str:
        return f"{self.joint} ({self.side}) at {self.time:.3f} s"


@dataclass(frozen=True)
class TransitionRecord:
    time: float
    from_state: str | None
    to_state: str
    cause: str


def _same_task(task: Task, spec: TaskSpec, previous: dict[str, TaskSpec]) -> bool:
    """A live task can serve ``spec`` when type and type-specific configuration are unchanged."""
    old = previous.get(spec.name)
    return old is not None and old.type == spec.type and old.config == spec.config


def spec_gains(spec: TaskSpec, names: tuple[str, ...]) -> dict[str, object]:
    """The gains ``names`` (a policy's ``GAINS``) as a state's task spec sets them: ``kp`` and
    ``kd`` from the spec, the type-specific ones (a force task's ``ki``, ``kv``) from its
    configuration or, when the file leaves them out, the type's schema default."""
    common = {"kp": spec.kp, "kd": spec.kd}
    defaults = TASK_TYPES[spec.type].CONFIG_SCHEMA["properties"]
    return {name: common[name] if name in common else spec.config.get(name, defaults.get(name, {}).get("default", 0.0))
            for name in names}


def _goal_key(goal: object) -> object:
    """A goal spec without its source spans: equal keys mean the same goal."""
    if is_dataclass(goal) and not isinstance(goal, type):
        return (type(goal).__name__,) + tuple(_goal_key(getattr(goal, f.name)) for f in fields(goal) if f.name != "span")
    if isinstance(goal, dict):
        return tuple(sorted((k, _goal_key(v)) for k, v in goal.items()))
    if isinstance(goal, (list, tuple)):
        return tuple(_goal_key(v) for v in goal)
    return goal


class BehaviorRunner:
    """Runs a validated :class:`Skill` on a plant with the WBOSC engine.

    ``plant``: the robot and its world (:class:`~wbosc.controller.plant.Plant`), built by the
    caller for the skill's robot and scene; by default the simulated one
    (:func:`~wbosc.controller.plant.simulated_plant`). The runner reads the world only through it.
    ``seed``: start from a reproducibly perturbed posture (:mod:`~wbosc.behaviors.runtime.initial_state`);
    None (the default) starts exactly at home.
    """

    def __init__(self, skill: Skill, plant: Plant | None = None, seed: int | None = None, *,
                 safe_mode: str = "damping", saturation_time: float = SATURATION_TIME) -> None:
        self.skill = skill
        self.seed = seed
        if plant is None:
            plant = simulated_plant(load_robot(skill.robot), skill.scene_objects(), physics=skill.physics)
        self.plant = plant
        self.loop = ServoLoop(self.plant, model_rate=skill.model_rate)
        self.robot = self.loop.robot
        self.dt = self.plant.timestep
        self._teleop = {entry.name for entry in skill.scene if entry.teleop}
        self.loop.track_supports(sorted({decl.on for state in skill.states.values()
                                         for decl in state.supports.values() if decl.on is not None}))
        self.safety = SafetyMonitor(self.dt, safe_mode, saturation_time)
        # where a joint counts as at its limit (computed once: the limits are the model's)
        self._near_upper = self.robot.upper_limits - JOINT_LIMIT_TOLERANCE
        self._near_lower = self.robot.lower_limits + JOINT_LIMIT_TOLERANCE
        self.reset()
        self._kernel_task_types: set[str] = set()  # task types whose kernels are loaded
        warm_up_kernels(self.robot.robot)  # the engine's, the task table's, the trajectories'
        self._load_kernels()

    def _load_kernels(self) -> None:
        """Compile or load now every kernel a task type of the skill's states evaluates with (one
        throwaway task per type not loaded yet: sensed, held and evaluated once at the start
        state), instead of at the first tick of the first state that uses one (measured with
        numba's cache: reach.yaml's hand ramp took 11 ms, carry.yaml's first object task 9 ms).
        The kernels every tick can call are loaded once, at construction (``warm_up_kernels``:
        with a cache holding only the start-up kernels a planner re-solve froze the simulation
        for 19 s)."""
        specs = {spec.type: spec for state in self.skill.states.values() if not state.abstract
                 for spec in (*state.tasks, *([state.posture] if state.posture is not None else []))
                 if spec.type not in self._kernel_task_types}
        for kind, spec in specs.items():
            task = TASK_TYPES[kind].from_config(spec.name, spec.full_config(), self.robot)
            if task.SENSES_WORLD:
                task.sense(self.loop, self.robot)
            task.hold(self.robot)
            task.evaluate(self.robot)
            self._kernel_task_types.add(kind)

    # -- lifecycle ---------------------------------------------------------------------------
    def reset(self) -> None:
        """Back to the initial state with the robot at home (perturbed by the seed, if any, see
        :mod:`~wbosc.behaviors.runtime.initial_state`), out of safe mode; logs are cleared."""
        contacts = self.skill.states[self.skill.initial_state].contacts
        self.plant.reset(initial_configuration(self.robot, self.plant.home_configuration(), contacts, self.seed))
        self.loop.sense()
        self.safety.reset()
        self.last_torques: np.ndarray | None = None  # what the last tick sent (safe mode included)
        self.paused = False
        self.step_by_step = False
        self.pending: str | None = None
        self._pending_cause = ""
        self.log: list[TransitionRecord] = []
        self.completed = False
        self.failed: str | None = None
        self.last_command: TorqueCommand | None = None
        self.condition_numbers: dict[str, float] = {}  # κ per task (Eq 45) of the last tick
        self.fallen = False  # as sensed at the end of the last tick
        self.limit_hits: list[JointLimitHit] = []  # every arrival of a joint at a position limit
        self._at_limit = np.zeros(self.robot.n_actuated, dtype=np.int8)  # -1 lower, +1 upper, 0 clear
        self._tasks: dict[str, Task] = {}
        self._specs: dict[str, TaskSpec] = {}
        self._gain_overrides: dict[tuple[str, str], dict[str, np.ndarray]] = {}
        self._internal_gain_overrides: dict[str, InternalForceGains] = {}
        self._tracks: dict[str, GoalTrack] = {}
        self._tension_tracks: dict[str, GoalTrack] = {}
        self._drives = self._object_drives(self.skill)
        self._internal_control = InternalForceControl(period=self.dt)
        self.time_in_state = 0.0
        self.current_state: str | None = None  # the start record has no 'from'
        self._enter(self.skill.initial_state, "start")

    @property
    def time(self) -> float:
        return self.plant.time

    @property
    def state(self) -> StateSpec:
        return self.skill.states[self.current_state]

    def teleop_targets(self) -> list[str]:
        return sorted(self._teleop)

    # -- the tick ----------------------------------------------------------------------------
    def tick(self) -> TorqueCommand | None:
        """One servo tick; returns the command sent (None while paused or in safe mode, see
        :mod:`wbosc.behaviors.runtime.safety`)."""
        if self.paused:
            return None
        if self.safety.tripped:
            self.last_torques = self.loop.tick_safe(self.safety.mode)
            return None
        for name, drive in self._drives.items():  # scripted / teleoperated objects, with their velocity
            position, quat, velocity, angular_velocity = drive.sample(self.time)
            self.plant.set_mocap_pose(name, position, quat, velocity, angular_velocity)
        t = self.time_in_state
        for name, track in self._tracks.items():
            if track.moving:
                self._tasks[name].set_goal_vector(*track.sample(t))
        for pair, track in self._tension_tracks.items():
            if track.moving:  # e.g. a sinusoidal tension (seed Fig. 12)
                self.primitive.internal.tensions[pair] = float(track.sample(t)[0][0])
        sensed_at = self.time
        command = self.loop.tick(self.primitive)
        self.last_command = command
        self._check_joint_limits(sensed_at)
        self.last_torques = command.torques
        self.condition_numbers = self.primitive.condition_numbers(command)
        self.fallen = self.plant.fallen()
        self.time_in_state += self.dt
        self._check_transitions()
        self.safety.check(self.time, self.robot.q, self.robot.v, self.fallen, command, self.robot.joint_names)
        return command

    def _check_joint_limits(self, sensed_at: float) -> None:
        """Record each joint that arrives at a position limit in the state just sensed."""
        q = self.robot.joint_positions
        side = (q >= self._near_upper).astype(np.int8) - (q <= self._near_lower)
        if side.any() or self._at_limit.any():
            for index in np.flatnonzero((side != 0) & (side != self._at_limit)):
                self.limit_hits.append(JointLimitHit(sensed_at, self.current_state, self.robot.joint_names[index],
                                                     "lower" if side[index] < 0 else "upper"))
            self._at_limit = side

    def joints_at_limit(self) -> list[tuple[str, str]]:
        """(joint, "lower"/"upper") of the joints at a position limit in the last sensed state."""
        return [(self.robot.joint_names[i], "lower" if self._at_limit[i] < 0 else "upper")
                for i in np.flatnonzero(self._at_limit)]

    def _limits_hit_in_state(self) -> str:
        """'; joint limits hit: ...' for the current state's visit, or ''."""
        entered = self.log[-1].time
        hits = [str(h) for h in self.limit_hits if h.time >= entered and h.state == self.current_state]
        return f"; joint limits hit in this state: {', '.join(hits)}" if hits else ""

    def _check_transitions(self) -> None:
        context = self._context()
        for transition in self.state.transitions:
            track_durations(transition.when, context)
        if self.pending is not None:
            return
        for transition in self.state.transitions:
            if holds(transition.when, context):
                cause = describe(transition.when)
                if transition.confirm and self.step_by_step:
                    self.pending, self._pending_cause = transition.to, cause
                else:
                    self._enter(transition.to, cause)
                return
        state = self.state
        if state.timeout is not None and self.time_in_state >= state.timeout:
            if state.on_timeout:
                self._enter(state.on_timeout, f"timeout after {state.timeout:g} s{self._limits_hit_in_state()}")
            elif self.failed is None:
                self.failed = f"state '{state.name}' timed out after {state.timeout:g} s{self._limits_hit_in_state()}"

    def _context(self) -> ConditionContext:
        context = self._condition_context
        context.time_in_state = self.time_in_state
        context.condition_numbers = self.condition_numbers
        if self._needs_contact_forces:  # a simulated force sensor read: only when a condition uses it
            context.contact_forces = self.measured_contact_forces()
        context.fallen = self.fallen
        return context

    def _object_drives(self, skill: Skill, previous: dict[str, ObjectDrive] | None = None) -> dict[str, ObjectDrive]:
        """How each driven object moves: its scripted motion (from its scene position; waiting for a
        state's ``start_motion`` if one names it) and teleop. ``previous`` (a reload) keeps the start
        times and teleop offsets of the objects that stay."""
        started_by_states = {name for state in skill.states.values() for name in state.start_motion}
        supports = {decl.on for state in skill.states.values() for decl in state.supports.values()}
        drives = {}
        for spec in skill.scene:
            if spec.object.mobility != "mocap" or (spec.motion is None and not spec.teleop):
                continue
            position = np.asarray(spec.object.position, dtype=float)
            motion = value_track(spec.motion, position) if spec.motion is not None else None
            start = None if spec.name in started_by_states else 0.0
            drive = ObjectDrive(position, rpy_to_quat_wxyz(spec.object.rpy), motion, start,
                                TELEOP_STEP_DURATION if spec.name in supports else 0.0)
            if previous is not None and spec.name in previous:
                drive.start = previous[spec.name].start if start is None else start
                drive._offset, drive._offset_since = previous[spec.name]._offset, previous[spec.name]._offset_since
            drives[spec.name] = drive
        return drives

    def measured_contact_forces(self) -> dict[str, float]:
        """Magnitude of the contact force the simulation applies on each contact body (N)."""
        contacts = self.robot.robot.contacts
        bodies = [c.body for c in contacts.values()]
        points = [self.robot.frame_placement(f"contact:{name}").translation for name in contacts]
        wrenches = self.plant.contact_wrenches(bodies, points)
        return {name: float(np.linalg.norm(w[:3])) for name, w in zip(contacts, wrenches)}

    # -- states ------------------------------------------------------------------------------
    def _enter(self, name: str, cause: str) -> None:
        state = self.skill.states[name]
        previous_state = self.current_state
        previous_specs = self._specs
        previous_goals = {task: track.sample(self.time_in_state) for task, track in self._tracks.items()}
        self.log.append(TransitionRecord(self.time, previous_state, name, cause))
        self.current_state = name
        self.time_in_state = 0.0
        self.pending = None
        self._condition_context = ConditionContext(0.0, None, {}, {}, set(), False)  # type: ignore[arg-type]
        specs = list(state.tasks) + ([state.posture] if state.posture is not None else [])
        tasks: dict[str, Task] = {}
        kept: set[str] = set()
        for spec in specs:
            live = self._tasks.get(spec.name)
            if live is not None and _same_task(live, spec, previous_specs):
                kept.add(spec.name)
            else:
                live = TASK_TYPES[spec.type].from_config(spec.name, spec.full_config(), self.robot)
            live.policy.set_gains(**self._gain_overrides.get((name, spec.name), spec_gains(spec, live.policy.GAINS)))
            live.policy.max_velocity = spec.max_velocity
            tasks[spec.name] = live
        self._tasks = tasks
        self._specs = {spec.name: spec for spec in specs}
        for live in tasks.values():
            live.new_command()
        levels = [[tasks[spec.name] for spec in level] for level in state.levels]
        posture = tasks[state.posture.name] if state.posture is not None else None
        internal = state.internal_forces
        previous_tensions = self.primitive.internal.tensions if previous_state is not None else {}
        self._tension_tracks = {
            pair: value_track(value, previous_tensions.get(pair, 0.0)) for pair, value in internal.tensions.items()
        }
        control = self._internal_control
        gains = self._internal_gain_overrides.get(name) or InternalForceGains(internal.kp, internal.ki, internal.limit)
        control.set_gains(gains.kp, gains.ki, gains.limit)
        # the contacts the robot had come from the running primitive: after a reload the previous
        # state may no longer be in the skill
        if previous_state is not None and set(state.contacts) - set(self.primitive.contacts):
            control.start_blend(internal.blend)  # new contacts: start from the internal forces sensed now
        for moving in state.start_motion:
            self._drives[moving].start = self.time
        objects = {entry.name: entry.object for entry in self.skill.scene}
        self.primitive = ActionPrimitive(
            name,
            list(state.contacts),
            levels,
            posture if isinstance(posture, PostureTask) else None,
            InternalForceReference(
                {pair: float(track.sample(0.0)[0][0]) for pair, track in self._tension_tracks.items()},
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
        )
        self._condition_context.primitive = self.primitive
        self._needs_contact_forces = any(
            isinstance(condition, ContactForce)
            for transition in state.transitions
            for condition in walk_conditions(transition.when)
        )
        self.loop.sense()  # the model at the entry state: goals read frames, errors refreshed
        self._tracks = {}
        for spec in specs:
            track = goal_track(spec.goal, tasks[spec.name], self.robot, self.plant, spec.name in kept,
                               previous_goals.get(spec.name) if spec.name in kept else None)
            if track is not None:
                tasks[spec.name].set_goal_vector(*track.sample(0.0))
                if track.moving:
                    self._tracks[spec.name] = track
            elif spec.name not in kept:
                tasks[spec.name].hold(self.robot)
            else:  # kept without a new goal: hold the last goal still (no feedforward left over)
                tasks[spec.name].set_feedforward()
            if track is not None:
                self._condition_context.goals_settle_at[spec.name] = track.settles_at
            tasks[spec.name].evaluate(self.robot)  # error and speed against the new goal
        if name in self.skill.terminal:
            self.completed = True

    # -- operator API ------------------------------------------------------------------------
    def force_transition(self, to: str) -> None:
        if to not in self.skill.states or self.skill.states[to].abstract:
            raise ValueError(f"unknown state '{to}'; states: {', '.join(self.skill.runnable_states())}")
        self._enter(to, "forced by operator")

    def confirm(self) -> None:
        """Take the transition waiting for confirmation (step-by-step mode)."""
        if self.pending is None:
            raise ValueError("no transition is waiting for confirmation")
        self._enter(self.pending, f"{self._pending_cause} (confirmed)")

    def pause(self) -> None:
        self.paused = True

    def resume(self) -> None:
        self.paused = False

    def set_step_by_step(self, on: bool) -> None:
        self.step_by_step = bool(on)
        if not on and self.pending is not None:
            self.confirm()

    def post_event(self, name: str) -> None:
        """An operator or teleop event; visible to ``event`` conditions until the state changes."""
        self._condition_context.events.add(str(name))

    def task(self, name: str) -> Task:
        try:
            return self._tasks[name]
        except KeyError:
            raise ValueError(f"state '{self.current_state}' has no task '{name}'") from None

    def set_gains(self, task: str, **gains: object) -> None:
        """Change some of a task's gains (names from its policy's ``GAINS``: ``kp``/``kd`` for motion
        tasks, ``ki``/``kp``/``kv`` for a force task) from the next tick on; remembered for this
        state. A gain the task does not have is refused, and so are motion gains above what the
        servo period keeps stable (:func:`~wbosc.primitives.policies.gain_limits`); nothing changes."""
        live = self.task(task)
        names = live.policy.GAINS
        unknown = [name for name in gains if name not in names]
        if unknown:
            raise ValueError(f"task '{task}' has no gain {', '.join(map(repr, unknown))}; its gains: {', '.join(names)}")
        if "kd" in names:  # a motion policy (PD, repulsion): its loop runs at the servo period
            for name, limit in zip(("kp", "kd"), gain_limits(self.dt)):
                value = gains.get(name)
                if value is not None and float(np.max(np.asarray(value, dtype=float))) > limit:
                    raise ValueError(f"{name} {float(np.max(np.asarray(value, dtype=float))):g} of '{task}' is above "
                                     f"{limit:g}, the most a {1.0 / self.dt:.0f} Hz servo keeps stable")
        live.policy.set_gains(**{name: value for name, value in gains.items() if value is not None})
        self._gain_overrides[(self.current_state, task)] = live.policy.gains()

    def _active_contacts(self) -> list[ContactSurface]:
        return [self.robot.robot.contacts[name] for name in self.primitive.contacts]

    def tuned_gains(self) -> dict[tuple[str, str], dict[str, np.ndarray]]:
        """Gains the operator changed, by (state, task): what "save gains" writes back."""
        return dict(self._gain_overrides)

    def set_task_goal(self, task: str, value: object) -> None:
        """Fix a task's goal, given as numbers (its goal vector, see primitives.task; a task may
        accept a shorter form, e.g. a pose a position alone). Checked before anything changes,
        against the task and the robot too (:mod:`wbosc.primitives.goal_limits`)."""
        live = self.task(task)
        if not live.HAS_GOAL:
            raise ValueError(f"task '{task}' is a constraint: it has no goal to set")
        vector = np.asarray(value, dtype=float).reshape(-1)
        if not np.all(np.isfinite(vector)):
            raise ValueError(f"goal of '{task}' must be finite")
        vector = live.goal_from_value(vector, self.robot)
        if vector.shape != (live.goal_size,):
            raise ValueError(f"goal of '{task}' takes {live.goal_size} values, got {np.size(value)}")
        point = vector[:3] if live.point_goal() is not None else None
        check_goal(live, point, vector, self.robot, self._active_contacts())
        self._tracks.pop(task, None)
        live.set_goal_vector(vector)
        for other in self._tasks.values():
            other.new_command()

    def set_tension(self, pair: str, value: float) -> None:
        """Set the internal tension between two contacts of the state (``"a-b"``, N, positive when
        squeezing them together, Eq 51) from the next tick on; it replaces the state's reference
        for that pair (a ramp or sinusoid stops) until the state changes."""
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
            self._tension_tracks.pop(key, None)
        tensions[f"{a}-{b}"] = value

    def teleop_move(self, target: str, delta_xyz: object, delta_yaw: float = 0.0) -> None:
        """Move a teleoperable (mocap) scene object by a step in x, y, z and yaw: at once, or, for an
        object contacts rest on, smoothly over TELEOP_STEP_DURATION (a hand on a table stays on it).
        Steps between two ticks add up (the drive keeps the offsets it was given, not the plant's
        pose, which shows a step only after the next physics step)."""
        if target not in self._teleop:
            raise ValueError(f"'{target}' is not teleoperable; teleoperable: {', '.join(self.teleop_targets()) or 'none'}")
        delta = np.asarray(delta_xyz, dtype=float).reshape(3)
        if not (np.all(np.isfinite(delta)) and np.isfinite(delta_yaw)):
            raise ValueError("teleop step must be finite")
        drive = self._drives.get(target)
        if drive is None:
            raise ValueError(f"'{target}' is not a mocap object: it cannot be moved")
        check_point(target, drive.destination(self.time, delta), self.robot)  # it stays in the robot's workspace
        drive.nudge(self.time, np.append(delta, float(delta_yaw)))

    def set_internal_force_gains(self, kp: float | None = None, ki: float | None = None,
                                 limit: float | None = None) -> InternalForceGains:
        """Change the internal-force feedback gains from the next tick on (invalid values raise and
        change nothing); remembered for this state, as task gains are. Returns the gains in force."""
        control = self._internal_control
        control.set_gains(kp, ki, limit)
        self._internal_gain_overrides[self.current_state] = control.gains
        return control.gains

    def tuned_internal_force_gains(self) -> dict[str, dict[str, float]]:
        """Internal-force gains the operator changed, by state: what "save gains" writes back."""
        return {state: asdict(gains) for state, gains in self._internal_gain_overrides.items()}

    def reload(self, skill: Skill) -> str:
        """Swap in an edited skill between ticks; returns what happened.

        The robot and scene must be unchanged (they define the simulation); the current state is
        kept when the new skill still has it, otherwise the initial state is entered. Should the
        swap raise, the runner (skill, state, tasks, primitive, log) and the objects it keeps (tasks
        and their policies, the internal-force control, object drives: gains, a fresh command that
        unlocks joints) are put back as they were before the exception propagates, so the previous
        version runs on (:mod:`rollback`).
        """
        if (skill.robot, skill.scene_objects(), skill.physics, skill.model_rate) != (
                self.skill.robot, self.skill.scene_objects(), self.skill.physics, self.skill.model_rate):
            raise ValueError("robot, scene, physics or model_rate changed: restart the run to apply")
        saved = snapshot([self, *self._tasks.values(), *(task.policy for task in self._tasks.values()),
                          self._internal_control, self._internal_control.policy, *self._drives.values()])
        try:
            return self._swap(skill)
        except Exception:
            restore(saved)
            raise

    def _swap(self, skill: Skill) -> str:
        """``reload`` after its checks."""
        self.skill = skill
        self._load_kernels()  # task types the edit adds: now, not at the first tick of a state using one
        self._teleop = {entry.name for entry in skill.scene if entry.teleop}
        self._drives = self._object_drives(skill, self._drives)
        target = self.current_state if self.current_state in skill.states else skill.initial_state
        same_state = target == self.current_state
        elapsed = self.time_in_state if same_state else 0.0
        before = (dict(self._tasks), dict(self._specs), dict(self._tracks),
                  {name: task.goal_vector() for name, task in self._tasks.items()},
                  dict(self._condition_context.goals_settle_at))
        self._enter(target, "skill reloaded")
        self.time_in_state = elapsed
        if same_state:
            self._continue_goals(elapsed, *before)
        return f"reloaded; continuing in '{target}'"

    def _continue_goals(self, elapsed: float, tasks: dict[str, Task], specs: dict[str, TaskSpec],
                        tracks: dict[str, GoalTrack], goals: dict[str, np.ndarray],
                        settle: dict[str, float]) -> None:
        """After a reload within a state: goals go on without a jump.

        A task kept with an unchanged goal spec keeps its goal and track (same time base); a
        changed goal starts now (its track's time is shifted to the reload instant)."""
        settles = self._condition_context.goals_settle_at
        for name, task in self._tasks.items():
            if not task.HAS_GOAL:  # a constraint (joint limits, an obstacle): no goal to go on with
                task.evaluate(self.robot)
                continue
            old = specs.get(name)
            if tasks.get(name) is task and old is not None and _goal_key(old.goal) == _goal_key(self._specs[name].goal):
                if name in tracks:
                    self._tracks[name] = tracks[name]
                    task.set_goal_vector(*tracks[name].sample(elapsed))
                else:
                    self._tracks.pop(name, None)
                    task.set_goal_vector(goals[name])
                if name in settle:
                    settles[name] = settle[name]
                else:
                    settles.pop(name, None)
            elif name in self._tracks:
                track = self._tracks[name]
                self._tracks[name] = GoalTrack(lambda t, s=track.sample: s(t - elapsed), True,
                                               track.settles_at + elapsed)
                settles[name] = track.settles_at + elapsed
            elif name in settles:
                settles[name] += elapsed
            task.evaluate(self.robot)

    # -- telemetry ---------------------------------------------------------------------------
    def internal_force_telemetry(self) -> dict:
        """The internal-force coordinates as tasks (reference, model estimate, sensed, error), the
        feedback gains and the feasibility of the last tick's request (Eq 18-30)."""
        control = self._internal_control
        plan = self.last_command.plan if self.last_command is not None else None
        return {
            "gains": {"kp": control.gains.kp, "ki": control.gains.ki, "limit": control.gains.limit},
            "coordinates": [
                {"label": c.label, "reference": c.reference, "model": c.model, "sensed": c.sensed,
                 "error": c.error, "correction": c.correction}
                for c in control.coordinates()
            ],
            "feasible": plan.feasible if plan is not None else True,
            "violations": dict(plan.violations) if plan is not None else {},
            "applied_violations": dict(plan.applied_violations) if plan is not None else {},
            "applied_fraction": plan.applied_fraction if plan is not None else 1.0,
            "condition_number": (plan.condition_number if plan is not None and np.isfinite(plan.condition_number)
                                 else None),
        }

    def _contact_snapshot(self, command: TorqueCommand) -> tuple[list[dict], list[dict]]:
        """Per active contact: the controller's estimate (Eq 6, 16-17, 26-28: normal force, CoP,
        force, friction margin ``μ - |f_t| / f_n``, CoP margin, feasibility), the surface normal the
        controller uses (its support's, Eq 22) and the force the plant sensed on the contact body
        this tick (world, on the robot); and per contact pair the internal tension (Eq 50-51): its
        reference, the controller's estimate and the sensed ``W_int F_c,sensed`` row
        (``½ eᵀ(f_b - f_a)``, ``e`` the unit vector from a's anchor to b's)."""
        if not command.contacts:
            return [], []
        sensed = command.sensed_arrays[1]  # what the plant sensed for this command (the runner always senses)
        tensions = [{"pair": label.partition(":")[2], "reference": float(command.internal_reference[row]),
                     "estimate": float(command.internal_forces[row]), "sensed": float(command.internal_sensed[row])}
                    for row, label in enumerate(command.internal_labels) if label.startswith("tension:")]
        rotations = command.estimate_arrays[0].rotations
        mu = self.robot.robot.friction_coefficient
        return [{
            "name": estimate.name,
            "normal_force": estimate.normal_force,
            "cop": estimate.cop_world.tolist(),
            "force": np.round(estimate.wrench_world[:3], 3).tolist(),  # world, on the robot
            "sensed_force": np.round(wrench[:3], 3).tolist(),
            "normal": rotations[i][:, 2].tolist(),
            "friction": mu,
            "friction_margin": float(mu - estimate.friction_ratio),
            "cop_margin": estimate.cop_margin,
            "feasible": estimate.feasible,
        } for i, (estimate, wrench) in enumerate(zip(command.contacts, sensed))], tensions

    def snapshot(self) -> dict:
        """JSON-able picture of the run for telemetry and GUIs."""
        command = self.last_command
        kappas = self.condition_numbers
        tasks = []
        for task in self.primitive.tasks():
            kappa = kappas.get(task.name, 1.0)
            tasks.append({
                "name": task.name,
                "type": task.TYPE,
                "priority": self.primitive.priority_of(task.name),
                "gains": {name: values.tolist() for name, values in task.policy.gains().items()},
                "error_norm": task.error_norm,
                "speed": task.speed,
                "condition_number": kappa if np.isfinite(kappa) else None,
                "infeasible": not np.isfinite(kappa) or kappa > INFEASIBLE_CONDITION,
            })
        contacts, tensions = self._contact_snapshot(command) if command is not None else ([], [])
        objects = {}
        for name in self.plant.object_names():
            position, quat = self.plant.object_pose(name)
            objects[name] = {"pos": np.asarray(position).tolist(), "quat": np.asarray(quat).tolist()}
        return {
            "time": self.time,
            "state": self.current_state,
            "time_in_state": self.time_in_state,
            "pending": self.pending,
            "paused": self.paused,
            "step_by_step": self.step_by_step,
            "completed": self.completed,
            "failed": self.failed,
            "tasks": tasks,
            "contacts": contacts,
            "tensions": tensions,
            "objects": objects,
            "com": self.robot.com().tolist(),
            "internal_forces": self.internal_force_telemetry(),
            "fault": command.fault if command is not None else None,
            "safety": self.safety.trip.as_dict() if self.safety.trip is not None else None,
            "torque_max": float(np.max(np.abs(self.last_torques))) if self.last_torques is not None else 0.0,
            "log": [[r.time, r.from_state, r.to_state, r.cause] for r in self.log[-20:]],
        }
