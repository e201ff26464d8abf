"""Transitions, their conditions and state references (targets, ``on_timeout``, ``initial_state``, ``terminal``)."""

from __future__ import annotations

from wbosc.behaviors.format import schema as fmt
from wbosc.behaviors.format.loading.context import Context
from wbosc.behaviors.format.loading.nodes import boolean, check_keys, mapping, require, sequence, string
from wbosc.behaviors.format.loading.parameters import number
from wbosc.behaviors.format.skill import (
    After,
    AllOf,
    AnyOf,
    Condition,
    ContactForce,
    Converged,
    Event,
    Fallen,
    Infeasible,
    Not,
    TransitionSpec,
)
from wbosc.controller.problems import one_of, unknown_name_hint
from wbosc.controller.yaml_source import YNode, YScalar, kind


def state_ref(ctx: Context, node: YNode | None, state_names: list[str], what: str) -> str | None:
    """A state that can be entered (exists, not abstract)."""
    target = string(ctx, node, what)
    if target is None:
        return None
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
    when = _condition(ctx, body.get("when"), tasks, f"{what}: when")
    confirm = boolean(ctx, body.get("confirm"), f"{what}: confirm")
    if target is None or when is None:
        return None
    return TransitionSpec(target, when, confirm, body.span)


def _condition(ctx: Context, node: YNode | None, tasks: list[str], what: str) -> Condition | None:
    body = mapping(ctx, node, what)
    if body is None:
        return None
    if len(body.items) != 1:
        if not body.items:
            ctx.err(body, f"{what}: empty condition", one_of(fmt.CONDITION_KEYS))
        else:
            ctx.err(body, f"{what}: a condition has exactly one key, got {', '.join(body.items)}",
                    "combine conditions with all: [...] or any: [...]")
        return None
    key, (key_node, value) = next(iter(body.items.items()))
    span = body.span
    if key not in fmt.CONDITION_KEYS:
        ctx.err(key_node, f"unknown condition '{key}'", unknown_name_hint(key, fmt.CONDITION_KEYS))
        return None
    if key == "after":
        seconds = number(ctx, value, "after", 0.0)
        return None if seconds is None else After(seconds, span)
    if key == "event":
        name = string(ctx, value, "event")
        return None if name is None else Event(name, span)
    if key == "fallen":
        if not (isinstance(value, YScalar) and isinstance(value.value, bool)):
            ctx.err(value, f"fallen: expected true or false, got {kind(value)}")
            return None
        return Fallen(value.value, span)
    if key in ("all", "any"):
        items = sequence(ctx, value, key)
        if items is None:
            return None
        if not items.items:
            ctx.err(items, f"{key}: list at least one condition")
            return None
        subs = [_condition(ctx, item, tasks, f"{key}[{i}]") for i, item in enumerate(items.items)]
        if any(s is None for s in subs):
            return None
        return (AllOf if key == "all" else AnyOf)(tuple(subs), span)  # type: ignore[arg-type]
    if key == "not":
        sub = _condition(ctx, value, tasks, "not")
        return None if sub is None else Not(sub, span)
    args = mapping(ctx, value, key)
    if args is None:
        return None
    if key == "converged":
        check_keys(ctx, args, fmt.CONVERGED_KEYS, "converged")
        if not require(ctx, args, ("task", "error"), "converged"):
            return None
        task = _task_ref(ctx, args.get("task"), tasks, "converged")
        error = number(ctx, args.get("error"), "converged error", 0.0)
        speed = number(ctx, args.get("speed"), "converged speed", 0.0) if "speed" in args else None
        if task is None or error is None or ("speed" in args and speed is None):
            return None
        return Converged(task, error, speed, span)
    if key == "infeasible":
        check_keys(ctx, args, fmt.INFEASIBLE_KEYS, "infeasible")
        if not require(ctx, args, ("task", "condition"), "infeasible"):
            return None
        task = _task_ref(ctx, args.get("task"), tasks, "infeasible")
        threshold = number(ctx, args.get("condition"), "infeasible condition", 1.0)
        duration = number(ctx, args.get("for"), "infeasible for", 0.0) if "for" in args else 0.0
        if task is None or threshold is None or duration is None:
            return None
        return Infeasible(task, threshold, duration, span)
    # contact_force
    check_keys(ctx, args, fmt.CONTACT_FORCE_KEYS, "contact_force")
    if not require(ctx, args, ("contact",), "contact_force"):
        return None
    contact = string(ctx, args.get("contact"), "contact_force contact")
    if contact is not None and ctx.robot is not None and contact not in ctx.robot.contacts:
        ctx.err(args.get("contact"), f"contact_force: unknown contact '{contact}'",
                unknown_name_hint(contact, ctx.robot.contacts))
        contact = None
    if "above" not in args and "below" not in args:
        ctx.err(args, "contact_force: give `above: N` and/or `below: N`")
        return None
    above = number(ctx, args.get("above"), "contact_force above") if "above" in args else None
    below = number(ctx, args.get("below"), "contact_force below") if "below" in args else None
    duration = number(ctx, args.get("for"), "contact_force for", 0.0) if "for" in args else 0.0
    if contact is None or ("above" in args and above is None) or ("below" in args and below is None) \
            or duration is None:
        return None
    return ContactForce(contact, above, below, span, duration)


def _task_ref(ctx: Context, node: YNode | None, tasks: list[str], what: str) -> str | None:
    name = string(ctx, node, f"{what} task")
    if name is not None and name not in tasks:
        ctx.err(node, f"{what}: no task '{name}' in this state", unknown_name_hint(name, tasks))
        return None
    return name
