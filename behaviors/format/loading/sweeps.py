"""``sweep:``: parameters, their values and distributions, checked against the skill; a :class:`SweepSpec`.

Parameter names come from :data:`~wbosc.behaviors.format.sweeps.SWEEP_PARAMETERS` (did-you-mean
hints), each value is checked for its kind (a number, a link of the robot, a mocap object of the
scene, a direction) and a parameter is varied in one place only (grid, random or set). Used for a
skill's own ``sweep:`` (:mod:`~wbosc.behaviors.format.loading.skill_file`) and for sweep files
(:mod:`wbosc.behaviors.format.sweep_file`).
"""

from __future__ import annotations

import math
from typing import cast

import numpy as np

from wbosc.behaviors.format.expectations import METRIC_FIGURES, TIMING_FIGURES
from wbosc.behaviors.format.loading.context import BAD, Context
from wbosc.behaviors.format.loading.nodes import check_keys, is_number, mapping, sequence
from wbosc.behaviors.format.loading.parameters import number, resolve
from wbosc.behaviors.format.sweeps import (
    DISTRIBUTIONS,
    GRID_FORMS,
    LINK,
    MAP_KEYS,
    NUMBER,
    OBJECT,
    RANDOM_KEYS,
    SWEEP_KEYS,
    SWEEP_PARAMETERS,
    Distribution,
    MarginMap,
    SweepSpec,
    check_value,
)
from wbosc.controller.problems import one_of, unknown_name_hint
from wbosc.controller.yaml_source import YMap, YNode, YScalar, kind

#: More cases than this is a typo in a range, not a sweep.
MAX_CASES = 100_000


def load_sweep(ctx: Context, node: YNode | None) -> SweepSpec | None:
    """The sweep of ``sweep:`` (None when absent or wrong; problems go to ``ctx``). ``ctx`` must
    know the robot and the scene (names are checked against them)."""
    block = mapping(ctx, node, "sweep")
    if block is None:
        return None
    check_keys(ctx, block, SWEEP_KEYS, "sweep")
    errors = len(ctx.problems.errors)
    used: dict[str, str] = {}  # parameter -> where it is given (grid, random, set)
    grid = _grid(ctx, block.get("grid"), used)
    count, seed, draws = _random(ctx, block.get("random"), used)
    fixed = _fixed(ctx, block.get("set"), used)
    duration = number(ctx, block.get("duration"), "sweep: duration", minimum=0.0, exclusive=True)
    _check_support(ctx, block, used)
    varying = [name for name, _ in grid] + [name for name, _ in draws]
    maps = _maps(ctx, block.get("maps"), varying)
    cases = math.prod(len(values) for _, values in grid) * max(count, 1)
    if cases > MAX_CASES:
        ctx.err(block, f"sweep: {cases} cases, more than {MAX_CASES}", "check the grid's ranges")
    if len(ctx.problems.errors) > errors:
        return None
    return SweepSpec(tuple(grid), tuple(draws), count, seed, tuple(fixed), duration, tuple(maps), block.span)


def _parameter(ctx: Context, key: YScalar, used: dict[str, str], where: str) -> str | None:
    name = str(key.value)
    if name not in SWEEP_PARAMETERS:
        ctx.err(key, f"{where}: unknown parameter '{name}'", unknown_name_hint(name, SWEEP_PARAMETERS))
        return None
    if name in used:
        ctx.err(key, f"{where}: '{name}' is already given in {used[name]}", "give each parameter in one place")
        return None
    used[name] = where.removeprefix("sweep: ")
    return name


def _value(ctx: Context, parameter: str, node: YNode, where: str) -> object:
    """A checked value of ``parameter`` (``BAD`` after an error): kind, range, and the robot's or
    scene's names."""
    value = resolve(ctx, node)
    if value is BAD:
        return BAD
    problem = check_value(parameter, value)
    if problem:
        ctx.err(node, f"{where}: {parameter}: {problem}, got {kind(node)}")
        return BAD
    kind_of = SWEEP_PARAMETERS[parameter][0]
    if kind_of == LINK and ctx.robot is not None and value not in ctx.robot.links:
        ctx.err(node, f"{where}: {parameter}: '{value}' is not a link of the robot",
                unknown_name_hint(value, sorted(n for n in ctx.robot.links if n.endswith("_link"))))
        return BAD
    if kind_of == OBJECT and value not in ctx.moving_objects:
        ctx.err(node, f"{where}: {parameter}: '{value}' is not a scene object with a motion",
                unknown_name_hint(value, ctx.moving_objects))
        return BAD
    if kind_of == "integer":
        return int(value)
    return float(value) if is_number(value) else value


