"""``not``: a condition does not hold."""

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
class Not(Condition):
    KEY = "not"
    SCHEMA = described(ref("condition"), "Negation of a condition.")

    condition: Condition
    span: Span

    @classmethod
    def parse(cls, reader: ConditionReader, value: YNode, span: Span) -> Not | None:
        sub = reader.condition(value, "not")
        return None if sub is None else cls(sub, span)

    def holds(self, context: ConditionContext) -> bool:
        return not self.condition.holds(context)

    def describe(self, nested: bool = False) -> str:
        return f"not ({self.condition.describe()})"

    def children(self) -> tuple[Condition, ...]:
        return (self.condition,)
