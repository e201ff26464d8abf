"""``expect:``: each leaf checked against the skill it belongs to and turned into an :class:`Expectation`.

States, tasks, contacts and internal-force labels must be ones the skill has (with did-you-mean
hints), bounds are numbers (``$parameters`` allowed), counts are integers, and a ``metrics:`` path
must start at a figure ``metrics.json`` has (and never at a timing figure). Runs after the states
are built (:mod:`wbosc.behaviors.format.loading.skill_file`).
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from typing import cast

from wbosc.behaviors.format.expectations import (
    AT_LEAST,
    AT_MOST,
    CONTACT_BOUND_KEYS,
    ENTERED,
    EQUAL,
    EXPECT_KEYS,
    FORCE_BOUND_KEYS,
    FORCES_IN_STATE,
    METRIC_BOUND_KEYS,
    METRIC_FIGURES,
    NOT_ENTERED,
    NOT_EQUAL,
    STATE_EXPECT_KEYS,
    TASK_BOUND_KEYS,
    TASKS_IN_STATE,
    TIMING_FIGURES,
    Expectation,
)
from wbosc.behaviors.format.loading.context import BAD, Context
from wbosc.behaviors.format.loading.nodes import boolean, check_keys, is_number, mapping
from wbosc.behaviors.format.loading.parameters import number, resolve
from wbosc.behaviors.format.skill import StateSpec
from wbosc.controller.internal_forces import internal_force_labels
from wbosc.controller.problems import one_of, unknown_name_hint
from wbosc.controller.yaml_source import YMap, YNode, YScalar, kind


def load_expectations(ctx: Context, node: YNode | None, states: Mapping[str, StateSpec]) -> tuple[Expectation, ...]:
    """The expectations of ``expect:`` (``()`` when absent); problems go to ``ctx``."""
    block = mapping(ctx, node, "expect")
    if block is None:
        return ()
    if not block.items:
        ctx.err(block, "expect: state at least one expectation", "e.g. `expect: {fell: false, final_state: done}`")
    check_keys(ctx, block, EXPECT_KEYS, "expect")
    reader = _Reader(ctx, {name: spec for name, spec in states.items() if not spec.abstract})
    for key, (_, value) in block.items.items():
        handler = reader.handlers.get(key)
        if handler is not None:
            handler(key, value)
    return tuple(reader.found)


class _Reader:
    """Reads the block's entries into :attr:`found`, checking names against the skill's states."""

    def __init__(self, ctx: Context, states: Mapping[str, StateSpec]) -> None:
        self.ctx = ctx
        self.states = states
        self.found: list[Expectation] = []
        self.handlers = {
            "completed": self._flag, "fell": self._flag, "safe_mode": self._flag,
            "final_state": self._final_state, "states": self._states, "tasks": self._tasks,
            "contacts": self._contacts, "internal_forces": self._internal_forces,
            "saturated_ticks": self._count, "joint_limit_hits": self._count, "metrics": self._metrics,
        }

    def _add(self, key: str, figure: tuple, relation: str, bound: object, node: YNode) -> None:
        self.found.append(Expectation(key, figure, relation, bound, node.span))

    # -- whole-run outcomes ---------------------------------------------------------------------
    def _flag(self, key: str, node: YNode) -> None:
        if not (isinstance(node, YScalar) and isinstance(node.value, bool)):
            boolean(self.ctx, node, f"expect: {key}")  # reports the wrong type
            return
        if key == "safe_mode":  # safety.reason is null when the monitor never tripped
            self._add(key, ("safety", "reason"), NOT_EQUAL if node.value else EQUAL, None, node)
        else:
            self._add(key, (key,), EQUAL, node.value, node)

    def _final_state(self, key: str, node: YNode) -> None:
        name = self._state_name(node, "expect: final_state")
        if name is not None:
            self._add(key, ("final_state",), EQUAL, name, node)

    def _count(self, key: str, node: YNode) -> None:
        bound = self._integer(node, f"expect: {key}")
        if bound is not None:
            self._add(key, (key,), AT_MOST, bound, node)

    # -- per state, task, contact, internal force -------------------------------------------------
    def _states(self, key: str, node: YNode) -> None:
        entries = mapping(self.ctx, node, "expect: states")
        for name, (name_node, value) in entries.items.items() if entries else ():
            if self._state_name(name_node, "expect: states") is None:
                continue
            where = f"expect: states: {name}"
            if isinstance(value, YScalar) and isinstance(value.value, bool):
                self._add(f"states.{name}", ("states", name), ENTERED if value.value else NOT_ENTERED, None, value)
                continue
            details = mapping(self.ctx, value, f"{where}: expected true, false or a mapping (by, tasks)")
            if details is None:
                continue
            check_keys(self.ctx, details, STATE_EXPECT_KEYS, where)
            by = details.get("by")
            time = number(self.ctx, by, f"{where}: by", minimum=0.0) if by is not None else None
            self._add(f"states.{name}.by" if by is not None else f"states.{name}", ("states", name), ENTERED,
                      time, by if by is not None else name_node)
            tasks = mapping(self.ctx, details.get("tasks"), f"{where}: tasks")
            known = _task_names([self.states[name]])
            for task, (task_node, bounds) in tasks.items.items() if tasks else ():
                if self._known(task_node, task, known, f"{where}: tasks", f"a task of state '{name}'"):
                    self._bounds(f"states.{name}.tasks.{task}", (TASKS_IN_STATE, name, task), bounds,
                                 TASK_BOUND_KEYS, f"{where}: tasks: {task}")
            forces = mapping(self.ctx, details.get("internal_forces"), f"{where}: internal_forces")
            labels = self._force_labels([self.states[name]])
            for label, (label_node, bounds) in forces.items.items() if forces and labels is not None else ():
                if self._known(label_node, label, cast("set[str]", labels), f"{where}: internal_forces",
                               f"an internal force of state '{name}'"):
                    self._bounds(f"states.{name}.internal_forces.{label}", (FORCES_IN_STATE, name, label), bounds,
                                 FORCE_BOUND_KEYS, f"{where}: internal_forces: {label}")

    def _tasks(self, key: str, node: YNode) -> None:
        self._named_bounds(key, node, _task_names(self.states.values()), TASK_BOUND_KEYS, "a task of the skill")

    def _contacts(self, key: str, node: YNode) -> None:
        used = {contact for spec in self.states.values() for contact in spec.contacts}
        self._named_bounds(key, node, used, CONTACT_BOUND_KEYS, "a contact of a state", integers=True)

    def _internal_forces(self, key: str, node: YNode) -> None:
        labels = self._force_labels(self.states.values())
        if labels is not None:
            self._named_bounds(key, node, labels, FORCE_BOUND_KEYS, "an internal force of a state's contact set")

    def _force_labels(self, states: Iterable[StateSpec]) -> set[str] | None:
        """The internal-force labels of these states' contact sets (None: the robot did not load,
        which is reported already)."""
        robot = self.ctx.robot
        if robot is None:
            return None
        contacts = robot.description.contacts
        labels: set[str] = set()
        for spec in states:
            labels.update(internal_force_labels(tuple(contacts[c] for c in spec.contacts if c in contacts)))
        return labels

    def _named_bounds(self, key: str, node: YNode, known: set[str], bound_keys: Mapping[str, str], what: str,
                      integers: bool = False) -> None:
        entries = mapping(self.ctx, node, f"expect: {key}")
        for name, (name_node, bounds) in entries.items.items() if entries else ():
            if self._known(name_node, name, known, f"expect: {key}", what):
                self._bounds(f"{key}.{name}", (key, name), bounds, bound_keys, f"expect: {key}: {name}", integers)

    def _bounds(self, key: str, figure: tuple, node: YNode, bound_keys: Mapping[str, str], where: str,
                integers: bool = False) -> None:
        """``{err_max: 0.01, ...}``: one upper bound per key."""
        bounds = mapping(self.ctx, node, where)
        if bounds is None:
            return
        if not bounds.items:
            self.ctx.err(bounds, f"{where}: give at least one bound", one_of(bound_keys))
        check_keys(self.ctx, bounds, bound_keys, where)
        for bound_key, (_, value) in bounds.items.items():
            if bound_key not in bound_keys:
                continue
            what = f"{where}: {bound_key}"
            bound = self._integer(value, what) if integers else number(self.ctx, value, what, minimum=0.0)
            if bound is not None:
                self._add(f"{key}.{bound_key}", (*figure, bound_key), AT_MOST, bound, value)

    # -- any figure of metrics.json -------------------------------------------------------------
    def _metrics(self, key: str, node: YNode) -> None:
        entries = mapping(self.ctx, node, "expect: metrics")
        for path, (path_node, value) in entries.items.items() if entries else ():
            figure = self._figure(path_node, path)
            if figure is None:
                continue
            where = f"expect: metrics: {path}"
            if isinstance(value, YMap):
                if not value.items:
                    self.ctx.err(value, f"{where}: give max, min or both", one_of(METRIC_BOUND_KEYS))
                check_keys(self.ctx, value, METRIC_BOUND_KEYS, where)
                for bound_key, (_, bound_node) in value.items.items():
                    bound = number(self.ctx, bound_node, f"{where}: {bound_key}") if bound_key in METRIC_BOUND_KEYS \
                        else None
                    if bound is not None:
                        self._add(path, figure, AT_MOST if bound_key == "max" else AT_LEAST,
                                  bound, bound_node)
                continue
            exact = resolve(self.ctx, value)
            if exact is BAD:
                continue
            if isinstance(exact, (list, dict)):
                self.ctx.err(value, f"{where}: expected a number, a string, true/false, null or {{max, min}}, "
                                    f"got {kind(value)}")
                continue
            self._add(path, figure, EQUAL, float(exact) if is_number(exact) else exact, value)

    def _figure(self, node: YScalar, path: str) -> tuple[str | int, ...] | None:
        parts = path.split(".")
        if parts[0] in TIMING_FIGURES:
            self.ctx.err(node, f"expect: metrics: '{path}' is a timing figure: it measures the machine, not the "
                               "skill, and cannot be expected")
            return None
        if parts[0] not in METRIC_FIGURES or not all(parts):
            self.ctx.err(node, f"expect: metrics: '{path}' is not a figure of metrics.json",
                         unknown_name_hint(parts[0], METRIC_FIGURES))
            return None
        return tuple(int(part) if part.isdigit() else part for part in parts)

    # -- names and numbers ------------------------------------------------------------------------
    def _state_name(self, node: YNode, what: str) -> str | None:
        if not (isinstance(node, YScalar) and isinstance(node.value, str) and node.value):
            self.ctx.err(node, f"{what}: expected a state name, got {kind(node)}")
            return None
        if node.value not in self.states:
            self.ctx.err(node, f"{what}: unknown state '{node.value}'", unknown_name_hint(node.value, self.states))
            return None
        return node.value

    def _known(self, node: YScalar, name: str, known: set[str], where: str, what: str) -> bool:
        if name in known:
            return True
        self.ctx.err(node, f"{where}: '{name}' is not {what}", unknown_name_hint(name, known))
        return False

    def _integer(self, node: YNode, what: str) -> int | None:
        value = number(self.ctx, node, what, minimum=0.0)
        if value is None:
            return None
        if not value.is_integer():
            self.ctx.err(node, f"{what}: expected a whole number of ticks, got {value:g}")
            return None
        return int(value)


def _task_names(states: Iterable[StateSpec]) -> set[str]:
    """Names of the tasks (and residual postures) of ``states``."""
    return {task.name for spec in states for task in (*spec.tasks, *([spec.posture] if spec.posture else []))}
