"""``infeasible``: a task the robot cannot achieve (its prioritized Jacobian near singular, Eq 45) for a time."""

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
class Infeasible(Condition):
    """Condition number (Eq 45) of task ``task``'s prioritized Jacobian above ``condition``
    for ``duration`` seconds (the YAML key is ``for``)."""

    KEY = "infeasible"
    SCHEMA = {
        "type": "object",
        "properties": {
            "task": described({"type": "string"}, "Task name in this state."),
            "condition": described(ref("number"), "Condition-number threshold (Eq 45)."),
            "for": described(ref("number"), "Seconds the threshold must be exceeded."),
        },
        "required": ["task", "condition"],
        "additionalProperties": False,
        "description": "{task, condition, for}: condition number of the task's prioritized Jacobian above "
                       "threshold for a time.",
    }

    task: str
    condition: float
    duration: float
    span: Span

    @classmethod
    def parse(cls, reader: ConditionReader, value: YNode, span: Span) -> Infeasible | None:
        args = reader.arguments(value, cls)
        if args is None:
            return None
        task = reader.task(args.get("task"), "infeasible")
        threshold = reader.number(args.get("condition"), "infeasible condition", 1.0)
        duration = reader.number(args.get("for"), "infeasible for", 0.0) if "for" in args else 0.0
        if task is None or threshold is None or duration is None:
            return None
        return cls(task, threshold, duration, span)

    def _key(self) -> tuple[str, str, float]:
        """Conditions on one task and threshold share one clock, whatever their duration."""
        return (self.KEY, self.task, self.condition)

    def track(self, context: ConditionContext) -> None:
        context.note(self._key(), context.condition_numbers.get(self.task, 1.0) > self.condition)

    def holds(self, context: ConditionContext) -> bool:
        return context.held_at_least(self._key(), self.duration)

    def describe(self, nested: bool = False) -> str:
        return f"{self.task} infeasible (κ > {self.condition:g} for {self.duration:g} s)"