def _grid(ctx: Context, node: YNode | None, used: dict[str, str]) -> list[tuple[str, tuple]]:
    entries = mapping(ctx, node, "sweep: grid")
    grid = []
    for key, (key_node, values_node) in entries.items.items() if entries else ():
        name = _parameter(ctx, key_node, used, "sweep: grid")
        if name is None:
            continue
        where = f"sweep: grid: {key}"
        if isinstance(values_node, YMap):
            values = _generated(ctx, name, values_node, where)
        else:
            listed = sequence(ctx, values_node, where)
            values = [_value(ctx, name, item, where) for item in listed.items] if listed else []
            if listed is not None and not listed.items:
                ctx.err(listed, f"{where}: give at least one value")
        if values and BAD not in values:
            grid.append((name, tuple(values)))
    return grid


def _generated(ctx: Context, name: str, node: YMap, where: str) -> list:
    """``{range: [start, stop, step?]}`` or ``{linspace: [first, last, count]}``."""
    check_keys(ctx, node, GRID_FORMS, where)
    if len(node.items) != 1 or not set(node.items) <= set(GRID_FORMS):
        ctx.err(node, f"{where}: expected a list of values, {{range: [...]}} or {{linspace: [...]}}")
        return []
    form, (_, arguments_node) = next(iter(node.items.items()))
    arguments = resolve(ctx, arguments_node)
    if arguments is BAD:
        return []
    counts = (2, 3) if form == "range" else (3,)
    if not (isinstance(arguments, list) and len(arguments) in counts and all(is_number(a) for a in arguments)):
        ctx.err(arguments_node, f"{where}: {form}: expected {' or '.join(map(str, counts))} numbers, got "
                                f"{kind(arguments_node)}", GRID_FORMS[form])
        return []
    if form == "range":
        start, stop, step = (*arguments, 1)[:3]
        if step == 0:
            ctx.err(arguments_node, f"{where}: range: the step must be non-zero")
            return []
        if (stop - start) / step > MAX_CASES:
            ctx.err(arguments_node, f"{where}: range: more than {MAX_CASES} values", "check start, stop and step")
            return []
        values = np.arange(start, stop, step).tolist()
    else:
        first, last, count = arguments
        if not (float(count).is_integer() and 1 <= count <= MAX_CASES):
            ctx.err(arguments_node, f"{where}: linspace: the count must be a whole number from 1 to {MAX_CASES}")
            return []
        values = np.linspace(first, last, int(count)).tolist()
    if not values:
        ctx.err(arguments_node, f"{where}: {form} gives no values")
        return []
    problems = {check_value(name, value) for value in values} - {""}
    if problems:
        ctx.err(arguments_node, f"{where}: {name}: {sorted(problems)[0]} ({form} {arguments})")
        return []
    return [int(v) if SWEEP_PARAMETERS[name][0] == "integer" else float(v) for v in values]


def _random(ctx: Context, node: YNode | None, used: dict[str, str]) -> tuple[int, int, list[tuple[str, Distribution]]]:
    block = mapping(ctx, node, "sweep: random")
    if block is None:
        return 0, 0, []
    check_keys(ctx, block, RANDOM_KEYS, "sweep: random")
    count = _whole(ctx, block.get("count"), "sweep: random: count", 1)
    seed = _whole(ctx, block.get("seed"), "sweep: random: seed", 0) if "seed" in block else 0
    if "count" not in block:
        ctx.err(block, "sweep: random: missing required key 'count'")
    draws = []
    entries = mapping(ctx, block.get("draw"), "sweep: random: draw")
    if "draw" not in block:
        ctx.err(block, "sweep: random: missing required key 'draw'", "e.g. draw: {mass_error: {uniform: [-0.1, 0.1]}}")
    for key, (key_node, value) in entries.items.items() if entries else ():
        name = _parameter(ctx, key_node, used, "sweep: random")
        if name is not None:
            distribution = _distribution(ctx, name, value, f"sweep: random: draw: {key}")
            if distribution is not None:
                draws.append((name, distribution))
    return count or 0, seed or 0, draws


