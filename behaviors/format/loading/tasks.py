"""One task entry checked and built as a :class:`TaskSpec`: type, config keys, gains, goal; the residual posture."""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import replace
from typing import Any, cast

from wbosc.behaviors.format import schema as fmt
from wbosc.behaviors.format.loading.context import BAD, Context
from wbosc.behaviors.format.loading.goals import GoalType
from wbosc.behaviors.format.loading.goals import goal as load_goal
from wbosc.behaviors.format.loading.nodes import check_keys, is_number, string
from wbosc.behaviors.format.loading.parameters import number, resolve
from wbosc.behaviors.format.loading.robot import check_names
from wbosc.behaviors.format.loading.schema_check import check_schema
from wbosc.behaviors.format.loading.templates import Draft
from wbosc.behaviors.format.skill import TaskSpec
from wbosc.controller.problems import one_of, unknown_name_hint
from wbosc.controller.yaml_source import YMap, YNode, YScalar, kind
from wbosc.primitives.policies import critical_damping


def task(ctx: Context, draft: Draft, priority: int, where: str, posture: bool = False) -> TaskSpec | None:
    items = draft.items
    node_of = lambda key: items[key][1] if key in items else None  # noqa: E731 (a one-line accessor of items)
    task_map = YMap(draft.span, items)
    name = string(ctx, node_of("name"), f"{where}: task name")
    if "name" not in items:
        ctx.err(draft.span, f"{where}: task without a name", "add `name: ...` (used by conditions and the GUI)")
    label = f"task '{name}'" if name else f"{where}: task"
    type_node = node_of("type")
    if type_node is None:
        ctx.err(draft.span, f"{label}: missing required key 'type'",
                f"no inherited task has this name; add `type:` ({', '.join(sorted(ctx.types))}) "
                "or `use: TEMPLATE`")
        return None
    type_name = string(ctx, type_node, f"{label}: type")
    if type_name is None:
        return None
    if type_name not in ctx.types:
        ctx.err(type_node, f"unknown task type '{type_name}'", unknown_name_hint(type_name, ctx.types))
        return None
    fragment = ctx.types[type_name]
    type_props = {k: v for k, v in fragment.get("properties", {}).items() if k not in fmt.TASK_COMMON_KEYS}
    allowed = {k for k in fmt.TASK_COMMON_KEYS if k != "use"} | set(type_props)
    if posture:
        allowed -= {"name", "type"}
    check_keys(ctx, YMap(draft.span, {k: v for k, v in items.items() if not (posture and k in ("name", "type"))}),
               allowed, f"{label} ({type_name})" if not posture else f"{where}: posture")

    config: dict[str, Any] = {}
    config_ok = True
    for key, prop in type_props.items():
        node = node_of(key)
        if node is None:
            continue
        value = resolve(ctx, node)
        if value is BAD or not check_schema(ctx, prop, value, node, label, root=fragment, under=(key,)):
            config_ok = False
            continue
        value = check_names(ctx, key, prop, node, value, label)
        if value is BAD:
            config_ok = False
            continue
        config[key] = value
    for key in fragment.get("required", []):
        if key not in fmt.TASK_COMMON_KEYS and key not in items:
            ctx.err(draft.span, f"{label}: missing required key '{key}' for a {type_name} task")
            config_ok = False
    if "goal" in fragment.get("required", []) and "goal" not in items:
        ctx.err(draft.span, f"{label}: a {type_name} task needs a goal")

    kp = _gain(ctx, node_of("kp"), f"{label}: kp")
    kd = _gain(ctx, node_of("kd"), f"{label}: kd")
    max_velocity = number(ctx, node_of("max_velocity"), f"{label}: max_velocity", 0.0, exclusive=True)
    if kp is None:
        kp = fmt.default_kp(ctx.registry, type_name) if "kp" not in items else None
    if kp is None or (kd is None and "kd" in items):
        config_ok = False
    if kd is None and kp is not None:
        kd = tuple(float(critical_damping(k)) for k in kp) if isinstance(kp, tuple) else float(critical_damping(kp))

    goal = None
    if node_of("goal") is not None:
        goal = load_goal(ctx, cast(YNode, node_of("goal")), GoalType.of(type_name, fragment), label)

    if config_ok and name and ctx.robot is not None:
        _instantiate(ctx, type_name, name, {**config, "kp": _plain_gain(kp), "kd": _plain_gain(kd),
                                            "max_velocity": max_velocity}, task_map, label)
    if not name or kp is None or kd is None:
        return None
    locations = {key: value.span for key, (_, value) in items.items()}
    return TaskSpec(
        name=name,
        type=type_name,
        config=config,
        goal=goal,
        kp=kp,
        kd=kd,
        max_velocity=max_velocity,
        priority=priority,
        span=draft.span,
        locations=locations,
        template=draft.template,
        inherited=frozenset(draft.inherited),
    )


