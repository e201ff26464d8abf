"""One merged state checked and built as a :class:`StateSpec`: contacts, task levels, posture, forces, timeout, transitions."""

from __future__ import annotations

from wbosc.behaviors.loading.context import Context
from wbosc.behaviors.loading.inheritance import Merged
from wbosc.behaviors.loading.internal_forces import internal_forces
from wbosc.behaviors.loading.nodes import mapping, sequence, string
from wbosc.behaviors.loading.parameters import number
from wbosc.behaviors.loading.tasks import posture as load_posture
from wbosc.behaviors.loading.tasks import task as load_task
from wbosc.behaviors.loading.transitions import state_ref, transition
from wbosc.behaviors.problems import Span, unknown_name_hint
from wbosc.behaviors.skill import StateSpec, TaskSpec
from wbosc.behaviors.yaml_source import YMap, YScalar, YSeq


#: What a terminal state does not inherit: the skill has ended there, whatever its base did next.
NOT_INHERITED_BY_TERMINAL = ("transitions", "timeout", "on_timeout")


def state(ctx: Context, merged: Merged, state_names: list[str], terminal: frozenset[str] = frozenset()) -> StateSpec:
    name = merged.name
    where = f"state '{name}'"
    items = _items_to_use(ctx, merged, name in terminal, where)
    get = lambda key: items[key][1] if key in items else None  # noqa: E731

    contacts: list[str] = []
    contact_list = sequence(ctx, get("contacts"), f"{where}: contacts")
    for node in contact_list.items if contact_list else []:
        contact = string(ctx, node, f"{where}: contacts")
        if contact is None:
            continue
        if ctx.robot is not None and contact not in ctx.robot.contacts:
            ctx.err(node, f"unknown contact '{contact}' for robot '{ctx.robot.description.name}'",
                    unknown_name_hint(contact, ctx.robot.contacts))
        elif contact in contacts:
            ctx.err(node, f"contact '{contact}' listed twice")
        else:
            contacts.append(contact)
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
        edges.add(str(get("on_timeout").value))
    for index, node in enumerate(transition_list.items if transition_list else []):
        if isinstance(node, YMap) and isinstance(node.get("to"), YScalar):
            edges.add(str(node.get("to").value))
        spec = transition(ctx, node, state_names, task_names, f"{where}: transitions[{index}]")
        if spec is not None:
            transitions.append(spec)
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
    )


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
