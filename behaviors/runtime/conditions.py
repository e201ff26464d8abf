"""Evaluation of transition conditions (structured data, never code) against the live run."""

from __future__ import annotations

from dataclasses import dataclass, field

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
    walk_conditions,
)
from wbosc.primitives.action_primitive import ActionPrimitive


@dataclass
class ConditionContext:
    """What conditions read: the state's clock, its primitive and the latest measurements."""

    time_in_state: float
    primitive: ActionPrimitive
    condition_numbers: dict[str, float]
    contact_forces: dict[str, float]  # measured contact force magnitude per contact (N)
    events: set[str]
    fallen: bool
    goals_settle_at: dict[str, float] = field(default_factory=dict)  # per task, time in state
    infeasible_since: dict[tuple[str, float], float] = field(default_factory=dict)
    contact_force_since: dict[ContactForce, float] = field(default_factory=dict)


def track_durations(condition: Condition, context: ConditionContext) -> None:
    """Track, per (task, threshold), since when κ has stayed above the threshold, and per contact
    force condition since when its threshold has held (conditions with ``for:``)."""
    for node in walk_conditions(condition):
        if isinstance(node, Infeasible):
            key = (node.task, node.condition)
            if context.condition_numbers.get(node.task, 1.0) > node.condition:
                context.infeasible_since.setdefault(key, context.time_in_state)
            else:
                context.infeasible_since.pop(key, None)
        elif isinstance(node, ContactForce):
            if _force_within(node, context):
                context.contact_force_since.setdefault(node, context.time_in_state)
            else:
                context.contact_force_since.pop(node, None)


def _force_within(condition: ContactForce, context: ConditionContext) -> bool:
    force = context.contact_forces.get(condition.contact, 0.0)
    if condition.above is not None and not force > condition.above:
        return False
    return condition.below is None or force < condition.below


def holds(condition: Condition, context: ConditionContext) -> bool:
    """True when ``condition`` is satisfied now."""
    if isinstance(condition, Converged):
        # A moving goal (ramp) converges only once it has arrived: error alone would say
        # "converged" at the start of a ramp, which begins at the current value.
        if context.time_in_state < context.goals_settle_at.get(condition.task, 0.0):
            return False
        task = context.primitive.task(condition.task)
        if task.error_norm >= condition.error:
            return False
        return condition.speed is None or task.speed < condition.speed
    if isinstance(condition, After):
        return context.time_in_state >= condition.seconds
    if isinstance(condition, Infeasible):
        since = context.infeasible_since.get((condition.task, condition.condition))
        return since is not None and context.time_in_state - since >= condition.duration
    if isinstance(condition, ContactForce):
        if condition.duration <= 0:
            return _force_within(condition, context)
        since = context.contact_force_since.get(condition)
        return since is not None and context.time_in_state - since >= condition.duration
    if isinstance(condition, Event):
        return condition.name in context.events
    if isinstance(condition, Fallen):
        return context.fallen == condition.value
    if isinstance(condition, AllOf):
        return all(holds(sub, context) for sub in condition.conditions)
    if isinstance(condition, AnyOf):
        return any(holds(sub, context) for sub in condition.conditions)
    if isinstance(condition, Not):
        return not holds(condition.condition, context)
    raise TypeError(f"unknown condition {type(condition).__name__}")


def describe(condition: Condition, nested: bool = False) -> str:
    """Short human-readable cause for the transition log.

    An ``all`` / ``any`` of several conditions inside another ``all`` / ``any`` is bracketed
    (``(after 1.5 s and gaze converged) or event 'next'``), as is the argument of ``not``."""
    if isinstance(condition, Converged):
        return f"{condition.task} converged"
    if isinstance(condition, After):
        return f"after {condition.seconds:g} s"
    if isinstance(condition, Infeasible):
        return f"{condition.task} infeasible (κ > {condition.condition:g} for {condition.duration:g} s)"
    if isinstance(condition, ContactForce):
        bounds = [f"> {condition.above:g} N" if condition.above is not None else "",
                  f"< {condition.below:g} N" if condition.below is not None else ""]
        held = f" for {condition.duration:g} s" if condition.duration > 0 else ""
        return f"{condition.contact} force {' and '.join(b for b in bounds if b)}{held}"
    if isinstance(condition, Event):
        return f"event '{condition.name}'"
    if isinstance(condition, Fallen):
        return "fallen" if condition.value else "not fallen"
    if isinstance(condition, (AllOf, AnyOf)):
        if len(condition.conditions) == 1:
            return describe(condition.conditions[0], nested)
        text = (" and " if isinstance(condition, AllOf) else " or ").join(
            describe(c, nested=True) for c in condition.conditions)
        return f"({text})" if nested else text
    if isinstance(condition, Not):
        return f"not ({describe(condition.condition)})"
    return type(condition).__name__
