"""``scene:``: objects checked against the scene-object schema and built as :class:`SceneObjectSpec` s."""

from __future__ import annotations

from functools import lru_cache
from typing import cast

from wbosc.behaviors.format import schema as fmt
from wbosc.behaviors.format.loading.context import BAD, Context
from wbosc.behaviors.format.loading.goals import GoalType, goal
from wbosc.behaviors.format.loading.nodes import check_keys, mapping, require, sequence
from wbosc.behaviors.format.loading.parameters import resolve
from wbosc.behaviors.format.loading.schema_check import check_schema
from wbosc.behaviors.format.registry import GOAL_KINDS
from wbosc.behaviors.format.skill import SceneObjectSpec
from wbosc.controller.scene import SceneObject
from wbosc.controller.yaml_source import YMap, YNode, YScalar

#: A scripted object motion: a ramp, sinusoid, ... of a world position.
_MOTION_SHAPE = {"type": "array", "items": {"type": "number"}, "minItems": 3, "maxItems": 3}


@lru_cache(maxsize=4)
def _skill_schema(goal_kinds: tuple[str, ...]) -> dict:
    """The skill schema without task types, built once per set of registered goal kinds (a scene
    motion may be written in any of them, one of a package registered at run time included):
    scene objects are checked against it."""
    return fmt.build_schema({})


def load_scene(ctx: Context, node: YNode | None) -> list[SceneObjectSpec]:
    """The scene objects; their names go to ``ctx.scene_names``."""
    items = sequence(ctx, node, "scene")
    if items is None:
        return []
    schema = _skill_schema(tuple(GOAL_KINDS))
    object_schema = schema["definitions"]["sceneObject"]
    result = []
    for index, entry in enumerate(items.items):
        obj = mapping(ctx, entry, f"scene[{index}]")
        if obj is None:
            continue
        name_node = obj.get("name")
        label = f"scene object '{name_node.value}'" if isinstance(name_node, YScalar) else f"scene[{index}]"
        check_keys(ctx, obj, fmt.SCENE_KEYS, label)
        if not require(ctx, obj, fmt.REQUIRED_SCENE, label):
            continue
        known = YMap(obj.span, {k: v for k, v in obj.items.items() if k in fmt.SCENE_KEYS})
        plain = resolve(ctx, known)
        if plain is BAD:
            continue
        if not check_schema(ctx, object_schema, plain, known, label, root=schema):
            continue
        teleop = bool(plain.pop("teleop", False))
        motion = None
        if plain.pop("motion", None) is not None:
            if plain.get("mobility") != "mocap":
                ctx.err(obj.items["motion"][0], f"{label}: motion: only a mocap object can follow a scripted motion",
                        "add `mobility: mocap`")
                continue
            motion = goal(ctx, cast(YNode, obj.get("motion")), GoalType.trajectory("motion", _MOTION_SHAPE),
                          f"{label}: motion")
            if motion is None:
                continue
        try:
            scene_object = SceneObject.from_dict(plain)
        except (ValueError, TypeError) as exc:
            ctx.err(obj, str(exc))
            continue
        if scene_object.name in ctx.scene_names:
            assert name_node is not None  # a required key (checked above)
            ctx.err(name_node, f"duplicate scene object name '{scene_object.name}'")
            continue
        ctx.scene_names.append(scene_object.name)
        if motion is not None:
            ctx.moving_objects.append(scene_object.name)
        result.append(SceneObjectSpec(scene_object, teleop, obj.span, motion))
    return result