def posture(ctx: Context, node: YMap, priority: int, where: str) -> TaskSpec | None:
    """The state's residual posture: the task 'posture' of type 'posture', over all joints."""
    if "posture" not in ctx.types:
        ctx.err(node, f"{where}: posture needs a 'posture' task type, and the registry has none", one_of(ctx.types))
        return None
    for key in ("name", "type"):
        if key in node:
            ctx.err(node.items[key][0], f"{where}: posture: '{key}' is implied (the residual posture is "
                                        "the task 'posture' of type 'posture')")
    items = {k: v for k, v in node.items.items() if k not in ("name", "type")}
    items["name"] = (YScalar(node.span, "name"), YScalar(node.span, "posture"))
    items["type"] = (YScalar(node.span, "type"), YScalar(node.span, "posture"))
    spec = task(ctx, Draft(items, node.span), priority, where, posture=True)
    if spec is not None and ctx.robot is not None and "joints" in spec.config:
        if set(spec.config["joints"]) != set(ctx.robot.joints):
            ctx.err(node.items["joints"][1], f"{where}: the residual posture must cover all joints",
                    "remove `joints:` here, or put a partial posture task in `tasks`")
    if spec is not None:
        spec = replace(spec, locations={k: v for k, v in spec.locations.items() if k not in ("name", "type")})
    return spec


def _gain(ctx: Context, node: YNode | None, what: str) -> float | tuple[float, ...] | None:
    if node is None:
        return None
    value = resolve(ctx, node)
    if value is BAD:
        return None
    if isinstance(value, list) and value and all(is_number(v) for v in value):
        if any(v < 0 for v in value):
            ctx.err(node, f"{what}: gains must be >= 0")
            return None
        return tuple(float(v) for v in value)
    if is_number(value):
        if value < 0:
            ctx.err(node, f"{what}: must be >= 0, got {value:g}")
            return None
        return float(value)
    ctx.err(node, f"{what}: expected a number or a list of numbers (one per coordinate), got {kind(node)}")
    return None


def _plain_gain(gain: float | tuple[float, ...] | None) -> object:
    return list(gain) if isinstance(gain, tuple) else gain


def _instantiate(ctx: Context, type_name: str, name: str, config: dict, node: YMap, label: str) -> None:
    """Build the task once on the real robot model: catches what a schema cannot say. A task that
    several states share unchanged (inherited) is built once per file.

    Should the build fail, a build without the gains tells whether a gain with one value per
    coordinate has the wrong length (the task dimension), for a clearer message."""
    cls = ctx.registry.get(type_name)
    from_config = getattr(cls, "from_config", None)
    if from_config is None or ctx.robot is None:
        return
    key = json.dumps([type_name, name, config], sort_keys=True, default=repr)
    if key in ctx.built_tasks:
        return
    try:
        built = from_config(name, config, ctx.robot.model)
    except Exception as exc:  # any failure of the task's own checks is a user error here
        _explain_failed_build(ctx, from_config, type_name, name, config, node, label, exc)
        return
    if _gain_lengths_fit(ctx, built, type_name, config, node, label):
        ctx.built_tasks.add(key)


def _gain_lengths_fit(ctx: Context, built: object, type_name: str, config: dict, node: YMap, label: str) -> bool:
    """Whether each per-coordinate gain has one value or one per coordinate of ``built``; reports
    the first that has not."""
    dim = getattr(built, "dim", None)
    for key in ("kp", "kd"):
        value = config.get(key)
        if isinstance(value, list) and isinstance(dim, int) and len(value) not in (1, dim):
            ctx.err(node.get(key) or node, f"{label}: {key}: expected a number or {dim} values (one per "
                                           f"coordinate of this {type_name} task), got {len(value)}")
            return False
    return True


def _explain_failed_build(ctx: Context, from_config: Callable[..., object], type_name: str, name: str, config: dict,
                          node: YMap, label: str, failure: Exception) -> None:
    """Report why building a task failed: its configuration (a build without gains fails too), a
    per-coordinate gain of the wrong length, or else ``failure`` itself."""
    assert ctx.robot is not None
    plain = {k: v for k, v in config.items() if k not in fmt.GAIN_KEYS}
    try:
        built = from_config(name, plain, ctx.robot.model)
    except Exception as exc:
        ctx.err(node, f"{label}: invalid {type_name} task: {str(exc) or type(exc).__name__}")
        return
    if _gain_lengths_fit(ctx, built, type_name, config, node, label):
        ctx.err(node, f"{label}: invalid {type_name} task: {str(failure) or type(failure).__name__}")
