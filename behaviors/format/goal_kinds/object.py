"""``{object: NAME, offset?, follow?}``: the position of a scene object (in the plant), read at state
entry or, with ``follow: true``, every tick (a teleoperated or scripted object is followed)."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

from wbosc.behaviors.format.goal_kind import GoalSource
from wbosc.behaviors.format.goal_kinds.reference import Reference
from wbosc.controller.problems import Span, unknown_name_hint
from wbosc.controller.yaml_source import YNode

if TYPE_CHECKING:
    from wbosc.behaviors.format.loading.goals import GoalReader


@dataclass(frozen=True)
class ObjectGoal(Reference):
    """The position of scene object ``object`` plus ``offset`` (world axes), read from the plant:
    at state entry, or every tick with ``follow``."""

    KEY = "object"
    NOUN = "an object reference"
    DESCRIPTION = "Position of a scene object plus `offset`: read at state entry, or every tick with `follow: true`."

    object: str
    offset: tuple[float, float, float] | None
    span: Span
    follow: bool = False

    @classmethod
    def known(cls, reader: GoalReader, name: str, node: YNode) -> bool:
        if name in reader.scene_names:
            return True
        reader.error(node, f"unknown scene object '{name}'", unknown_name_hint(name, reader.scene_names))
        return False

    def endpoint(self, source: GoalSource) -> Callable[[], np.ndarray]:
        offset, plant = self.offset_vector(), source.plant
        assert plant is not None  # the loader accepts object goals only where a plant is read

        def read() -> np.ndarray:
            position, quat = plant.object_pose(self.object)
            return source.from_placement(position + offset, _quaternion_matrix(quat))

        return read

def _quaternion_matrix(quat_wxyz: np.ndarray) -> np.ndarray:
    w, x, y, z = (float(v) for v in quat_wxyz)
    return pin.Quaternion(w, x, y, z).normalized().toRotationMatrix()
