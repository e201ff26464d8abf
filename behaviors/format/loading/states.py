"""One merged state checked and built as a :class:`StateSpec`: contacts, task levels, posture, forces, timeout, transitions."""  # noqa: E501 (docstring: rewrapping would change its text)

from __future__ import annotations

import math
from typing import TYPE_CHECKING, cast

from wbosc.behaviors.format import schema as fmt
from wbosc.behaviors.format.loading.context import BAD, Context
from wbosc.behaviors.format.loading.inheritance import Merged
from wbosc.behaviors.format.loading.internal_forces import internal_forces
from wbosc.behaviors.format.loading.nodes import check_keys, is_number, mapping, require, sequence, string
from wbosc.behaviors.format.loading.parameters import number, resolve
from wbosc.behaviors.format.loading.tasks import posture as load_posture
from wbosc.behaviors.format.loading.tasks import task as load_task
from wbosc.behaviors.format.loading.transitions import breakpoints, state_ref, transition
from wbosc.behaviors.format.skill import ContactSupportDecl, StateSpec, TaskSpec
from wbosc.controller.problems import Span, unknown_name_hint
from wbosc.controller.yaml_source import YMap, YNode, YScalar, YSeq
from wbosc.primitives.action_primitive import level_conflict

if TYPE_CHECKING:
    from wbosc.primitives.task import Task

#: What a terminal state does not inherit: the skill has ended there, whatever its base did next.
NOT_INHERITED_BY_TERMINAL = ("transitions", "timeout", "on_timeout")


def state(ctx: Context, merged: Merged, state_names: list[str], terminal: frozenset[str] = frozenset()) -> StateSpec:
    name = merged.name
    where = f"state '{name}'"
    items = _items_to_use(ctx, merged, name in terminal, where)
    get = lambda key: items[key][1] if key in items else None  # noqa: E731 (a one-line accessor of items)

    contacts: list[str] = []
    supports: dict[str, ContactSupportDecl] = {}
    contact_list = sequence(ctx, get("contacts"), f"{where}: contacts")
    for node in contact_list.items if contact_list else []:
        entry = _contact(ctx, node, where)
        if entry is None:
            continue
        contact, support = entry
        if contact in contacts:
            ctx.err(node, f"contact '{contact}' listed twice")
            continue
        if _shares_a_body(ctx, node, contact, contacts):
            continue
        contacts.append(contact)
        if support is not None:
            supports[contact] = support
    if not contacts and not merged.abstract:
        ctx.warn(merged.span, f"{where} has no contacts: nothing supports the robot")

    levels: list[tuple[TaskSpec, ...]] = []
    seen: dict[str, Span] = {}
    broken: list[str] = []  # named tasks with errors: conditions may still refer to them
    for priority, level in enumerate(merged.levels):
        built = []
        for draft in level:
            spec = load_task(ctx, draft, priority, where)
            if spec is None:
                if draft.name:
                    broken.append(draft.name)
                continue
            if spec.name in seen:
                ctx.err(draft.items["name"][1], f"duplicate task name '{spec.name}' in {where} "
                                                f"(first at line {seen[spec.name].line})")
                continue
            seen[spec.name] = draft.items["name"][1].span
            built.append(spec)
        if built:
            _check_level_kinds(ctx, built)
            levels.append(tuple(built))

    posture = None
    posture_map = mapping(ctx, get("posture"), f"{where}: posture")
    if posture_map is not None:
        posture = load_posture(ctx, posture_map, len(levels), where)
        if posture is None:
            broken.append("posture")
        if posture is not None and posture.name in seen:
            ctx.err(posture_map, f"a task of {where} is already called '{posture.name}'")

    forces = internal_forces(ctx, get("internal_forces"), contacts, where)
    start_motion = _start_motion(ctx, get("start_motion"), where)
    timeout = number(ctx, get("timeout"), f"{where}: timeout", 0.0, exclusive=True)
    on_timeout = state_ref(ctx, get("on_timeout"), state_names, f"{where}: on_timeout")
    if on_timeout is not None and get("timeout") is None:
        ctx.err(items["on_timeout"][0], f"{where}: on_timeout needs a timeout")

    task_names = [t.name for level in levels for t in level] + ([posture.name] if posture else [])
    task_names += [n for n in broken if n not in task_names]
    transitions = []
    transition_list = sequence(ctx, get("transitions"), f"{where}: transitions")
    edges = ctx.edges.setdefault(name, set())
    if isinstance(get("on_timeout"), YScalar):
        edges.add(str(cast(YScalar, get("on_timeout")).value))
    for index, node in enumerate(transition_list.items if transition_list else []):
        if isinstance(node, YMap) and isinstance(node.get("to"), YScalar):
            edges.add(str(cast(YScalar, node.get("to")).value))
        transition_spec = transition(ctx, node, state_names, task_names, f"{where}: transitions[{index}]")
        if transition_spec is not None:
            transitions.append(transition_spec)
    pause_when = breakpoints(ctx, get("pause_when"), task_names, f"{where}: pause_when")
    description = get("description")
    return StateSpec(
        name=name,
        contacts=tuple(contacts),
        levels=tuple(levels),
        posture=posture,
        internal_forces=forces,
        transitions=tuple(transitions),
        timeout=timeout,
        on_timeout=on_timeout,
        span=merged.span,
        base=merged.base,
        description=str(description.value) if isinstance(description, YScalar) else "",
        abstract=merged.abstract,
        supports=supports,
        start_motion=start_motion,
        pause_when=pause_when,
    )


