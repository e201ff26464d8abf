"""``all``: every condition of a list holds."""

from __future__ import annotations

from dataclasses import dataclass

from wbosc.behaviors.format.condition import Condition, ConditionContext
from wbosc.behaviors.format.conditions.combination import Combination
from wbosc.behaviors.format.schema_refs import ref
from wbosc.controller.problems import Span


@dataclass(frozen=True)
class AllOf(Combination):
    KEY = "all"
    WORD = "and"
    SCHEMA = {"type": "array", "items": ref("condition"), "minItems": 1,
              "description": "List of conditions that must all hold."}

    conditions: tuple[Condition, ...]
    span: Span

    def holds(self, context: ConditionContext) -> bool:
        return all(sub.holds(context) for sub in self.conditions)
