"""Goals: which goal kind a goal is written in, and what a goal kind's ``parse`` reads YAML with.

The kinds themselves (constant, object, frame, ramp, sinusoid, ...) are modules of
``behaviors/format/goal_kinds``, found by :mod:`wbosc.behaviors.format.registry`; this module only
dispatches to them and checks what no kind decides alone: one kind per goal, the kinds the task
type accepts, no trajectory nested in a trajectory.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass

from wbosc.behaviors.format import schema as fmt
from wbosc.behaviors.format.goal_kind import GoalKind, either
from wbosc.behaviors.format.goal_kinds.trajectory import Trajectory
from wbosc.behaviors.format.loading.context import BAD, Context
from wbosc.behaviors.format.loading.nodes import check_keys, mapping, require, string
from wbosc.behaviors.format.loading.parameters import number, parameter_name, resolve
from wbosc.behaviors.format.loading.schema_check import check_schema
from wbosc.behaviors.format.registry import GOAL_KINDS, keyed_goal_kinds, plain_goal_kind, trajectory_goal_kinds
from wbosc.behaviors.format.robot_names import RobotNames
from wbosc.controller.problems import Span, did_you_mean, unknown_name_hint
from wbosc.controller.yaml_source import YMap, YNode


@dataclass(frozen=True)
class GoalType:
    """What a task type accepts as a goal, from its ``CONFIG_SCHEMA`` goal entry."""

    name: str  # the task type
    schema: Mapping | None  # of a constant goal (None: any plain value)
    forms: tuple[str, ...]  # goal kinds accepted besides constants
    joints: bool  # a {name: angle} constant names joints of the robot

    @classmethod
    def of(cls, type_name: str, fragment: Mapping) -> GoalType:
        properties = fragment.get("properties", {})
        schema = properties.get("goal") or None
        forms = schema.get(fmt.GOAL_FORMS_KEY, list(keyed_goal_kinds())) if schema else list(keyed_goal_kinds())
        return cls(type_name, schema, tuple(forms), "joints" in properties)

    @classmethod
    def trajectory(cls, name: str, schema: Mapping) -> GoalType:
        """A value that only a trajectory drives (a tension, a scene motion): end points are constants."""
        return cls(name, schema, trajectory_goal_kinds(), False)


def goal(ctx: Context, node: YNode, goal_type: GoalType, label: str, endpoint: bool = False) -> GoalKind | None:
    """The goal written at ``node``; ``endpoint``: inside a trajectory (no nesting)."""
    keyed = keyed_goal_kinds()
    forms = [key for key in node.items if key in keyed] if isinstance(node, YMap) else []
    reader = GoalReader(ctx, goal_type, label, endpoint)
    if not forms:
        return plain_goal_kind().parse(reader, node)
    if len(forms) > 1:
        ctx.err(node, f"{label}: a goal is one of {', '.join(keyed)}; got {' and '.join(forms)}")
        return None
    kind = keyed[forms[0]]
    if kind.KEY not in goal_type.forms:
        accepted = [plain_goal_kind().NOUN] + [GOAL_KINDS[f].NOUN for f in goal_type.forms]
        ctx.err(node, f"{label}: a {goal_type.name} goal cannot be {kind.NOUN}", f"it is {either(accepted)}")
        return None
    if endpoint and kind.TRAJECTORY:
        ctx.err(node, f"{label}: a {kind.KEY} cannot be nested inside a {either(list(trajectory_goal_kinds()))}")
        return None
    return kind.parse(reader, node)


class GoalReader:
    """What a goal kind's ``parse`` reads YAML with, for one goal of one goal type: typed reads
    that report what is wrong at the node (``file:line:col``), prefixed with the goal's label
    (``task 'gaze': ...``), and return None (or False) after reporting."""

    def __init__(self, ctx: Context, goal_type: GoalType, label: str, in_trajectory: bool = False) -> None:
        self._ctx, self.goal_type, self.label = ctx, goal_type, label
        self.in_trajectory = in_trajectory  # reading a trajectory's end point

    @property
    def scene_names(self) -> list[str]:
        """The scene objects of the skill."""
        return self._ctx.scene_names

    @property
    def robot(self) -> RobotNames | None:
        """The robot's names (frames, joints, contacts); None when the robot could not be loaded."""
        return self._ctx.robot

    def error(self, where: YNode | Span, message: str, hint: str = "") -> None:
        self._ctx.err(where, f"{self.label}: {message}", hint)

    def check_keys(self, node: YMap, allowed: Iterable[str], what: str) -> None:
        check_keys(self._ctx, node, set(allowed), f"{self.label}: {what}")

    def number(self, node: YNode | None, what: str, minimum: float | None = None) -> float | None:
        return number(self._ctx, node, f"{self.label}: {what}", minimum)

    def name(self, node: YNode | None, what: str) -> str | None:
        return string(self._ctx, node, f"{self.label}: {what}")

    def resolve(self, node: YNode | None) -> tuple[bool, object]:
        """``(True, value)`` with ``$parameters`` substituted, or ``(False, None)`` once reported."""
        if node is None:
            return False, None
        value = resolve(self._ctx, node)
        return (False, None) if value is BAD else (True, value)

    def parameter_name(self, node: YNode) -> str | None:
        """``name`` when ``node`` is the whole-value reference ``$name``."""
        return parameter_name(node)

    def parameter_hint(self, node: YNode) -> str:
        """Where the ``$parameter`` written at ``node`` is defined (``""`` for a literal value)."""
        name = parameter_name(node)
        return f"${name} is defined at line {self._ctx.params[name].span.line}" if name in self._ctx.params else ""

    def body(self, node: YNode, kind: type[Trajectory]) -> YMap | None:
        """The mapping under a trajectory's key, with its argument keys checked (``ARGUMENTS``,
        ``REQUIRED``); a key next to the kind's is reported."""
        assert isinstance(node, YMap)  # the loader gives a keyed kind the mapping holding its key
        arguments = kind.ARGUMENTS
        if len(node.items) > 1:
            extra = next(k for k in node.items if k != kind.KEY)
            self._ctx.err(node.items[extra][0], f"{self.label}: unknown key '{extra}' next to '{kind.KEY}'",
                          f"put it inside `{kind.KEY}:`" if extra in arguments else "")
        body = mapping(self._ctx, node.get(kind.KEY), f"{self.label}: {kind.KEY}")
        if body is None:
            return None
        check_keys(self._ctx, body, arguments, f"{self.label}: {kind.KEY}")
        if not require(self._ctx, body, kind.REQUIRED, f"{self.label}: {kind.KEY}"):
            return None
        return body

    def endpoint(self, node: YNode | None) -> GoalKind | None:
        """A trajectory's end point: a goal of any kind but a trajectory."""
        return None if node is None else goal(self._ctx, node, self.goal_type, self.label, endpoint=True)

    def fits_goal_shape(self, value: object, node: YNode) -> bool:
        """Whether a constant fits the goal type's constant schema (each violation reported)."""
        return not self.goal_type.schema or check_schema(self._ctx, self.goal_type.schema, value, node, self.label,
                                                         under=("goal",), hint=self._constant_hint(node))

    def joints_known(self, value: object, node: YNode) -> bool:
        """For a goal type whose constants name joints (``{joint: angle}``): whether they all exist."""
        robot = self._ctx.robot
        if not (self.goal_type.joints and isinstance(value, dict) and robot is not None):
            return True
        for joint in value:
            if joint not in robot.joints:
                target = node.items[joint][0] if isinstance(node, YMap) and joint in node.items else node
                self._ctx.err(target, f"{self.label}: goal: unknown joint '{joint}'",
                              unknown_name_hint(joint, robot.joints))
                return False
        return True

    def goal_size(self) -> int | None:
        """The number of goal coordinates when the constant goal is an array of a fixed length (in
        the schema itself or its array alternative), else None."""
        schema = self.goal_type.schema
        if not schema:
            return None
        for option in (schema, *schema.get("anyOf", ())):
            if option.get("type") == "array" and option.get("minItems") is not None and \
                    option.get("minItems") == option.get("maxItems"):
                return int(option["minItems"])
        return None

    def _constant_hint(self, node: YNode) -> str:
        """For a constant that does not fit: its parameter's definition, or a misspelt goal kind."""
        if isinstance(node, YMap):
            return next(filter(None, (did_you_mean(key, keyed_goal_kinds()) for key in node.items)), "")
        return self.parameter_hint(node)
