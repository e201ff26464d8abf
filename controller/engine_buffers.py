"""What the whole-body controller keeps between ticks: per contact set, its layout, its
``ContactWork`` (the geometry and operators of the last model tick at which it was active) and its
internal-force labels; per contact set and level shape, a solve buffer (``engine_tick.solve_work``)
and the stack its levels are copied into. Each is made on first use and kept: a tick allocates
none of them.
"""

from __future__ import annotations

import weakref
from dataclasses import dataclass, field

import numpy as np

from wbosc.controller.contact_space import ContactLayout, contact_layout, contact_work, work_geometry
from wbosc.controller.engine_tick import solve_work
from wbosc.controller.internal_forces import internal_force_labels
from wbosc.controller.robot_description import ContactSurface, RobotDescriptionError
from wbosc.controller.robot_model import RobotModel
from wbosc.controller.stack_layout import LevelStack, StackArrays, stack_arrays, stack_into
from wbosc.controller.task_level import TaskLevel
from wbosc.controller.work_arrays import WorkArrays


@dataclass
class ContactSet:
    """What the controller keeps per contact set: its layout, its ``ContactWork`` (geometry and
    operators of the last model tick at which it was active), the geometry's views and its solve
    buffers by level shape."""

    layout: ContactLayout
    work: WorkArrays
    labels: tuple[str, ...]
    no_correction: np.ndarray  # zeros, one per internal-force row
    solves: dict[tuple, Solve] = field(default_factory=dict)  # by level names, rows and force control
    by_stack: weakref.WeakKeyDictionary = field(default_factory=weakref.WeakKeyDictionary)  # LevelStack -> Solve

    def __post_init__(self) -> None:
        self.geometry = work_geometry(self.layout, self.work)
        k = len(self.layout.contacts)
        #: a request of no internal force and no CoP target, for calls that solve nothing (its
        #: array types are those of every request: one compilation of ``engine_tick``)
        self.no_request = (self.no_correction, self.no_correction, np.zeros((k, 2)), np.zeros(k, dtype=np.bool_))


@dataclass
class Solve:
    """A solve buffer and, for levels given as a list, the stack they are copied into; ``stamp``:
    the model tick whose contact operators its level operators were computed from (None: not yet)."""

    work: WorkArrays
    stack: WorkArrays
    stamp: int | None = None


def new_contact_set(robot: RobotModel, key: tuple[str, ...], surfaces: list[ContactSurface]) -> ContactSet:
    """The buffers of the contact set ``key`` (its ``surfaces``, in order); a set naming a contact
    twice is refused: two copies of a contact have no distance between them, so no internal force
    and no Λ_s."""
    twice = sorted({name for name in key if key.count(name) > 1})
    if twice:
        raise RobotDescriptionError(f"contact set {list(key)} lists {', '.join(map(repr, twice))} twice; "
                                    "name each contact once")
    layout = contact_layout(robot, surfaces)
    work = contact_work(layout, robot.nv, robot.robot.friction_coefficient)
    labels = internal_force_labels(layout.contacts)
    return ContactSet(layout, work, labels, np.zeros(len(labels)))


def solve_for(contact: ContactSet, levels: list[TaskLevel], nv: int, stack: LevelStack | None = None) -> Solve:
    """The solve buffer of these levels on ``contact``, by their names, rows and force control
    (a one-sided level reduced to some rows is named after them: its operators are its own),
    or by the ``stack`` they are kept in."""
    found = contact.by_stack.get(stack) if stack is not None else None
    if found is not None:
        return found
    key = tuple((level.name, level.jacobian.shape[0], level.force_control) for level in levels)
    found = contact.solves.get(key)
    if found is None:
        rows, force = [entry[1] for entry in key], [entry[2] for entry in key]
        found = contact.solves[key] = Solve(solve_work(contact.layout, rows, len(contact.labels), nv),
                                            stack_arrays(rows, force, nv))
    if stack is not None:
        contact.by_stack[stack] = found
    return found


def filled_stack(solve: Solve, levels: list[TaskLevel]) -> WorkArrays:
    """The solve's own stack with the rows of ``levels`` copied in."""
    stack_into(levels, solve.stack.views[StackArrays])
    return solve.stack
