"""``base:``: a state merged over its base chain (values replaced, mappings merged, tasks by name)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import cast

from wbosc.behaviors.format import schema as fmt
from wbosc.behaviors.format.loading.context import Context
from wbosc.behaviors.format.loading.nodes import boolean, check_keys, is_null, mapping, sequence, string
from wbosc.behaviors.format.loading.templates import Draft, Item, expand
from wbosc.controller.problems import Span, unknown_name_hint
from wbosc.controller.yaml_source import YMap, YNode


@dataclass
class Merged:
    """A state after ``base:`` merging, not yet checked."""

    name: str
    span: Span
    items: dict[str, Item]  # every key but tasks
    levels: list[list[Draft]]
    base: str | None = None
    abstract: bool = False
    own_keys: frozenset[str] = frozenset()  # keys the state sets itself (the others are inherited)


def merged_state(ctx: Context, name: str, stack: tuple[str, ...] = ()) -> Merged | None:
    """State ``name`` of ``ctx.raw_states`` merged over its base chain (memoised in ``ctx.merged``)."""
    if name in ctx.merged:
        return ctx.merged[name]
    _, node = ctx.raw_states[name]
    raw = mapping(ctx, node, f"state '{name}'")
    if raw is None:
        ctx.merged[name] = None
        return None
    check_keys(ctx, raw, fmt.STATE_KEYS, f"state '{name}'")
    own = Merged(
        name=name,
        span=raw.span,
        items={k: v for k, v in raw.items.items() if k not in ("tasks",) + fmt.NOT_INHERITED},
        levels=_parse_levels(ctx, raw.get("tasks"), name),
        abstract=boolean(ctx, raw.get("abstract"), f"state '{name}': abstract"),
    )
    base_node = raw.get("base")
    if base_node is None:
        for level in own.levels:
            for draft in level:
                if fmt.BEFORE_KEY in draft.items:
                    ctx.err(draft.items.pop(fmt.BEFORE_KEY)[0], "before: only in a state with a base "
                            "(without one, the order of `tasks` is the priority order)")
    result = own
    if base_node is not None:
        base_name = string(ctx, base_node, f"state '{name}': base")
        if base_name is not None and base_name not in ctx.raw_states:
            ctx.err(base_node, f"unknown base state '{base_name}'", unknown_name_hint(base_name, ctx.raw_states))
        elif base_name is not None and base_name in stack + (name,):
            cycle = stack + (name, base_name)
            ctx.err(base_node, "base cycle: " + " -> ".join(cycle[cycle.index(base_name):]))
        elif base_name is not None:
            base = merged_state(ctx, base_name, stack + (name,))
            if base is not None:
                result = _merge(ctx, base, own)
            result.base = base_name
    remove = sequence(ctx, raw.get("remove_tasks"), f"state '{name}': remove_tasks")
    for item in remove.items if remove else []:
        task_name = string(ctx, item, "remove_tasks")
        if task_name is None:
            continue
        before = sum(len(level) for level in result.levels)
        result.levels = [[d for d in level if d.name != task_name] for level in result.levels]
        result.levels = [level for level in result.levels if level]
        if sum(len(level) for level in result.levels) == before:
            names = [d.name for level in result.levels for d in level if d.name]
            ctx.err(item, f"remove_tasks: no inherited task '{task_name}'", unknown_name_hint(task_name, names))
    result.own_keys = frozenset(own.items)
    result.items = {k: v for k, v in result.items.items() if not is_null(v[1])}
    for level in result.levels:
        for draft in level:
            draft.items = {k: v for k, v in draft.items.items() if not is_null(v[1])}
            draft.inherited &= set(draft.items)
    ctx.merged[name] = result
    return result


def _parse_levels(ctx: Context, node: YNode | None, state: str) -> list[list[Draft]]:
    """A state's own ``tasks:`` as levels of drafts (``level: [...]`` groups equal priorities)."""
    entries = sequence(ctx, node, f"state '{state}': tasks")
    if entries is None:
        return []
    levels = []
    for index, entry in enumerate(entries.items):
        task = mapping(ctx, entry, f"state '{state}': tasks[{index}]")
        if task is None:
            continue
        if fmt.LEVEL_KEY in task:
            extra = [k for k in task.items if k != fmt.LEVEL_KEY]
            for key in extra:
                ctx.err(task.items[key][0], f"unknown key '{key}' next to 'level'",
                        "a level entry holds only `level: [tasks]`; did you mean to indent it?")
            group = sequence(ctx, task.get(fmt.LEVEL_KEY), f"state '{state}': level")
            level = []
            for sub_index, sub in enumerate(group.items if group else []):
                sub_task = mapping(ctx, sub, f"state '{state}': level[{sub_index}]")
                if sub_task is None:
                    continue
                if fmt.LEVEL_KEY in sub_task:
                    ctx.err(sub_task.items[fmt.LEVEL_KEY][0], "levels cannot be nested")
                    continue
                draft = expand(ctx, sub_task, f"state '{state}'")
                if draft is not None:
                    level.append(draft)
            if group is not None and not group.items:
                ctx.err(group, "an empty level: list at least one task")
            if level:
                levels.append(level)
        else:
            draft = expand(ctx, task, f"state '{state}'")
            if draft is not None:
                levels.append([draft])
    return levels


