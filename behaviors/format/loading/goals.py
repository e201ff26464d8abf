"""Task goals: constants checked against the task type's goal schema, object/frame references, ramps, sinusoids."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

from wbosc.behaviors.format import schema as fmt
from wbosc.behaviors.format.loading.context import BAD, Context
from wbosc.behaviors.format.loading.nodes import check_keys, is_number, mapping, require, string
from wbosc.behaviors.format.loading.parameters import number, parameter_name, resolve
from wbosc.behaviors.format.loading.schema_check import check_schema
from wbosc.behaviors.format.skill import ConstantGoal, FrameGoal, GoalSpec, ObjectGoal, RampGoal, SinusoidGoal
from wbosc.controller.problems import did_you_mean, unknown_name_hint
from wbosc.controller.yaml_source import YMap, YNode, kind

_FORM_NAMES = {"object": "an object reference", "frame": "a frame reference", "ramp": "a ramp", "sinusoid": "a sinusoid"}


@dataclass(frozen=True)
class GoalType:
    """What a task type accepts as a goal, from its ``CONFIG_SCHEMA`` goal entry."""

    name: str  # the task type
    schema: Mapping | None  # of a constant goal (None: any plain value)
    forms: tuple[str, ...]  # goal forms accepted besides constants
    joints: bool  # a {name: angle} constant names joints of the robot

    @classmethod
    def of(cls, type_name: str, fragment: Mapping) -> GoalType:
        properties = fragment.get("properties", {})
        schema = properties.get("goal") or None
        forms = schema.get(fmt.GOAL_FORMS_KEY, list(fmt.GOAL_FORMS)) if schema else list(fmt.GOAL_FORMS)
        return cls(type_name, schema, tuple(forms), "joints" in properties)


def goal(ctx: Context, node: YNode, goal_type: GoalType, label: str, endpoint: bool = False) -> GoalSpec | None:
    """The goal written at ``node``; ``endpoint``: inside a ramp or sinusoid (no nesting)."""
    forms = [k for k in fmt.GOAL_FORMS if isinstance(node, YMap) and k in node]
    if not forms:
        return _constant(ctx, node, goal_type, label)
    assert isinstance(node, YMap)
    if len(forms) > 1:
        ctx.err(node, f"{label}: a goal is one of {', '.join(fmt.GOAL_FORMS)}; got {' and '.join(forms)}")
        return None
    form = forms[0]
    if form not in goal_type.forms:
        accepted = ["a constant"] + [_FORM_NAMES[f] for f in goal_type.forms]
        ctx.err(node, f"{label}: a {goal_type.name} goal cannot be {_FORM_NAMES[form]}",
                f"it is {', '.join(accepted[:-1])} or {accepted[-1]}" if len(accepted) > 1 else "it is a constant")
        return None
    if endpoint and form in ("ramp", "sinusoid"):
        ctx.err(node, f"{label}: a {form} cannot be nested inside a ramp or sinusoid")
        return None
    if form in fmt.REFERENCE_KEYS:
        return _reference(ctx, node, form, label)

    if len(node.items) > 1:
        extra = next(k for k in node.items if k != form)
        ctx.err(node.items[extra][0], f"{label}: unknown key '{extra}' next to '{form}'",
                f"put it inside `{form}:`" if extra in (fmt.RAMP_KEYS if form == "ramp" else fmt.SINUSOID_KEYS) else "")
    body = mapping(ctx, node.get(form), f"{label}: {form}")
    if body is None:
        return None
    if form == "ramp":
        check_keys(ctx, body, fmt.RAMP_KEYS, f"{label}: ramp")
        if not require(ctx, body, ("to", "duration"), f"{label}: ramp"):
            return None
        start = goal(ctx, body.get("from"), goal_type, label, True) if "from" in body else None
        end = goal(ctx, body.get("to"), goal_type, label, True)
        duration = number(ctx, body.get("duration"), f"{label}: ramp duration", 0.0)
        if end is None or duration is None or ("from" in body and start is None):
            return None
        return RampGoal(start, end, duration, node.span)
    check_keys(ctx, body, fmt.SINUSOID_KEYS, f"{label}: sinusoid")
    if not require(ctx, body, ("amplitude", "frequency"), f"{label}: sinusoid"):
        return None
    center = goal(ctx, body.get("center"), goal_type, label, True) if "center" in body else None
    amplitude = resolve(ctx, body.get("amplitude"))
    if amplitude is not BAD and not (is_number(amplitude) or (
            isinstance(amplitude, list) and amplitude and all(is_number(v) for v in amplitude)) or (
            isinstance(amplitude, dict) and all(is_number(v) for v in amplitude.values()))):
        ctx.err(body.get("amplitude"), f"{label}: sinusoid amplitude: expected a number or a list of numbers")
        amplitude = BAD
    frequency = number(ctx, body.get("frequency"), f"{label}: sinusoid frequency", 0.0)
    phase = number(ctx, body.get("phase"), f"{label}: sinusoid phase") if "phase" in body else 0.0
    fade_in = number(ctx, body.get("fade_in"), f"{label}: sinusoid fade_in", 0.0) if "fade_in" in body else 0.0
    if amplitude is BAD or frequency is None or phase is None or fade_in is None or (
            "center" in body and center is None):
        return None
    size = _fixed_size(goal_type.schema)
    if isinstance(amplitude, list) and size is not None and len(amplitude) not in (1, size):
        ctx.err(body.get("amplitude"), f"{label}: sinusoid amplitude: {len(amplitude)} numbers for a goal of {size}",
                f"give {size} numbers, one per goal coordinate, or one number for all")
        return None
    if isinstance(amplitude, list):
        amplitude = tuple(float(v) for v in amplitude)
    return SinusoidGoal(center, amplitude, frequency, phase, fade_in, node.span)


def _fixed_size(schema: Mapping | None) -> int | None:
    """The number of goal coordinates when the constant goal is an array of a fixed length (in the
    schema itself or its array alternative), else None."""
    if not schema:
        return None
    for option in (schema, *schema.get("anyOf", ())):
        if option.get("type") == "array" and option.get("minItems") is not None and \
                option.get("minItems") == option.get("maxItems"):
            return int(option["minItems"])
    return None


def _reference(ctx: Context, node: YMap, form: str, label: str) -> ObjectGoal | FrameGoal | None:
    """``{object: NAME, offset?}`` or ``{frame: NAME, offset?}``."""
    check_keys(ctx, node, {form, fmt.OFFSET_KEY}, f"{label}: goal")
    target = string(ctx, node.get(form), f"{label}: goal {form}")
    offset = None
    if fmt.OFFSET_KEY in node:
        offset = resolve(ctx, node.get(fmt.OFFSET_KEY))
        if offset is BAD:
            return None
        if not (isinstance(offset, list) and offset and all(is_number(v) for v in offset)):
            ctx.err(node.get(fmt.OFFSET_KEY), f"{label}: offset: expected a list of numbers")
            return None
        if len(offset) != 3:
            ctx.err(node.get(fmt.OFFSET_KEY), f"{label}: offset: expected [x, y, z] (world axes), got {len(offset)} values",
                    _parameter_hint(ctx, node.get(fmt.OFFSET_KEY)))
            return None
        offset = tuple(float(v) for v in offset)
    if target is None:
        return None
    if form == "object":
        if target not in ctx.scene_names:
            ctx.err(node.get(form), f"{label}: unknown scene object '{target}'", unknown_name_hint(target, ctx.scene_names))
            return None
        return ObjectGoal(target, offset, node.span)
    if ctx.robot is not None and not ctx.robot.has_frame(target):
        ctx.err(node.get(form), f"{label}: unknown frame '{target}'", unknown_name_hint(target, ctx.robot.frame_candidates()))
        return None
    return FrameGoal(target, offset, node.span)


def _constant(ctx: Context, node: YNode, goal_type: GoalType, label: str) -> ConstantGoal | None:
    value = resolve(ctx, node)
    if value is BAD:
        return None
    if goal_type.schema and not check_schema(ctx, goal_type.schema, value, node, label, under=("goal",),
                                             hint=_constant_hint(ctx, node)):
        return None
    if not _plain_goal(value):
        ctx.err(node, f"{label}: goal: expected numbers, a list of numbers, a mapping of those or a keyword, "
                      f"got {kind(node)}")
        return None
    if goal_type.joints and isinstance(value, dict) and ctx.robot is not None:
        for joint in value:
            if joint not in ctx.robot.joints:
                target = node.items[joint][0] if isinstance(node, YMap) and joint in node.items else node
                ctx.err(target, f"{label}: goal: unknown joint '{joint}'", unknown_name_hint(joint, ctx.robot.joints))
                return None
    if isinstance(value, list):
        value = tuple(float(v) if is_number(v) else v for v in value)
    return ConstantGoal(value, node.span, parameter_name(node))


def _parameter_hint(ctx: Context, node: YNode) -> str:
    """Where the ``$parameter`` written at ``node`` is defined (``""`` for a literal value)."""
    name = parameter_name(node)
    return f"${name} is defined at line {ctx.params[name].span.line}" if name in ctx.params else ""


def _constant_hint(ctx: Context, node: YNode) -> str:
    """For a constant that does not fit: its parameter's definition, or a misspelt goal form."""
    if isinstance(node, YMap):
        return next(filter(None, (did_you_mean(key, fmt.GOAL_FORMS) for key in node.items)), "")
    return _parameter_hint(ctx, node)


def _plain_goal(value: object) -> bool:
    if is_number(value) or isinstance(value, str):
        return True
    if isinstance(value, list):
        return bool(value) and all(is_number(v) for v in value)
    if isinstance(value, dict):
        return bool(value) and all(is_number(v) or (isinstance(v, list) and v and all(is_number(x) for x in v))
                                   for v in value.values())
    return False
