"""``converged``: a task has reached its goal (error norm, and optionally speed norm, below tolerances)."""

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
class Converged(Condition):
    """Task ``task``'s error norm below ``error`` and (if given) its speed norm below ``speed``."""

    KEY = "converged"
    SCHEMA = {
        "type": "object",
        "properties": {
            "task": described({"type": "string"}, "Task name in this state."),
            "error": described(ref("number"), "Error norm tolerance."),
            "speed": described(ref("number"), "Speed norm tolerance."),
        },
        "required": ["task", "error"],
        "additionalProperties": False,
        "description": "{task, error, speed?}: task error norm (and speed norm) below tolerances.",
    }

    task: str
    error: float
    speed: float | None
    span: Span

    @classmethod
    def parse(cls, reader: ConditionReader, value: YNode, span: Span) -> Converged | None:
        args = reader.arguments(value, cls)
        if args is None:
            return None
        task = reader.task(args.get("task"), "converged")
        error = reader.number(args.get("error"), "converged error", 0.0)
        speed = reader.number(args.get("speed"), "converged speed", 0.0) if "speed" in args else None
        if task is None or error is None or ("speed" in args and speed is None):
            return None
        return cls(task, error, speed, span)

    def holds(self, context: ConditionContext) -> bool:
        # A moving goal (ramp) converges only once it has arrived: error alone would say
        # "converged" at the start of a ramp, which begins at the current value.
        if context.time_in_state < context.goals_settle_at.get(self.task, 0.0):
            return False
        task = context.primitive.task(self.task)
        if task.error_norm >= self.error:
            return False
        return self.speed is None or task.speed < self.speed

    def describe(self, nested: bool = False) -> str:
        return f"{self.task} converged"