def _merge(ctx: Context, base: Merged, own: Merged) -> Merged:
    """``own`` on top of ``base``: plain values overwritten, mappings merged, tasks by name; the base's
    entry actions (``start_motion``) are its own."""
    items = {key: value for key, value in base.items.items() if key not in fmt.ENTRY_ACTIONS}
    for key, (key_node, value) in own.items.items():
        if key in items and isinstance(items[key][1], YMap) and isinstance(value, YMap):
            items[key] = (key_node, _merge_maps(cast(YMap, items[key][1]), value))
        else:
            items[key] = (key_node, value)
    levels = [[Draft(dict(d.items), d.span, d.template, set(d.inherited)) for d in level] for level in base.levels]
    index = {d.name: d for level in levels for d in level if d.name}
    moves: list[tuple[Draft, YNode]] = []
    for level in own.levels:
        new_level = []
        for draft in level:
            before = draft.items.pop(fmt.BEFORE_KEY, None)
            inherited = index.get(draft.name) if draft.name else None
            if inherited is None:
                target = draft
                new_level.append(draft)
            else:
                own_keys = set(draft.items) - draft.inherited
                inherited.inherited = (inherited.inherited | set(inherited.items)) - own_keys
                inherited.items.update({k: v for k, v in draft.items.items()
                                        if k in own_keys or k not in inherited.items})
                inherited.span = draft.span
                if draft.template:
                    inherited.template = draft.template
                target = inherited
            if before is not None:
                moves.append((target, before[1]))
        if new_level:
            levels.append(new_level)
    for draft, before_node in moves:  # `before: NAME`: own level just above NAME's level
        anchor = string(ctx, before_node, f"task '{draft.name}': before")
        if anchor is None:
            continue
        levels = [[d for d in level if d is not draft] for level in levels]
        levels = [level for level in levels if level]
        position = next((i for i, level in enumerate(levels) if any(d.name == anchor for d in level)), None)
        if position is None:
            names = [d.name for level in levels for d in level if d.name]
            ctx.err(before_node, f"before: no task '{anchor}' in state '{own.name}'", unknown_name_hint(anchor, names))
            levels.append([draft])
        else:
            levels.insert(position, [draft])
    return Merged(own.name, own.span, items, levels, base.name, own.abstract)


def _merge_maps(base: YMap, own: YMap, whole_values: bool = False) -> YMap:
    """Deep merge for state keys (``posture``, ``internal_forces``); a ``goal`` is replaced whole, and so
    is each tension of ``internal_forces.tensions`` (a child's sinusoid replaces a base's ramp)."""
    items = dict(base.items)
    for key, (key_node, value) in own.items.items():
        mergeable = key in items and isinstance(items[key][1], YMap) and isinstance(value, YMap)
        if mergeable and key != "goal" and not whole_values:
            items[key] = (key_node, _merge_maps(cast(YMap, items[key][1]), cast(YMap, value),  # mergeable: both maps
                                                whole_values=key == "tensions"))
        else:
            items[key] = (key_node, value)
    return YMap(own.span, items)
