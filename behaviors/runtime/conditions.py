"""Transition conditions against the live run: the runner's entry points.

Each condition evaluates itself (its module in ``behaviors/format/conditions``); these functions
are what the runner, the GUI and the services call, whatever the condition.
"""

from __future__ import annotations

from wbosc.behaviors.format.condition import Condition, ConditionContext, walk_conditions

__all__ = ["ConditionContext", "describe", "holds", "track_durations", "walk_conditions"]


def track_durations(condition: Condition, context: ConditionContext) -> None:
    """Let ``condition`` and the conditions nested in it note since when their tests have held
    (conditions with ``for:``); call every tick, before :func:`holds`."""
    for node in walk_conditions(condition):
        node.track(context)


def holds(condition: Condition, context: ConditionContext) -> bool:
    """True when ``condition`` is satisfied now."""
    return condition.holds(context)


def describe(condition: Condition, nested: bool = False) -> str:
    """Short human-readable cause for the transition log.

    An ``all`` / ``any`` of several conditions inside another ``all`` / ``any`` is bracketed
    (``(after 1.5 s and gaze converged) or event 'next'``), as is the argument of ``not``."""
    return condition.describe(nested)
