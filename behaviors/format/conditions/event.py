"""``event``: an operator / teleop event received while in the state."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

from wbosc.behaviors.format.condition import Condition, ConditionContext
from wbosc.controller.problems import Span
from wbosc.controller.yaml_source import YNode

if TYPE_CHECKING:
    from wbosc.behaviors.format.loading.transitions import ConditionReader


@dataclass(frozen=True)
class Event(Condition):
    """An operator / teleop event named ``name`` was received while in the state."""

    KEY = "event"
    SCHEMA = {"type": "string", "minLength": 1, "description": "Name of an operator / teleop event."}

    name: str
    span: Span

    @classmethod
    def parse(cls, reader: ConditionReader, value: YNode, span: Span) -> Event | None:
        name = reader.name(value, "event")
        return None if name is None else cls(name, span)

    def holds(self, context: ConditionContext) -> bool:
        return self.name in context.events

    def describe(self, nested: bool = False) -> str:
        return f"event '{self.name}'"
