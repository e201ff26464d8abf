"""What the object and frame references share: ``{KEY: NAME, offset: [x, y, z]}``, read at state entry."""

from __future__ import annotations

from abc import abstractmethod
from typing import TYPE_CHECKING

import numpy as np

from wbosc.behaviors.format.goal_kind import GoalKind
from wbosc.behaviors.format.loading.nodes import is_number
from wbosc.behaviors.format.schema_refs import described, ref
from wbosc.controller.problems import Span
from wbosc.controller.yaml_source import YMap, YNode

if TYPE_CHECKING:
    from wbosc.behaviors.format.loading.goals import GoalReader

OFFSET_KEY = "offset"


class Reference(GoalKind):
    """Base of the references (not a goal kind itself: no ``KEY``): the position of a named thing
    plus ``offset`` (world axes). Subclasses are dataclasses with fields (the name, named ``KEY``),
    ``offset`` and ``span``, and say in :meth:`known` which names they accept."""

    offset: tuple[float, float, float] | None

    if TYPE_CHECKING:  # the dataclass subclasses generate it
        def __init__(self, name: str, offset: tuple[float, float, float] | None, span: Span) -> None: ...

    @classmethod
    def parse(cls, reader: GoalReader, node: YNode) -> Reference | None:
        assert isinstance(node, YMap)  # the loader gives a keyed kind the mapping holding its key
        reader.check_keys(node, {cls.KEY, OFFSET_KEY}, "goal")
        name_node = node.items[cls.KEY][1]
        target = reader.name(name_node, f"goal {cls.KEY}")
        offset = None
        if OFFSET_KEY in node:
            offset = _offset(reader, node.items[OFFSET_KEY][1])
            if offset is None:
                return None
        if target is None or not cls.known(reader, target, name_node):
            return None
        return cls(target, offset, node.span)

    @classmethod
    @abstractmethod
    def known(cls, reader: GoalReader, name: str, node: YNode) -> bool:
        """Whether ``name`` names something the goal can refer to (else report it at ``node``)."""

    @classmethod
    def schema(cls, endpoint: dict, constant: dict) -> dict:
        return {
            "type": "object",
            "properties": {
                cls.KEY: described({"type": "string"}, cls.DESCRIPTION),
                OFFSET_KEY: {"anyOf": [ref("vector3"), ref("parameter")],
                             "description": "Offset [x, y, z] added to the reference (world axes)."},
            },
            "required": [cls.KEY],
            "additionalProperties": False,
        }

    def offset_vector(self) -> np.ndarray:
        return np.zeros(3) if self.offset is None else np.asarray(self.offset, dtype=float).reshape(3)


def _offset(reader: GoalReader, node: YNode) -> tuple[float, float, float] | None:
    """``[x, y, z]`` (numbers or a ``$parameter``); None once reported."""
    resolved, offset = reader.resolve(node)
    if not resolved:
        return None
    if not (isinstance(offset, list) and offset and all(is_number(v) for v in offset)):
        reader.error(node, "offset: expected a list of numbers")
        return None
    if len(offset) != 3:
        reader.error(node, f"offset: expected [x, y, z] (world axes), got {len(offset)} values",
                     reader.parameter_hint(node))
        return None
    return (float(offset[0]), float(offset[1]), float(offset[2]))
