"""What every loading stage shares: the file, its problems, the task types, the robot, the names defined so far."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

from wbosc.behaviors.format.robot_names import RobotNames
from wbosc.behaviors.format.skill import ParameterSpec
from wbosc.controller.problems import Problems, Span
from wbosc.controller.yaml_source import YMap, YNode, YScalar

if TYPE_CHECKING:
    from wbosc.behaviors.format.loading.inheritance import Merged

#: Marks a value that could not be resolved (an error was reported).
BAD = object()


@dataclass
class Context:
    """One load of one file; stages read and extend it in order (robot and scene before states)."""

    file: str
    problems: Problems
    types: dict[str, dict] = field(default_factory=dict)  # task type -> CONFIG_SCHEMA
    registry: Mapping[str, object] = field(default_factory=dict)  # task type -> class
    robot: RobotNames | None = None
    params: dict[str, ParameterSpec] = field(default_factory=dict)
    scene_names: list[str] = field(default_factory=list)
    moving_objects: list[str] = field(default_factory=list)  # scene objects with a scripted motion
    templates: dict[str, YMap] = field(default_factory=dict)
    used_templates: set[str] = field(default_factory=set)
    raw_states: dict[str, tuple[YScalar, YNode]] = field(default_factory=dict)
    merged: dict[str, Merged | None] = field(default_factory=dict)
    edges: dict[str, set[str]] = field(default_factory=dict)  # state -> targets named, valid or not
    built_tasks: set[str] = field(default_factory=set)  # tasks built on the robot without a problem (their keys)

    def err(self, where: YNode | Span, message: str, hint: str = "") -> None:
        self.problems.error(where.span if isinstance(where, YNode) else where, message, hint)

    def warn(self, where: YNode | Span, message: str, hint: str = "") -> None:
        self.problems.warning(where.span if isinstance(where, YNode) else where, message, hint)
