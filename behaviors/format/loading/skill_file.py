"""The whole file: top-level keys, the stages in order, unused templates and the state machine's reachability."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import cast

from wbosc.behaviors.format import schema as fmt
from wbosc.behaviors.format.loading.context import BAD, Context
from wbosc.behaviors.format.loading.default_limits import default_limits, with_default_limits
from wbosc.behaviors.format.loading.expectations import load_expectations
from wbosc.behaviors.format.loading.inheritance import merged_state
from wbosc.behaviors.format.loading.nodes import check_keys, mapping, sequence
from wbosc.behaviors.format.loading.parameters import load_parameters, resolve
from wbosc.behaviors.format.loading.robot import load_robot
from wbosc.behaviors.format.loading.scene import load_scene
from wbosc.behaviors.format.loading.schema_check import check_schema
from wbosc.behaviors.format.loading.states import state
from wbosc.behaviors.format.loading.sweeps import load_sweep
from wbosc.behaviors.format.loading.tasks import task
from wbosc.behaviors.format.loading.templates import expand, load_templates
from wbosc.behaviors.format.loading.transitions import state_ref
from wbosc.behaviors.format.skill import Skill, StateSpec
from wbosc.controller.plant import PhysicsOptions
from wbosc.controller.problems import Problems
from wbosc.controller.yaml_source import YMap, YNode, YScalar, kind, read_text, read_yaml


def load_file(file: str, problems: Problems, registry: Mapping[str, object] | None, text: str | None) -> Skill | None:
    """The skill in ``file`` (or ``text``), or None when ``problems`` got an error."""
    ctx = Context(file, problems)
    if text is None:
        text = read_text(file, problems)
        if text is None:
            return None
    root = read_yaml(file, problems, text)
    if root is None:
        return None
    if not isinstance(root, YMap):
        ctx.err(root, f"a skill file is a mapping (robot:, states:, ...), got {kind(root)}")
        return None
    try:
        ctx.types = fmt.task_type_schemas(registry)
        if registry is None:
            from wbosc.primitives.registry import TASK_TYPES  # noqa: PLC0415 (imports every task type: only when no registry was given)
            ctx.registry = TASK_TYPES
        else:
            ctx.registry = registry
    except fmt.RegistryUnavailable as exc:
        ctx.err(root, str(exc))
        return None
    check_keys(ctx, root, fmt.TOP_KEYS, "the skill")
    for key in fmt.REQUIRED_TOP:
        if key not in root:
            ctx.err(root, f"missing required top-level key '{key}'")

    robot = load_robot(ctx, root.get("robot"))
    scene = load_scene(ctx, root.get("scene"))
    physics = _physics(ctx, root.get("physics"))
    model_rate = _model_rate(ctx, root.get("model_rate"))
    guard = _guard(ctx, root.get("guard"))
    load_parameters(ctx, root.get("parameters"))
    load_templates(ctx, root.get("templates"))

    states_map = mapping(ctx, root.get("states"), "states")
    if states_map is not None:
        if not states_map.items:
            ctx.err(states_map, "states: define at least one state")
        ctx.raw_states = dict(states_map.items)
    for name in ctx.raw_states:
        merged_state(ctx, name)
    state_names = [n for n, m in ctx.merged.items() if m is None or not m.abstract]
    terminal = []
    terminal_list = sequence(ctx, root.get("terminal"), "terminal")
    for node in terminal_list.items if terminal_list else []:
        target = state_ref(ctx, node, state_names, "terminal")
        if target is not None:
            terminal.append(target)
    states: dict[str, StateSpec] = {}
    for name in ctx.raw_states:
        merged = ctx.merged.get(name)
        if merged is not None:
            states[name] = state(ctx, merged, state_names, frozenset(terminal))
    limits = default_limits(ctx, root.get("joint_limits"), root.span, model_rate)
    states = {name: with_default_limits(ctx, spec, limits) for name, spec in states.items()}

    initial = None
    if "initial_state" in root:
        initial = state_ref(ctx, root.get("initial_state"), state_names, "initial_state")

    for template, (key_node, _) in (cast(YMap, root.get("templates")).items.items()
                                    if isinstance(root.get("templates"), YMap) else []):
        if template not in ctx.used_templates:
            ctx.warn(key_node, f"template '{template}' is never used")
            if template in ctx.templates:  # else it is not a mapping, which is reported already
                _check_template(ctx, template)
    if initial is not None:
        _check_reachability(ctx, initial, states, terminal)
    expectations = load_expectations(ctx, root.get("expect"), states)
    sweep = load_sweep(ctx, root.get("sweep"))

    name_node = root.get("name")
    description = root.get("description")
    if problems.errors or initial is None:
        return None
    assert ctx.robot is not None, "a skill whose robot did not load has an error"
    return Skill(
        name=str(name_node.value) if isinstance(name_node, YScalar) else Path(file).stem,
        path=file,
        robot=robot,
        description=str(description.value) if isinstance(description, YScalar) else "",
        scene=tuple(scene),
        parameters=dict(ctx.params),
        initial_state=initial,
        states=states,
        terminal=tuple(terminal),
        span=root.span,
        loaded_robot=ctx.robot.loaded,
        warnings=tuple(problems.warnings),
        physics=physics,
        model_rate=model_rate,
        guard=guard,
        expectations=expectations,
        sweep=sweep,
        source=text,
    )


def _physics(ctx: Context, node: YNode | None) -> PhysicsOptions:
    """``physics:``: contact solver settings (checked against the schema)."""
    if node is None:
        return PhysicsOptions()
    plain = resolve(ctx, node)
    if plain is BAD or not check_schema(ctx, fmt.PHYSICS_SCHEMA, plain, node, "physics"):
        return PhysicsOptions()
    if isinstance(plain.get("noslip_iterations"), float):  # the schema's integer admits 3.0 (and -0.0)
        plain = {**plain, "noslip_iterations": int(plain["noslip_iterations"])}
    return PhysicsOptions(**plain)


def _model_rate(ctx: Context, node: YNode | None) -> float | None:
    """``model_rate:``: a positive rate (Hz) that divides the servo rate."""
    if node is None:
        return None
    plain = resolve(ctx, node)
    if plain is BAD or not check_schema(ctx, fmt.MODEL_RATE_SCHEMA, plain, node, "model_rate"):
        return None
    ratio = fmt.SERVO_RATE_HZ / plain
    if abs(ratio - round(ratio)) > 1e-9 * ratio:
        ctx.err(node, f"model_rate: {plain:g} Hz does not divide the {fmt.SERVO_RATE_HZ:g} Hz servo rate; "
                      "use e.g. 500, 250 or 100")
        return None
    return float(plain)


def _guard(ctx: Context, node: YNode | None) -> bool:
    """``guard:``: true or false (default false)."""
    if node is None:
        return False
    plain = resolve(ctx, node)
    if plain is BAD or not check_schema(ctx, fmt.GUARD_SCHEMA, plain, node, "guard"):
        return False
    return bool(plain)


def _check_template(ctx: Context, name: str) -> None:
    """An unused template is still checked (as a task of its own)."""
    draft = expand(ctx, ctx.templates[name], f"template '{name}'")
    if draft is None:
        return
    if "name" not in draft.items:
        draft.items["name"] = (YScalar(draft.span, "name"), YScalar(draft.span, name))
    if "type" in draft.items:
        task(ctx, draft, 0, f"template '{name}'")


def _check_reachability(ctx: Context, initial: str, states: dict[str, StateSpec], terminal: list[str]) -> None:
    reached, frontier = {initial}, [initial]
    while frontier:
        for target in ctx.edges.get(frontier.pop(), ()):
            if target not in reached:
                reached.add(target)
                frontier.append(target)
    for name, spec in states.items():
        key = ctx.raw_states[name][0]
        if spec.abstract:
            continue
        if name not in reached:
            ctx.warn(key, f"state '{name}' is unreachable from initial_state '{initial}'")
    if terminal and not any(t in reached for t in terminal):
        ctx.warn(ctx.raw_states[terminal[0]][0], "no terminal state is reachable: the skill can never succeed")
