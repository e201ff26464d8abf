"""``{frame: NAME, offset?}``: the position of a robot frame, read once at state entry."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from wbosc.behaviors.format.goal_kind import GoalSource, GoalTrack, static_track
from wbosc.behaviors.format.goal_kinds.reference import Reference
from wbosc.controller.problems import Span, unknown_name_hint
from wbosc.controller.yaml_source import YNode

if TYPE_CHECKING:
    from wbosc.behaviors.format.loading.goals import GoalReader


@dataclass(frozen=True)
class FrameGoal(Reference):
    """The position of robot frame ``frame`` plus ``offset`` (world axes), read at state entry."""

    KEY = "frame"
    NOUN = "a frame reference"
    DESCRIPTION = "Position of a robot frame (read at state entry), plus `offset`."

    frame: str
    offset: tuple[float, float, float] | None
    span: Span

    @classmethod
    def known(cls, reader: GoalReader, name: str, node: YNode) -> bool:
        robot = reader.robot
        if robot is None or robot.has_frame(name):
            return True
        reader.error(node, f"unknown frame '{name}'", unknown_name_hint(name, robot.frame_candidates()))
        return False

    def endpoint(self, source: GoalSource) -> Callable[[], np.ndarray]:
        assert source.robot is not None  # the loader accepts frame goals only where a robot is read
        placement = source.robot.frame_placement(self.frame)
        vector = source.from_placement(placement.translation + self.offset_vector(), placement.rotation)
        return lambda: vector

    def track(self, source: GoalSource) -> GoalTrack:
        return static_track(self.endpoint(source)())
