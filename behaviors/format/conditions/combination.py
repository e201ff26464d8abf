"""What ``all`` and ``any`` share: a non-empty list of conditions, joined by a word in the log."""

from __future__ import annotations

from typing import TYPE_CHECKING, ClassVar

from wbosc.behaviors.format.condition import Condition
from wbosc.controller.problems import Span
from wbosc.controller.yaml_source import YNode

if TYPE_CHECKING:
    from wbosc.behaviors.format.loading.transitions import ConditionReader


class Combination(Condition):
    """Base of ``all`` / ``any`` (not a condition itself: no ``KEY``). Subclasses are dataclasses
    with fields ``conditions`` and ``span`` and set ``WORD``, which joins the parts in the log."""

    WORD: ClassVar[str]
    conditions: tuple[Condition, ...]

    if TYPE_CHECKING:  # the dataclass subclasses generate it
        def __init__(self, conditions: tuple[Condition, ...], span: Span) -> None: ...

    @classmethod
    def parse(cls, reader: ConditionReader, value: YNode, span: Span) -> Combination | None:
        conditions = reader.conditions(value, cls.KEY)
        return None if conditions is None else cls(conditions, span)

    def describe(self, nested: bool = False) -> str:
        """``a and b`` / ``a or b``; bracketed inside another combination; one item: that item."""
        if len(self.conditions) == 1:
            return self.conditions[0].describe(nested)
        text = f" {self.WORD} ".join(c.describe(nested=True) for c in self.conditions)
        return f"({text})" if nested else text

    def children(self) -> tuple[Condition, ...]:
        return self.conditions
