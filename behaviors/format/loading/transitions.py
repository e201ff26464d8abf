"""Transitions, their conditions and state references (targets, ``on_timeout``, ``initial_state``, ``terminal``).

The conditions themselves are modules of ``behaviors/format/conditions``, found by
:mod:`wbosc.behaviors.format.registry`; this module checks the one-key form, dispatches to the
condition's ``parse`` and gives it a :class:`ConditionReader`.
"""

from __future__ import annotations

from wbosc.behaviors.format import schema as fmt
from wbosc.behaviors.format.condition import Condition
from wbosc.behaviors.format.loading.context import Context
from wbosc.behaviors.format.loading.nodes import boolean, check_keys, mapping, require, sequence, string
from wbosc.behaviors.format.loading.parameters import number
from wbosc.behaviors.format.registry import CONDITIONS
from wbosc.behaviors.format.skill import TransitionSpec
from wbosc.controller.problems import Span, one_of, unknown_name_hint
from wbosc.controller.yaml_source import YMap, YNode, YScalar, YSeq, kind


def state_ref(ctx: Context, node: YNode | None, state_names: list[str], what: str) -> str | None:
    """A state that can be entered (exists, not abstract)."""
    target = string(ctx, node, what)
    if target is None:
        return None
    assert node is not None  # the name was read from it
    if target not in ctx.raw_states:
        ctx.err(node, f"{what}: unknown state '{target}'", unknown_name_hint(target, state_names))
        return None
    merged = ctx.merged.get(target)
    if merged is not None and merged.abstract:
        ctx.err(node, f"{what}: state '{target}' is abstract (a base only) and cannot be entered")
        return None
    return target


def transition(ctx: Context, node: YNode, state_names: list[str], tasks: list[str], what: str) -> TransitionSpec | None:
    body = mapping(ctx, node, what)
    if body is None:
        return None
    check_keys(ctx, body, fmt.TRANSITION_KEYS, "a transition")
    if not require(ctx, body, fmt.REQUIRED_TRANSITION, what):
        return None
    target = state_ref(ctx, body.get("to"), state_names, f"{what}: to")
    when = ConditionReader(ctx, tasks).condition(body.get("when"), f"{what}: when")
    confirm = boolean(ctx, body.get("confirm"), f"{what}: confirm")
    if target is None or when is None:
        return None
    return TransitionSpec(target, when, confirm, body.span)


class ConditionReader:
    """What a condition's ``parse`` reads YAML with, in one state (whose tasks it may name): typed
    reads that report what is wrong at the node (``file:line:col``, ``what`` leading the message)
    and return None after reporting."""

    def __init__(self, ctx: Context, tasks: list[str]) -> None:
        self._ctx, self._tasks = ctx, tasks

    def error(self, where: YNode | Span, message: str, hint: str = "") -> None:
        self._ctx.err(where, message, hint)

    def number(self, node: YNode | None, what: str, minimum: float | None = None) -> float | None:
        """A finite number or a scalar ``$parameter``, at least ``minimum``."""
        return number(self._ctx, node, what, minimum)

    def name(self, node: YNode | None, what: str) -> str | None:
        """A non-empty string."""
        return string(self._ctx, node, what)

    def boolean(self, node: YNode, what: str) -> bool | None:
        """``true`` or ``false``."""
        if isinstance(node, YScalar) and isinstance(node.value, bool):
            return node.value
        self._ctx.err(node, f"{what}: expected true or false, got {kind(node)}")
        return None

    def arguments(self, node: YNode, condition: type[Condition]) -> YMap | None:
        """The mapping a condition takes, with the keys of its schema's ``properties`` (unknown keys
        reported) and every key of its ``required`` present (else None)."""
        args = mapping(self._ctx, node, condition.KEY)
        if args is None:
            return None
        check_keys(self._ctx, args, condition.SCHEMA.get("properties", {}), condition.KEY)
        if not require(self._ctx, args, condition.SCHEMA.get("required", ()), condition.KEY):
            return None
        return args

    def task(self, node: YNode | None, what: str) -> str | None:
        """The name of a task of this state."""
        name = string(self._ctx, node, f"{what} task")
        if name is not None and name not in self._tasks:
            assert node is not None  # the name was read from it
            self._ctx.err(node, f"{what}: no task '{name}' in this state", unknown_name_hint(name, self._tasks))
            return None
        return name

    def contact(self, node: YNode | None, what: str) -> str | None:
        """The name of a contact of the robot."""
        contact = string(self._ctx, node, f"{what} contact")
        robot = self._ctx.robot
        if contact is not None and robot is not None and contact not in robot.contacts:
            assert node is not None  # the name was read from it
            self._ctx.err(node, f"{what}: unknown contact '{contact}'", unknown_name_hint(contact, robot.contacts))
            return None
        return contact

    def condition(self, node: YNode | None, what: str) -> Condition | None:
        """A nested condition: a mapping of exactly one key, a registered condition's."""
        body = mapping(self._ctx, node, what)
        if body is None:
            return None
        if len(body.items) != 1:
            if not body.items:
                self._ctx.err(body, f"{what}: empty condition", one_of(CONDITIONS))
            else:
                self._ctx.err(body, f"{what}: a condition has exactly one key, got {', '.join(body.items)}",
                              "combine conditions with all: [...] or any: [...]")
            return None
        key, (key_node, value) = next(iter(body.items.items()))
        if key not in CONDITIONS:
            self._ctx.err(key_node, f"unknown condition '{key}'", unknown_name_hint(key, CONDITIONS))
            return None
        return CONDITIONS[key].parse(self, value, body.span)

    def conditions(self, node: YNode, what: str) -> tuple[Condition, ...] | None:
        """A non-empty list of conditions."""
        items = sequence(self._ctx, node, what)
        if items is None:
            return None
        if not items.items:
            self._ctx.err(items, f"{what}: list at least one condition")
            return None
        subs = [self.condition(item, f"{what}[{i}]") for i, item in enumerate(items.items)]
        if any(sub is None for sub in subs):
            return None
        return tuple(sub for sub in subs if sub is not None)


def breakpoints(ctx: Context, node: YNode | None, tasks: list[str], what: str) -> tuple[Condition, ...]:
    """``pause_when:``: one condition or a list of them; each pauses a live run when it starts to hold."""
    if node is None:
        return ()
    reader = ConditionReader(ctx, tasks)
    if isinstance(node, YSeq):
        found = [reader.condition(item, f"{what}[{i}]") for i, item in enumerate(node.items)]
    else:
        found = [reader.condition(node, what)]
    return tuple(c for c in found if c is not None)