def _distribution(ctx: Context, name: str, node: YNode, where: str) -> Distribution | None:
    entry = mapping(ctx, node, where)
    if entry is None:
        return None
    check_keys(ctx, entry, DISTRIBUTIONS, where)
    if len(entry.items) != 1 or not set(entry.items) <= set(DISTRIBUTIONS):
        ctx.err(entry, f"{where}: expected one distribution", one_of(DISTRIBUTIONS))
        return None
    form, (_, arguments_node) = next(iter(entry.items.items()))
    if form == "choice":
        listed = sequence(ctx, arguments_node, f"{where}: choice")
        if listed is None or not listed.items:
            if listed is not None:
                ctx.err(listed, f"{where}: choice: give at least one value")
            return None
        values = [_value(ctx, name, item, f"{where}: choice") for item in listed.items]
        return None if BAD in values else Distribution(form, tuple(values))
    arguments = resolve(ctx, arguments_node)
    if arguments is BAD:
        return None
    if not (isinstance(arguments, list) and len(arguments) == 2 and all(is_number(a) for a in arguments)):
        ctx.err(arguments_node, f"{where}: {form}: expected two numbers, got {kind(arguments_node)}",
                DISTRIBUTIONS[form])
        return None
    if SWEEP_PARAMETERS[name][0] != NUMBER and not (form == "integers" and SWEEP_PARAMETERS[name][0] == "integer"):
        ctx.err(entry, f"{where}: {name} is drawn with choice: [...]" if SWEEP_PARAMETERS[name][0] != "integer"
                else f"{where}: {name} is a whole number: draw it with integers: [low, high] or choice")
        return None
    low, high = arguments
    if form == "normal" and high < 0 or form != "normal" and high < low:
        ctx.err(arguments_node, f"{where}: {form}: " + ("the std must be >= 0" if form == "normal"
                                                        else "high must be >= low"))
        return None
    lowest = SWEEP_PARAMETERS[name][1]
    if lowest is not None and (form == "normal" or low < lowest):
        ctx.err(arguments_node, f"{where}: {name} must be >= {lowest:g}: draw it from a range that stays there",
                "normal draws are unbounded: use uniform" if form == "normal" else "")
        return None
    return Distribution(form, (float(low), float(high)) if form != "integers" else (int(low), int(high)))


def _fixed(ctx: Context, node: YNode | None, used: dict[str, str]) -> list[tuple[str, object]]:
    entries = mapping(ctx, node, "sweep: set")
    fixed = []
    for key_node, value in entries.items.values() if entries else ():
        name = _parameter(ctx, key_node, used, "sweep: set")
        if name is not None:
            checked = _value(ctx, name, value, "sweep: set")
            if checked is not BAD:
                fixed.append((name, checked))
    return fixed


def _check_support(ctx: Context, block: YMap, used: dict[str, str]) -> None:
    """``support.*`` without ``support.object`` needs exactly one scene object with a motion."""
    if any(name.startswith("support.") for name in used) and "support.object" not in used \
            and len(ctx.moving_objects) != 1:
        ctx.err(block, "sweep: support motion: say which object with support.object" if ctx.moving_objects
                else "sweep: support motion: the scene has no object with a `motion:` to vary",
                one_of(ctx.moving_objects) if ctx.moving_objects else "give a mocap object a motion: {sinusoid: ...}")


def _maps(ctx: Context, node: YNode | None, varying: list[str]) -> list[MarginMap]:
    listed = sequence(ctx, node, "sweep: maps")
    maps = []
    for item in listed.items if listed else ():
        entry = mapping(ctx, item, "sweep: maps")
        if entry is None:
            continue
        check_keys(ctx, entry, MAP_KEYS, "sweep: maps")
        axes = []
        for axis in ("x", "y"):
            axis_node = entry.get(axis)
            if axis_node is None:
                ctx.err(entry, f"sweep: maps: missing required key '{axis}'")
            elif not (isinstance(axis_node, YScalar) and axis_node.value in varying):
                ctx.err(axis_node, f"sweep: maps: {axis}: expected a parameter the sweep varies",
                        unknown_name_hint(str(getattr(axis_node, "value", "")), varying))
            else:
                axes.append(str(axis_node.value))
        figure_node = entry.get("figure")
        figure = None
        if figure_node is not None:
            figure = figure_node.value if isinstance(figure_node, YScalar) else None
            head = str(figure).split(".")[0]
            if not isinstance(figure, str) or head not in METRIC_FIGURES or head in TIMING_FIGURES:
                ctx.err(figure_node, "sweep: maps: figure: expected a figure of metrics.json (a dotted path)",
                        unknown_name_hint(head, METRIC_FIGURES))
                continue
        if len(axes) == 2:
            maps.append(MarginMap(axes[0], axes[1], cast("str | None", figure), entry.span))  # a str (checked) or None
    return maps


def _whole(ctx: Context, node: YNode | None, what: str, minimum: int) -> int | None:
    value = number(ctx, node, what, minimum=float(minimum))
    if value is None:
        return None
    if not value.is_integer():
        ctx.err(node, f"{what}: expected a whole number, got {value:g}")  # type: ignore[arg-type]  # a value was read from it
        return None
    return int(value)

