"""What the object and frame references share: ``{KEY: NAME, offset: [x, y, z], follow: bool}``.

Without ``follow`` (or with ``follow: false``) the reference is read once, when the state is
entered, after the model is updated to the plant's state: the goal is then fixed for the state.
With ``follow: true`` it is read again every tick (the goal moves with the frame or object; no
feedforward velocity). As a trajectory's end point a reference is always read at state entry.
"""

from __future__ import annotations

from abc import abstractmethod
from collections.abc import Callable
from typing import TYPE_CHECKING

import numpy as np

from wbosc.behaviors.format.goal_kind import GoalKind, GoalSource, GoalTrack, static_track
from wbosc.behaviors.format.loading.nodes import is_number
from wbosc.behaviors.format.schema_refs import described, ref
from wbosc.controller.problems import Span
from wbosc.controller.yaml_source import YMap, YNode

if TYPE_CHECKING:
    from wbosc.behaviors.format.loading.goals import GoalReader

OFFSET_KEY = "offset"
FOLLOW_KEY = "follow"


class Reference(GoalKind):
    """Base of the references (not a goal kind itself: no ``KEY``): the position of a named thing
    plus ``offset`` (world axes), read at state entry or (``follow``) every tick. Subclasses are
    dataclasses with fields (the name, named ``KEY``), ``offset``, ``span`` and ``follow``, say in
    :meth:`known` which names they accept and in :meth:`endpoint` how the position is read."""

    offset: tuple[float, float, float] | None
    follow: bool

    if TYPE_CHECKING:  # the dataclass subclasses generate it
        def __init__(self, name: str, offset: tuple[float, float, float] | None, span: Span,
                     follow: bool = False) -> None: ...

    @classmethod
    def parse(cls, reader: GoalReader, node: YNode) -> Reference | None:
        assert isinstance(node, YMap)  # the loader gives a keyed kind the mapping holding its key
        reader.check_keys(node, {cls.KEY, OFFSET_KEY, FOLLOW_KEY}, "goal")
        name_node = node.items[cls.KEY][1]
        target = reader.name(name_node, f"goal {cls.KEY}")
        offset = None
        if OFFSET_KEY in node:
            offset = _offset(reader, node.items[OFFSET_KEY][1])
            if offset is None:
                return None
        follow = _follow(reader, node.items[FOLLOW_KEY][1]) if FOLLOW_KEY in node else False
        if target is None or follow is None or not cls.known(reader, target, name_node):
            return None
        return cls(target, offset, node.span, follow)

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
                FOLLOW_KEY: {"anyOf": [{"type": "boolean"}, ref("parameter")],
                             "description": "true: read every tick (the goal follows it); false (default): "
                                            "read once at state entry."},
            },
            "required": [cls.KEY],
            "additionalProperties": False,
        }

    @abstractmethod
    def endpoint(self, source: GoalSource) -> Callable[[], np.ndarray]:
        """A reader of the reference's current position (plus offset) as a goal vector."""

    def track(self, source: GoalSource) -> GoalTrack:
        """Read once now, or (``follow``) a reader sampled every tick. A followed goal counts as
        settled from entry (``converged`` judges it on its error), and has no feedforward."""
        read = self.endpoint(source)
        if not self.follow:
            return static_track(read())
        zero = np.zeros_like(read())
        return GoalTrack(lambda t: (read(), zero, zero), moving=True)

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


def _follow(reader: GoalReader, node: YNode) -> bool | None:
    """``true`` or ``false`` (or a ``$parameter`` holding one); None once reported. Not inside a
    trajectory, whose end points are read at state entry."""
    resolved, follow = reader.resolve(node)
    if not resolved:
        return None
    if not isinstance(follow, bool):
        reader.error(node, f"follow: expected true or false, got {follow!r}", reader.parameter_hint(node))
        return None
    if follow and reader.in_trajectory:
        reader.error(node, "follow: a trajectory's end points are read once, at state entry",
                     "to follow a frame or object, give it as the whole goal: {frame: NAME, follow: true}")
        return None
    return follow
