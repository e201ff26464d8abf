"""``robot:``, and the robot / scene names in task configs (frames, joints with wildcards, contacts, objects)."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

from wbosc.behaviors.format.loading.context import BAD, Context
from wbosc.behaviors.format.loading.nodes import string
from wbosc.behaviors.format.robot_names import robot_names
from wbosc.controller.problems import unknown_name_hint
from wbosc.controller.robot_description import RobotDescriptionError, available_robots
from wbosc.controller.yaml_source import YNode, YSeq

#: Config keys whose values are names of robot / scene things, by convention. A task type can also
#: annotate a property with ``"x-wbosc-names": "frame" | "joint" | "contact" | "object"``.
_NAME_KEYS = {"frame": "frame", "body": "frame", "link": "frame", "joint": "joint", "joints": "joint",
              "contact": "contact", "contacts": "contact", "object": "object"}


def robot_reference(name: str, skill_file: str) -> str:
    """A shipped robot's name as is; a description file's path made absolute, relative to the
    skill file's folder (a user's robot lives next to their skills, whatever the working folder)."""
    if not name.endswith((".yaml", ".yml")):
        return name
    return str((Path(skill_file).parent / Path(name).expanduser()).resolve())


def load_robot(ctx: Context, node: YNode | None) -> str:
    """The robot's name or description path (absolute); ``ctx.robot`` is set when its
    description and model load."""
    name = string(ctx, node, "robot")
    if name is None:
        return ""
    assert node is not None  # the name was read from it
    name = robot_reference(name, ctx.file)
    try:
        ctx.robot = robot_names(name)
    except RobotDescriptionError as exc:
        robots = available_robots()
        if name not in robots and not name.endswith((".yaml", ".yml")):
            ctx.err(node, f"unknown robot '{name}'", unknown_name_hint(name, robots))
        else:
            ctx.err(node, f"robot '{name}' cannot be loaded: {exc}")
    except Exception as exc:  # a broken description or model must still be a message
        ctx.err(node, f"robot '{name}' cannot be loaded: {type(exc).__name__}: {exc}")
    return name


def check_names(ctx: Context, key: str, prop: Mapping, node: YNode, value: Any, label: str) -> Any:
    """Check robot / scene names in a config value; expand joint wildcards."""
    kind_name = prop.get("x-wbosc-names") or _NAME_KEYS.get(key)
    if kind_name is None or ctx.robot is None:
        return value
    robot = ctx.robot
    many = isinstance(value, list)
    values = value if many else [value]
    nodes = node.items if isinstance(node, YSeq) else [node] * len(values)
    result: list[Any] = []
    bad = False
    for item, item_node in zip(values, nodes):
        if not isinstance(item, str):
            result.append(item)
            continue
        if kind_name == "frame":
            if not robot.has_frame(item):
                ctx.err(item_node, f"{label}: unknown frame '{item}'",
                        unknown_name_hint(item, robot.frame_candidates()))
                bad = True
            result.append(item)
        elif kind_name == "joint":
            matches = robot.expand_joints(item)
            if not matches:
                what = "no joint matches" if any(c in item for c in "*?[") else "unknown joint"
                ctx.err(item_node, f"{label}: {what} '{item}'", unknown_name_hint(item, robot.joints))
                bad = True
            result.extend(m for m in matches if m not in result)
        elif kind_name == "contact":
            if item not in robot.contacts:
                ctx.err(item_node, f"{label}: unknown contact '{item}'", unknown_name_hint(item, robot.contacts))
                bad = True
            result.append(item)
        elif kind_name == "object":
            if item not in ctx.scene_names:
                ctx.err(item_node, f"{label}: unknown scene object '{item}'", unknown_name_hint(item, ctx.scene_names))
                bad = True
            result.append(item)
        else:
            result.append(item)
    if bad:
        return BAD
    return result if many else result[0]
