"""Action primitives (seed Fig. 11 block c): ordered task objects plus the active contact set.

``levels[0]`` has the highest priority; tasks sharing a level are stacked into one prioritized
Jacobian. ``posture`` (optional) is the residual posture of Eq 35, acting in what the levels
leave free, and ``internal`` the internal-force references of Eq 51, closed on the sensed contact
wrenches by ``internal_control``. ``supports`` says what a contact touches (a scene object it
moves with, or a fixed surface normal); a contact not listed is on the floor.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from wbosc.controller.contact_supports import ContactSupport
from wbosc.controller.engine import WholeBodyController
from wbosc.controller.internal_forces import InternalForceReference
from wbosc.controller.robot_model import RobotModel
from wbosc.controller.scene import SceneObject, surface_normal
from wbosc.controller.stack_layout import LevelStack, level_stack
from wbosc.controller.task_level import TaskLevel
from wbosc.controller.torque_command import TorqueCommand
from wbosc.primitives.internal_force_control import InternalForceControl
from wbosc.primitives.task import Task, WorldView
from wbosc.primitives.task_table import TaskTable
from wbosc.primitives.tasks.posture_task import PostureTask


class KeptStack(NamedTuple):
    """What an ``ActionPrimitive`` keeps stacked between ticks (``_build_stack``)."""

    nv: int
    stack: LevelStack | None  # the levels whose rows are fixed (None: no stack, every tick stacks)
    table: TaskTable | None  # their standard tasks, evaluated in one compiled call
    blocks: list[tuple[Task, np.ndarray, np.ndarray, np.ndarray]]  # the others: (task, J, J̇v, a_ref) views
    varying: list[Task]  # the tasks whose rows vary, in levels of their own left out of the stack
    levels: list[int]  # the indices of the stacked levels (``active_levels`` when none of those has rows)

@dataclass(frozen=True)
class ContactSupportSpec:
    """What one contact of a state touches: a scene object it moves with (``on``; the normal of a
    point contact is then the object's face under it) and/or a fixed world ``normal``."""

    on: SceneObject | None = None
    normal: np.ndarray | None = None


def level_conflict(task_types: Sequence[type[Task]]) -> str | None:
    """Why tasks of these types cannot share one level, or None: a force-controlled task's
    reference is a force (Eq 42), a motion task's an acceleration (Eq 38-40); a repulsion task's
    row is a bound enforced only when violated, an ordinary task's is always tracked."""
    if len({kind.FORCE_CONTROL for kind in task_types}) > 1:
        return "mixes force- and motion-controlled tasks"
    if len({kind.ONE_SIDED for kind in task_types}) > 1:
        return "mixes one-sided (repulsion) and ordinary tasks"
    return None


@dataclass
class ActionPrimitive:
    name: str
    contacts: list[str]
    levels: list[list[Task]]
    posture: PostureTask | None = None
    internal: InternalForceReference = field(default_factory=InternalForceReference)
    supports: dict[str, ContactSupportSpec] = field(default_factory=dict)
    internal_control: InternalForceControl | None = None
    #: sense the contact wrenches every tick even without internal-force feedback (for logs)
    sense_contacts: bool = False
    #: the engine computes this stack guarded (``WholeBodyController.compute``'s ``guarded``: soft
    #: inertia along the directions the levels above took, the support governor)
    guarded: bool = False
    active_levels: list[int] = field(default_factory=list, init=False)  # set by evaluate
    sensing_tasks: list[Task] = field(default_factory=list, init=False)
    contact_supports: list[ContactSupport | None] = field(default_factory=list, init=False)  # set by sense
    sensed_wrenches: np.ndarray | None = field(default=None, init=False)  # (k, 6), set by sense
    #: the rows kept stacked between ticks, once evaluated (``_build_stack``)
    _stack: KeptStack | None = field(default=None, init=False, repr=False)
    _by_name: dict[str, Task] = field(default_factory=dict, init=False, repr=False)
    _unit_kappas: dict[str, float] = field(default_factory=dict, init=False, repr=False)
    _level_names: list[list[str]] = field(default_factory=list, init=False, repr=False)

    def __post_init__(self) -> None:
        if self.posture is not None and not self.posture.covers_all_joints:
            raise ValueError(f"{self.name}: the residual posture must cover all joints; "
                             "put a partial posture in a level")
        self.sensing_tasks = [task for task in self.tasks() if task.SENSES_WORLD]
        names = [task.name for task in self.tasks()]
        duplicates = {n for n in names if names.count(n) > 1}
        if duplicates:
            raise ValueError(f"{self.name}: duplicate task names {sorted(duplicates)}")
        self._by_name = {task.name: task for task in self.tasks()}
        # κ per task before a command fills in its level's (condition_numbers, every tick)
        self._unit_kappas = dict.fromkeys(names, 1.0)
        self._level_names = [[task.name for task in level] for level in self.levels]
        for index, level in enumerate(self.levels):
            conflict = level_conflict([type(task) for task in level])
            if conflict is not None:
                raise ValueError(f"{self.name}: level {index} {conflict}; give each kind its own level")

    def tasks(self) -> Iterator[Task]:
        """All tasks in priority order, the residual posture last."""
        for level in self.levels:
            yield from level
        if self.posture is not None:
            yield self.posture

    def task(self, name: str) -> Task:
        task = self._by_name.get(name)
        if task is None:
            raise KeyError(f"{self.name}: no task named '{name}'")
        return task

    def priority_of(self, name: str) -> int:
        """0-based level index of a task; the residual posture comes after all levels."""
        for index, level in enumerate(self.levels):
            if any(task.name == name for task in level):
                return index
        if self.posture is not None and self.posture.name == name:
            return len(self.levels)
        raise KeyError(name)

    def evaluate(self, robot: RobotModel) -> tuple[list[TaskLevel] | LevelStack, np.ndarray | None]:
        """The levels and the posture reference for the current tick.

        When no task's rows vary this tick (those whose rows may vary, in levels of their own, have
        none), every task writes its rows into a stack this primitive keeps (the standard tasks all
        in one compiled call, ``task_table``, the others with ``Task.evaluate_into``) and the levels
        come as that ``LevelStack``; otherwise as stacked levels built this tick
        (``evaluate_levels``). Tasks sharing a level agree on force or motion
        control and on being one-sided (checked at construction, :func:`level_conflict`).
        """
        if self._stack is None or self._stack.nv != robot.nv:
            self._stack = self._build_stack(robot)
        kept = self._stack
        if kept.stack is None:
            return self.evaluate_levels(robot)
        if kept.varying:
            evaluated = {id(task): task.evaluate(robot) for task in kept.varying}
            if any([level.jacobian.shape[0] for level in evaluated.values()]):
                return self.evaluate_levels(robot, evaluated)
        self.active_levels = kept.levels
        if kept.table is not None:
            kept.table.evaluate(robot)
        for task, jacobian, drift, reference in kept.blocks:
            task.evaluate_into(robot, jacobian, drift, reference)
        return kept.stack, (kept.stack.arrays.posture_reference if self.posture is not None else None)

    def _build_stack(self, robot: RobotModel) -> KeptStack:
        """The rows kept stacked between ticks (``KeptStack``).

        A level of tasks whose rows vary (a joint-limit task, a repulsion field) is left
        out of the stack: on a tick where all of them have no rows (most ticks) the stack is the
        whole problem; otherwise ``evaluate`` stacks that tick's levels. Without a level of fixed
        rows, or with a level mixing both kinds, there is no stack (``stack`` None)."""
        nv = robot.nv
        varying_levels = [all(task.ROWS_VARY for task in level) for level in self.levels]
        kept = [level for level, varies in zip(self.levels, varying_levels) if not varies]
        if not all(self.levels) or not kept or any(task.ROWS_VARY for level in kept for task in level):
            return KeptStack(nv, None, None, [], [], [])
        varying = [task for level, varies in zip(self.levels, varying_levels) if varies for task in level]
        shapes = [("+".join(task.name for task in level), sum(task.dim for task in level), level[0].FORCE_CONTROL)
                  for level in kept]
        stack = level_stack(shapes, nv)
        placed: list[tuple[Task, int | None]] = []
        blocks = []
        first = 0  # the level's first row in the stack
        for level, stacked in zip(kept, stack.levels):
            start = 0
            for task in level:
                rows = slice(start, start + task.dim)
                if task.ROW_KIND is not None:
                    placed.append((task, first + start))
                else:
                    blocks.append((task, stacked.jacobian[rows], stacked.drift[rows], stacked.reference[rows]))
                start += task.dim
            first += start
        posture = self.posture
        if posture is not None:  # its reference goes to the engine as it is, in the stack's arrays
            if posture.ROW_KIND is not None:
                placed.append((posture, None))
            else:
                blocks.append((posture, np.zeros((posture.dim, nv)), np.zeros(posture.dim),
                               stack.arrays.posture_reference))
        return KeptStack(nv, stack, TaskTable(placed, robot, stack.work) if placed else None, blocks, varying,
                         [index for index, varies in enumerate(varying_levels) if not varies])

    def evaluate_levels(self, robot: RobotModel, evaluated: dict[int, TaskLevel] | None = None
                        ) -> tuple[list[TaskLevel], np.ndarray | None]:
        """Stacked levels and the posture reference for the current tick, built from each task's
        ``evaluate`` (``evaluated``: this tick's levels of some tasks, by ``id``, evaluated already).

        A task may have no rows this tick (a joint-limit task with no joint near its limit);
        levels left empty are skipped, and ``active_levels`` maps the engine's levels back to
        this primitive's.
        """
        done = evaluated or {}
        stacked = []
        self.active_levels = []
        for index, level in enumerate(self.levels):
            if len(level) == 1:  # the common case: nothing to check or stack
                block = done.get(id(level[0])) or level[0].evaluate(robot)
                if block.jacobian.shape[0]:
                    self.active_levels.append(index)
                    stacked.append(block)
                continue
            blocks = [block for block in (done.get(id(task)) or task.evaluate(robot) for task in level)
                      if block.jacobian.shape[0]]
            if not blocks:
                continue
            self.active_levels.append(index)
            if len(blocks) == 1:
                stacked.append(blocks[0])
            else:
                stacked.append(
                    TaskLevel(
                        jacobian=np.vstack([b.jacobian for b in blocks]),
                        drift=np.concatenate([b.drift for b in blocks]),
                        reference=np.concatenate([b.reference for b in blocks]),
                        force_control=blocks[0].force_control,
                        one_sided=blocks[0].one_sided,
                        governed=all(b.governed for b in blocks),
                        name="+".join(b.name for b in blocks),
                        activation=None if all(b.activation is None for b in blocks) else np.concatenate(
                            [np.ones(b.jacobian.shape[0]) if b.activation is None else b.activation for b in blocks]),
                    )
                )
        posture_reference = None
        if self.posture is not None:
            posture_reference = self.posture.evaluate(robot).reference
        return stacked, posture_reference

    def singular_directions(self, controller: WholeBodyController, command: TorqueCommand,
                            name: str) -> tuple[np.ndarray, np.ndarray] | None:
        """Singular values and task-space directions of the prioritized Jacobian of task ``name``'s
        level (Eq 36, 45; :meth:`WholeBodyController.singular_directions`) in ``command``, computed
        by this primitive; None for the residual posture, a task it does not have or a level the
        command did not solve. The directions span the level's rows: the task's own when it is
        alone in its level."""
        index = next((i for i, level in enumerate(self.levels) if any(task.name == name for task in level)), None)
        if index is None:
            return None
        return controller.singular_directions(command, "+".join(task.name for task in self.levels[index]))

    @property
    def support_objects(self) -> list[str]:
        """Scene objects some contact of this primitive moves with."""
        return sorted({spec.on.name for spec in self.supports.values() if spec.on is not None})

    def sense(self, world: WorldView, robot: RobotModel) -> None:
        """This tick's measurements: the sensing tasks', each contact's support (normal, motion) and,
        when needed, the contact wrenches at the anchors (``robot.update`` done)."""
        for task in self.sensing_tasks:
            task.sense(world, robot)
        if not self.supports and self.internal_control is None and not self.sense_contacts:
            self.contact_supports = []  # nothing to sense at the contacts (the floor's normals)
            return
        contacts = robot.robot.contacts
        anchors = [robot.frame_placement(f"contact:{name}").translation for name in self.contacts]
        supports: list[ContactSupport | None] = []
        for name, anchor in zip(self.contacts, anchors):
            spec = self.supports.get(name)
            if spec is None:
                supports.append(None)
                continue
            normal = spec.normal
            if spec.on is None:
                supports.append(ContactSupport(normal=normal))
                continue
            motion = world.support_motion(spec.on.name)
            if normal is None and contacts[name].kind != "flat":
                normal = surface_normal(spec.on, motion.position, motion.rotation, anchor)
            supports.append(motion.point_support(anchor, normal))
        self.contact_supports = supports
        if self.internal_control is not None or self.sense_contacts:
            self.sensed_wrenches = world.contact_wrenches([contacts[name].body for name in self.contacts], anchors)

    def compute_torques(self, controller: WholeBodyController, levels: list[TaskLevel] | LevelStack,
                        posture_reference: np.ndarray | None, reuse_model: bool = False) -> TorqueCommand:
        """The engine for this tick's evaluated ``levels`` (``sense`` done): the internal-force
        references with the loop's blend and correction, the contacts' supports and sensed
        wrenches; the internal-force loop then advances on the command."""
        control = self.internal_control
        if control is not None:
            size = len(controller.internal_labels(self.contacts))
            if control.blend_pending and self.sensed_wrenches is not None:
                self.internal.shift = None
                plan, sensed = controller.preview_internal_forces(self.contacts, self.internal, self.contact_supports,
                                                                  self.sensed_wrenches)
                control.begin_blend(sensed, plan.reference)
            self.internal.shift = control.shift(size)
            self.internal.correction = control.correction(size)
        command = controller.compute(levels, posture_reference, self.contacts, self.internal, reuse_model,
                                     self.contact_supports, self.sensed_wrenches, guarded=self.guarded)
        if control is not None:
            control.update(command)
        return command

    def condition_numbers(self, command: TorqueCommand) -> dict[str, float]:
        """κ of each task's level (Eq 45) from a command computed for this primitive."""
        result = dict(self._unit_kappas)  # the residual posture's stays 1
        names = self._level_names
        for index, kappa in zip(self.active_levels, command.condition_numbers):
            for name in names[index]:
                result[name] = kappa
        return result