def _shares_a_body(ctx: Context, node: YNode, contact: str, listed: list[str]) -> bool:
    """Report (and return True) when ``contact`` is on the rigid body of a contact already listed
    (the same joint moves both: the same link, or links welded by fixed joints). Two contacts on one
    rigid body constrain it twice, J_s loses rank (Eq 5: no Λ_s) and every tick of the state would
    be refused."""
    if ctx.robot is None:
        return False
    model = ctx.robot.model
    body = model.rigid_body_of(f"contact:{contact}")
    for other in listed:
        if model.rigid_body_of(f"contact:{other}") == body:
            ctx.err(node, f"contacts '{other}' and '{contact}' are on one rigid body (moved by "
                          f"'{body}'): two contacts on one body constrain it twice (the support Jacobian "
                          "loses rank)",
                    "keep one of them (a flat contact already holds the whole body)")
            return True
    return False


def _check_level_kinds(ctx: Context, level: list[TaskSpec]) -> None:
    """Tasks of one level must be of one kind (:func:`level_conflict`): the first task of another
    kind than the level's first is reported at its position (the states that inherit the level
    repeat the same problem, which the report shows once). The engine would refuse the level when
    the state is entered or, for a repulsion task, when its obstacle first comes near."""
    first = level[0]
    for spec in level[1:]:
        conflict = level_conflict([cast("type[Task]", ctx.registry[first.type]),
                                   cast("type[Task]", ctx.registry[spec.type])])
        if conflict is not None:
            ctx.err(spec.span, f"task '{spec.name}' ({spec.type}) cannot share a level with "
                               f"'{first.name}' ({first.type}): the level {conflict}",
                    "give each its own level (a list entry of `tasks:`); a repulsion task goes above "
                    "the tasks it protects")
            return


def _contact(ctx: Context, node: YNode, where: str) -> tuple[str, ContactSupportDecl | None] | None:
    """One entry of ``contacts:``: a name, or ``{name, on?, normal?}``; None when it names no contact."""
    body = node if isinstance(node, YMap) else None
    name_node = body.get("name") if body is not None else node
    if body is not None:
        check_keys(ctx, body, fmt.CONTACT_KEYS, f"{where}: contact")
        if not require(ctx, body, ("name",), f"{where}: contact"):
            return None
    contact = string(ctx, name_node, f"{where}: contacts")
    if contact is None:
        return None
    kind = ctx.robot.contacts.get(contact) if ctx.robot is not None else None
    if ctx.robot is not None and kind is None:
        assert name_node is not None  # the name was read from it
        ctx.err(name_node, f"unknown contact '{contact}' for robot '{ctx.robot.description.name}'",
                unknown_name_hint(contact, ctx.robot.contacts))
        return None
    if body is None or ("on" not in body and "normal" not in body):
        return contact, None
    # a bad `on` or `normal` is reported and the contact kept without it (no errors cascading from it)
    on = string(ctx, body.get("on"), f"contact '{contact}': on") if "on" in body else None
    if on is not None and on not in ctx.scene_names:
        ctx.err(cast(YNode, body.get("on")), f"contact '{contact}': on: no scene object '{on}'",
                unknown_name_hint(on, ctx.scene_names) if ctx.scene_names else "the skill has no scene objects")
        return contact, None
    normal = None
    if "normal" in body:
        if kind == "flat":
            ctx.err(body.items["normal"][0], f"contact '{contact}' is flat: its normal is its own surface's",
                    "give `normal:` to point contacts only; a flat contact on a moving object takes `on:`")
            return contact, None
        value = resolve(ctx, cast(YNode, body.get("normal")))
        if value is BAD:
            return contact, None
        length = math.sqrt(sum(v * v for v in value)) if isinstance(value, list) and len(value) == 3 \
            and all(is_number(v) for v in value) else 0.0
        if not length > 0:
            ctx.err(cast(YNode, body.get("normal")), f"contact '{contact}': normal: expected a non-zero [x, y, z]")
            return contact, None
        normal = tuple(float(v) / length for v in value)
    elif on is None:
        return contact, None
    return contact, ContactSupportDecl(on, normal, body.span)  # type: ignore[arg-type]  # three components (checked above)


def _start_motion(ctx: Context, node: YNode | None, where: str) -> tuple[str, ...]:
    """``start_motion:``: a scene object name or a list of them, each with a scripted motion."""
    if node is None:
        return ()
    items = node.items if isinstance(node, YSeq) else [node]
    names = []
    for item in items:
        name = string(ctx, item, f"{where}: start_motion")
        if name is None:
            continue
        if name not in ctx.moving_objects:
            ctx.err(item, f"{where}: start_motion: '{name}' is not a scene object with a `motion:`",
                    unknown_name_hint(name, ctx.moving_objects) if ctx.moving_objects
                    else "give a mocap scene object a `motion:` to start")
            continue
        names.append(name)
    return tuple(names)


def _items_to_use(ctx: Context, merged: Merged, terminal: bool, where: str) -> dict:
    """The merged keys of a state. A terminal state drops the transitions and timeout it would
    inherit (the skill has succeeded there; transitions it lists itself stay, e.g. to loop a
    demo). An inherited transition back to the state itself, which would re-enter it (clock and
    goals restarted) each time it holds, is warned about."""
    items = merged.items
    inherited = {key for key in items if key not in merged.own_keys}
    if terminal:
        return {k: v for k, v in items.items() if k not in NOT_INHERITED_BY_TERMINAL or k not in inherited}
    transitions = items.get("transitions")
    if transitions is not None and "transitions" in inherited and isinstance(transitions[1], YSeq):
        for node in transitions[1].items:
            target = node.get("to") if isinstance(node, YMap) else None
            if isinstance(target, YScalar) and str(target.value) == merged.name:
                ctx.warn(node, f"{where} inherits from '{merged.base}' a transition to itself: it re-enters "
                               f"'{merged.name}' (clock and goals restarted) each time the condition holds",
                         "give the state its own `transitions:` (`[]` for none)")
    return items
