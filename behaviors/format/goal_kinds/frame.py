"""``{frame: NAME, offset?, follow?}``: the position of a robot frame, read at state entry (or every tick)."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from wbosc.behaviors.format.goal_kind import GoalSource
from wbosc.behaviors.format.goal_kinds.reference import Reference
from wbosc.controller.problems import Span, unknown_name_hint
from wbosc.controller.yaml_source import YNode

if TYPE_CHECKING:
    from wbosc.behaviors.format.loading.goals import GoalReader


@dataclass(frozen=True)
class FrameGoal(Reference):
    """The position of robot frame ``frame`` plus ``offset`` (world axes), as the controller's
    model has it (updated from the plant every tick): read at state entry (the model just updated),
    or with ``follow`` every tick before control (the model as sensed the tick before)."""

    KEY = "frame"
    NOUN = "a frame reference"
    DESCRIPTION = "Position of a robot frame plus `offset`: read at state entry, or every tick with `follow: true`."

    frame: str
    offset: tuple[float, float, float] | None
    span: Span
    follow: bool = False

    @classmethod
    def known(cls, reader: GoalReader, name: str, node: YNode) -> bool:
        robot = reader.robot
        if robot is None or robot.has_frame(name):
            return True
        reader.error(node, f"unknown frame '{name}'", unknown_name_hint(name, robot.frame_candidates()))
        return False

    def endpoint(self, source: GoalSource) -> Callable[[], np.ndarray]:
        assert source.robot is not None  # the loader accepts frame goals only where a robot is read
        robot, offset = source.robot, self.offset_vector()

        def read() -> np.ndarray:
            placement = robot.frame_placement(self.frame)
            return source.from_placement(placement.translation + offset, placement.rotation)

        return read
