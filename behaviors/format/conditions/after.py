"""``after``: a time spent in the state."""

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
class After(Condition):
    """At least ``seconds`` spent in the state."""

    KEY = "after"
    SCHEMA = described(ref("number"), "Seconds spent in the state.")

    seconds: float
    span: Span

    @classmethod
    def parse(cls, reader: ConditionReader, value: YNode, span: Span) -> After | None:
        seconds = reader.number(value, "after", 0.0)
        return None if seconds is None else cls(seconds, span)

    def holds(self, context: ConditionContext) -> bool:
        return context.time_in_state >= self.seconds

    def describe(self, nested: bool = False) -> str:
        return f"after {self.seconds:g} s"
