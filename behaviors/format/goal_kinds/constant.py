"""The constant goal: the value itself (numbers, a list, a mapping, a keyword such as ``home``)."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from wbosc.behaviors.format.goal_kind import GoalKind, GoalSource, GoalTrack, static_track
from wbosc.behaviors.format.loading.nodes import is_number
from wbosc.controller.problems import Span
from wbosc.controller.yaml_source import YNode, kind

if TYPE_CHECKING:
    from wbosc.behaviors.format.loading.goals import GoalReader


@dataclass(frozen=True)
class ConstantGoal(GoalKind):
    """A fixed goal value: a number, a list of numbers, a mapping (``{joint: angle}``,
    ``{position: [...], rpy: [...]}``) or a keyword such as ``"home"``. ``parameter`` names the
    ``$parameter`` it came from, if any."""

    KEY = "constant"
    NOUN = "a constant"
    DESCRIPTION = "A fixed value, in the task type's shape (its CONFIG_SCHEMA goal entry)."
    PLAIN = True

    value: object
    span: Span
    parameter: str | None = None

    @classmethod
    def parse(cls, reader: GoalReader, node: YNode) -> ConstantGoal | None:
        """The value (``$parameters`` substituted), checked against the task type's goal shape."""
        resolved, value = reader.resolve(node)
        if not resolved or not reader.fits_goal_shape(value, node):
            return None
        if not _plain(value):
            reader.error(node, f"goal: expected numbers, a list of numbers, a mapping of those or a keyword, "
                               f"got {kind(node)}")
            return None
        if not reader.joints_known(value, node):
            return None
        if isinstance(value, list):
            value = tuple(float(v) if is_number(v) else v for v in value)
        return cls(value, node.span, reader.parameter_name(node))

    @classmethod
    def schema(cls, endpoint: dict, constant: dict) -> dict:
        return constant

    def endpoint(self, source: GoalSource) -> Callable[[], np.ndarray]:
        vector = source.from_value(self.value)
        return lambda: vector

    def track(self, source: GoalSource) -> GoalTrack:
        return static_track(source.from_value(self.value))


def _plain(value: object) -> bool:
    """Numbers, a keyword, a list of numbers, or a mapping of numbers or lists of numbers."""
    if is_number(value) or isinstance(value, str):
        return True
    if isinstance(value, list):
        return bool(value) and all(is_number(v) for v in value)
    if isinstance(value, dict):
        return bool(value) and all(is_number(v) or (isinstance(v, list) and v and all(is_number(x) for x in v))
                                   for v in value.values())
    return False
