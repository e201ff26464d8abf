"""``fallen``: the robot has (or has not) fallen."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

from wbosc.behaviors.format.condition import Condition, ConditionContext
from wbosc.controller.problems import Span
from wbosc.controller.yaml_source import YNode

if TYPE_CHECKING:
    from wbosc.behaviors.format.loading.transitions import ConditionReader


@dataclass(frozen=True)
class Fallen(Condition):
    """The robot has fallen (``value`` True) / has not fallen (``value`` False)."""

    KEY = "fallen"
    SCHEMA = {"type": "boolean", "description": "true: the robot has fallen."}

    value: bool
    span: Span

    @classmethod
    def parse(cls, reader: ConditionReader, value: YNode, span: Span) -> Fallen | None:
        fallen = reader.boolean(value, "fallen")
        return None if fallen is None else cls(fallen, span)

    def holds(self, context: ConditionContext) -> bool:
        return context.fallen == self.value

    def describe(self, nested: bool = False) -> str:
        return "fallen" if self.value else "not fallen"
