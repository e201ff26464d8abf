"""``internal_forces:``: tensions (fixed, trajectories, automatic), normal moments, CoPs and the
feedback gains, checked against the state's contacts."""

from __future__ import annotations

from typing import TYPE_CHECKING, cast

from wbosc.behaviors.format import schema as fmt
from wbosc.behaviors.format.loading.context import BAD, Context
from wbosc.behaviors.format.loading.goals import GoalType, goal
from wbosc.behaviors.format.loading.nodes import boolean, check_keys, is_number, mapping
from wbosc.behaviors.format.loading.parameters import number, resolve
from wbosc.behaviors.format.registry import trajectory_goal_kinds
from wbosc.behaviors.format.skill import InternalForceSpec
from wbosc.controller.problems import did_you_mean
from wbosc.controller.yaml_source import YMap, YNode, YScalar, kind
from wbosc.primitives.internal_force_control import INTERNAL_FORCE_GAIN_NAMES

if TYPE_CHECKING:
    from wbosc.behaviors.format.goal_kind import GoalKind

#: A tension trajectory: a ramp, sinusoid, ... of a number (N).
_TENSION_SHAPE = {"type": "number"}


def internal_forces(ctx: Context, node: YNode | None, contacts: list[str], where: str) -> InternalForceSpec:
    body = mapping(ctx, node, f"{where}: internal_forces")
    if body is None:
        return InternalForceSpec()
    check_keys(ctx, body, fmt.INTERNAL_FORCE_KEYS, f"{where}: internal_forces")
    tensions, auto_all, auto_pairs = _tensions(ctx, body.get("tensions"), contacts, where)
    moments: dict[str, float] = {}
    cops: dict[str, tuple[float, float]] = {}
    active = f"contacts of {where}: {', '.join(contacts) or 'none'}"
    for key, (key_node, value_node) in (mapping(ctx, body.get("normal_moments"), "normal_moments")
                                        or YMap(body.span)).items.items():
        if key not in contacts:
            ctx.err(key_node, f"normal_moments: '{key}' is not a contact of {where}",
                    did_you_mean(key, contacts) or active)
            continue
        value = number(ctx, value_node, f"normal moment '{key}'")
        if value is not None:
            moments[key] = value
    for key, (key_node, value_node) in (mapping(ctx, body.get("cop"), "cop") or YMap(body.span)).items.items():
        if key not in contacts:
            ctx.err(key_node, f"cop: '{key}' is not a contact of {where}", did_you_mean(key, contacts) or active)
            continue
        if ctx.robot is not None and ctx.robot.contacts.get(key) != "flat":
            ctx.err(key_node, f"cop: contact '{key}' is a point contact; only flat contacts have a CoP")
            continue
        value = resolve(ctx, value_node)
        if value is BAD:
            continue
        if not (isinstance(value, list) and len(value) == 2 and all(is_number(v) for v in value)):
            got = f"{len(value)} values" if isinstance(value, list) else kind(value_node)
            ctx.err(value_node, f"cop '{key}': expected [x, y] (m, sole frame), got {got}")
            continue
        cops[key] = (float(value[0]), float(value[1]))
    defaults = InternalForceSpec()
    gains = {key: number(ctx, body.get(key), f"internal_forces {key}", 0.0) if key in body else None
             for key in ("kp", "ki", "limit", "blend")}
    return InternalForceSpec(
        tensions, moments, cops, body.span, auto_all, tuple(auto_pairs),
        **{key: value if value is not None else getattr(defaults, key) for key, value in gains.items()},
        locations={key: cast(YNode, body.get(key)).span for key in INTERNAL_FORCE_GAIN_NAMES if key in body},
    )


def _tensions(ctx: Context, node: YNode | None, contacts: list[str], where: str
              ) -> tuple[dict[str, float | GoalKind], bool, list[str]]:
    """``tensions:``: ``auto``, or pairs -> number / ramp / sinusoid / ``auto`` (plus ``auto: true``)."""
    tensions: dict[str, float | GoalKind] = {}
    auto_pairs: list[str] = []
    if isinstance(node, YScalar) and node.value == fmt.AUTO:
        return tensions, True, auto_pairs
    body = mapping(ctx, node, "tensions")
    if body is None:
        return tensions, False, auto_pairs
    auto_all = boolean(ctx, body.get(fmt.AUTO), "tensions: auto") if fmt.AUTO in body else False
    active = f"contacts of {where}: {', '.join(contacts) or 'none'}"
    for key, (key_node, value_node) in body.items.items():
        if key == fmt.AUTO:
            continue
        names = key.split("-")
        if len(names) != 2 or not all(names):
            ctx.err(key_node, f"tension '{key}': name a pair of contacts as 'a-b'", active)
            continue
        missing = [n for n in names if n not in contacts]
        if missing:
            ctx.err(key_node, f"tension '{key}': '{missing[0]}' is not a contact of {where}",
                    did_you_mean(missing[0], contacts) or active)
            continue
        if names[0] == names[1]:
            ctx.err(key_node, f"tension '{key}': a tension is between two different contacts")
            continue
        if isinstance(value_node, YScalar) and value_node.value == fmt.AUTO:
            if auto_all:
                ctx.err(value_node, f"tension '{key}': every tension is already automatic (`auto: true`)",
                        "give an offset from the automatic value here, or remove the entry")
            else:
                auto_pairs.append(key)
            continue
        if isinstance(value_node, YMap) and any(form in value_node for form in trajectory_goal_kinds()):
            trajectory = goal(ctx, value_node, GoalType.trajectory("tension", _TENSION_SHAPE), f"tension '{key}'")
            if trajectory is not None:
                tensions[key] = trajectory
            continue
        value = number(ctx, value_node, f"tension '{key}'")
        if value is not None:
            tensions[key] = value
    return tensions, auto_all, auto_pairs
