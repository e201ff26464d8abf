"""The loaded, resolved representation of a skill: plain frozen dataclasses, no YAML left.

By the time a :class:`Skill` exists, ``base:`` inheritance, ``use:`` templates and
``$parameters`` are resolved and every name (state, task, frame, joint, contact, scene object)
has been checked. The runner only reads this; nothing here depends on the engine.

Every element keeps the :class:`~wbosc.controller.problems.Span` of the YAML node it came from, and a
:class:`TaskSpec` keeps one span per key (``locations["kp"]``), so tools can point at, or rewrite,
the exact text: after ``base:`` or ``use:`` a span may lie in the base state or template that
defined the value (then ``TaskSpec.inherited`` names the key). A key absent from the file (a
default) has no entry in ``locations``; insert it into the task mapping at ``TaskSpec.span``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, TypeAlias

# walk_conditions and ContactForce are re-exported: the runner reads them here (it measures contact
# forces only in a state with a contact_force condition)
from wbosc.behaviors.format.condition import Condition, walk_conditions  # noqa: F401 (re-exported)
from wbosc.behaviors.format.conditions.contact_force import ContactForce  # noqa: F401 (re-exported)
from wbosc.behaviors.format.expectations import Expectation
from wbosc.behaviors.format.goal_kind import GoalKind
from wbosc.behaviors.format.sweeps import SweepSpec
from wbosc.controller.plant import PhysicsOptions
from wbosc.controller.problems import Problem, Span
from wbosc.controller.scene import SceneObject
from wbosc.primitives.internal_force_control import DEFAULT_LIMIT

if TYPE_CHECKING:
    from wbosc.behaviors.format.robot_names import LoadedRobot


# -- goals and conditions: one module per kind (goal_kinds/, conditions/), these are their bases --
GoalSpec: TypeAlias = GoalKind
"""A goal of any kind (:mod:`wbosc.behaviors.format.goal_kinds`)."""


# -- tasks, states, skill -----------------------------------------------------------------------
@dataclass(frozen=True)
class TaskSpec:
    """One task object of an action primitive.

    ``config`` holds the type-specific keys (``frame``, ``axes``, ``joints``, ...) as plain
    values, ready for ``TASK_TYPES[type].from_config(name, config, robot)``; ``goal`` and the
    gains are separate fields. ``priority`` is the level index in the state (0 = highest); tasks
    with equal priority share a level. ``kd`` defaults to ``2 sqrt(kp)`` (critical damping); both are a number or one
    value per task coordinate.
    """

    name: str
    type: str
    config: dict
    goal: GoalSpec | None
    kp: float | tuple[float, ...]
    kd: float | tuple[float, ...]
    max_velocity: float | None
    priority: int
    span: Span
    locations: dict[str, Span] = field(default_factory=dict)
    template: str | None = None
    inherited: frozenset[str] = frozenset()

    def full_config(self) -> dict:
        """``config`` plus the common keys, as plain values (goal omitted)."""
        return {**self.config, "kp": self.kp, "kd": self.kd, "max_velocity": self.max_velocity}


@dataclass(frozen=True)
class InternalForceSpec:
    """References and feedback gains for the internal forces (Eq 46-57) of a state's contact set.

    ``tensions`` maps a contact pair ``"a-b"`` (as written) to the desired internal tension (N):
    a number, or a ramp / sinusoid of a number over time in state (e.g. the seed's sinusoidal
    hand-foot tension of Fig. 12). Automatic tensions (``controller.internal_force_planning``):
    ``auto_all`` makes every tension automatic, the listed ones offsets from their automatic
    values (``tensions: auto`` or ``{auto: true, ...}``); otherwise ``auto_pairs`` (``a-b: auto``)
    are automatic and the listed tensions fixed.
    ``normal_moments`` maps a contact to its desired normal moment (N m); ``cop`` maps a flat
    contact to its desired centre of pressure ``(x, y)`` in the contact frame, relative to the
    surface centre of the robot description. Unlisted quantities are regulated to zero (CoPs at the
    surface centres). ``kp`` / ``ki`` / ``limit``: the PI feedback on the sensed internal forces
    (``primitives.internal_force_control``); ``blend``: seconds over which, when the state adds
    contacts, the internal forces move from their sensed values to these references.
    ``locations``: where ``kp`` / ``ki`` / ``limit`` are written (what saving gains replaces)."""

    tensions: dict[str, float | GoalKind] = field(default_factory=dict)  # a number or a trajectory goal kind
    normal_moments: dict[str, float] = field(default_factory=dict)
    cop: dict[str, tuple[float, float]] = field(default_factory=dict)
    span: Span | None = None
    auto_all: bool = False
    auto_pairs: tuple[str, ...] = ()
    kp: float = 0.0
    ki: float = 0.0
    limit: float = DEFAULT_LIMIT
    blend: float = 0.5
    locations: dict[str, Span] = field(default_factory=dict)


@dataclass(frozen=True)
class ContactSupportDecl:
    """What a contact of a state touches: ``on`` a scene object (its motion is the contact's, and
    its face under a point contact gives the normal) and/or a world ``normal`` (point contacts)."""

    on: str | None
    normal: tuple[float, float, float] | None
    span: Span


@dataclass(frozen=True)
class TransitionSpec:
    """Go to ``to`` when ``when`` holds; transitions of a state are tried in order.

    ``confirm``: in step-by-step mode the runner waits for the operator before switching."""

    to: str
    when: Condition
    confirm: bool
    span: Span


@dataclass(frozen=True)
class StateSpec:
    """An action primitive: contacts, prioritized task levels, residual posture, internal forces.

    ``supports`` says what a contact touches when it is not the floor; ``start_motion`` names the
    scene objects whose scripted motion starts when the state is entered.
    ``levels[0]`` is the highest priority level. ``posture`` is controlled in the null space left
    by all levels. ``timeout``: if no transition fired after that many seconds the runner goes to
    ``on_timeout`` or, when that is None, stops the skill as failed. ``pause_when``: breakpoints,
    conditions that pause a live run (step by step from there) in the tick they start to hold."""

    name: str
    contacts: tuple[str, ...]
    levels: tuple[tuple[TaskSpec, ...], ...]
    posture: TaskSpec | None
    internal_forces: InternalForceSpec
    transitions: tuple[TransitionSpec, ...]
    timeout: float | None
    on_timeout: str | None
    span: Span
    base: str | None = None
    description: str = ""
    abstract: bool = False
    supports: dict[str, ContactSupportDecl] = field(default_factory=dict)
    start_motion: tuple[str, ...] = ()
    pause_when: tuple[Condition, ...] = ()

    @property
    def tasks(self) -> tuple[TaskSpec, ...]:
        """All tasks in priority order (posture excluded)."""
        return tuple(task for level in self.levels for task in level)

    def task(self, name: str) -> TaskSpec:
        for task in self.tasks:
            if task.name == name:
                return task
        if self.posture is not None and self.posture.name == name:
            return self.posture
        raise KeyError(f"state '{self.name}' has no task '{name}'")


@dataclass(frozen=True)
class SceneObjectSpec:
    """A scene object (:class:`wbosc.controller.scene.SceneObject`) plus skill-level flags and, for a
    mocap object, an optional scripted ``motion`` (a ramp or sinusoid of its position over the
    run's time)."""

    object: SceneObject
    teleop: bool
    span: Span
    motion: GoalKind | None = None  # a trajectory goal kind (one registered at run time included)

    @property
    def name(self) -> str:
        return self.object.name


@dataclass(frozen=True)
class ParameterSpec:
    name: str
    value: object  # float | tuple of floats | dict of floats
    span: Span


@dataclass(frozen=True)
class Skill:
    """A validated skill, ready for a runner."""

    name: str
    path: str
    robot: str
    description: str
    scene: tuple[SceneObjectSpec, ...]
    parameters: dict[str, ParameterSpec]
    initial_state: str
    states: dict[str, StateSpec]
    terminal: tuple[str, ...]
    span: Span
    #: the robot's description and Pinocchio model, as the loader loaded them (not compared:
    #: ``robot`` names the robot)
    loaded_robot: LoadedRobot = field(compare=False, repr=False)
    warnings: tuple[Problem, ...] = ()
    physics: PhysicsOptions = PhysicsOptions()
    model_rate: float | None = None  # Hz of the model updates; None: every servo tick
    guard: bool = False  # every state's stack guarded (``WholeBodyController.compute``'s ``guarded``)
    expectations: tuple[Expectation, ...] = ()  # ``expect:``, checked by headless runs
    sweep: SweepSpec | None = None  # ``sweep:``, run by ``wbosc sweep`` and collected by pytest
    #: the file's text as it was loaded: what a recording stores as the skill it ran (not the file
    #: on disk, which may have changed since, and not read again on the servo thread)
    source: str = field(default="", compare=False, repr=False)

    def scene_objects(self) -> list[SceneObject]:
        """The scene as :class:`wbosc.controller.scene.SceneObject` s, for the plant."""
        return [entry.object for entry in self.scene]

    def runnable_states(self) -> list[str]:
        return [name for name, state in self.states.items() if not state.abstract]

    def graph(self) -> list[tuple[str, str, TransitionSpec | None]]:
        """Edges ``(from, to, transition)`` of the state machine (``None`` for ``on_timeout``)."""
        edges: list[tuple[str, str, TransitionSpec | None]] = []
        for name, state in self.states.items():
            edges += [(name, t.to, t) for t in state.transitions]
            if state.on_timeout:
                edges.append((name, state.on_timeout, None))
        return edges
