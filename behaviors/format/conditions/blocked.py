"""``blocked``: a task stopped converging because joints it needs are at their stops or effort limits."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

from wbosc.behaviors.format.condition import Condition, ConditionContext
from wbosc.behaviors.format.schema_refs import described, ref
from wbosc.controller.problems import Span
from wbosc.controller.yaml_source import YNode

if TYPE_CHECKING:
    from wbosc.behaviors.format.loading.transitions import ConditionReader


@dataclass(frozen=True)
class Blocked(Condition):
    """Task ``task`` blocked (its error not decreasing while a joint with a significant column in
    its Jacobian sits at a position stop or at its effort limit, see
    :mod:`wbosc.behaviors.runtime.blocked`) for ``duration`` seconds (the YAML key is ``for``)."""

    KEY = "blocked"
    SCHEMA = {
        "type": "object",
        "properties": {
            "task": described({"type": "string"}, "Task name in this state."),
            "for": described(ref("number"), "Seconds the task must have been blocked (default 0)."),
        },
        "required": ["task"],
        "additionalProperties": False,
        "description": "{task, for?}: the task stopped converging with joints it needs at their stops or "
                       "effort limits, for a time.",
    }

    task: str
    duration: float
    span: Span

    @classmethod
    def parse(cls, reader: ConditionReader, value: YNode, span: Span) -> Blocked | None:
        args = reader.arguments(value, cls)
        if args is None:
            return None
        task = reader.task(args.get("task"), "blocked")
        duration = reader.number(args.get("for"), "blocked for", 0.0) if "for" in args else 0.0
        if task is None or duration is None:
            return None
        return cls(task, duration, span)

    def _key(self) -> tuple[str, str]:
        """Conditions on one task share one clock, whatever their duration."""
        return (self.KEY, self.task)

    def track(self, context: ConditionContext) -> None:
        context.note(self._key(), self.task in context.blocked)

    def holds(self, context: ConditionContext) -> bool:
        return context.held_at_least(self._key(), self.duration)

    def describe(self, nested: bool = False) -> str:
        return f"{self.task} blocked (for {self.duration:g} s)"
