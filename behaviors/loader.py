"""Load a skill file: safe YAML -> checked, merged, resolved :class:`~behaviors.skill.Skill`.

Pipeline (each stage keeps going after a problem, so one run reports everything):

1. :mod:`behaviors.yaml_source` reads the file safely into positioned nodes;
2. top-level keys, the robot (its real description and Pinocchio model), scene, parameters and
   templates are checked;
3. each state's ``base:`` chain is merged (cycles reported), ``use:`` templates are expanded and
   ``$parameters`` substituted;
4. every state is checked and turned into a :class:`StateSpec`: task types and keys against the
   task registry (``CONFIG_SCHEMA``), names against the robot and the scene, each task built once
   with ``from_config`` on the real robot model, transitions and conditions against the states and
   tasks they name;
5. the state machine is checked (initial state, terminal states, reachability).

Use :func:`load_skill` (raises :class:`SkillError`) or :func:`check_skill` (returns problems).
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from behaviors import jsonschema_lite
from behaviors import schema as fmt
from behaviors.problems import Problem, Problems, SkillError, Span, did_you_mean, one_of, unknown_name_hint
from behaviors.robot_names import RobotNames, robot_names
from behaviors.skill import (
    After, AllOf, AnyOf, Condition, ConstantGoal, ContactForce, Converged, Event, Fallen, FrameGoal,
    GoalSpec, Infeasible, InternalForceSpec, Not, ObjectGoal, ParameterSpec, RampGoal,
    SceneObjectSpec, SinusoidGoal, Skill, StateSpec, TaskSpec, TransitionSpec, walk_conditions,
)
from behaviors.yaml_source import YMap, YNode, YScalar, YSeq, kind, read_yaml, to_python
from controller.scene import SceneObject

__all__ = ["load_skill", "check_skill", "SkillError"]

_BAD = object()  # marks a value that could not be resolved (an error was reported)
_PARAM_NAME = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")
#: Config keys whose values are names of robot / scene things, by convention. A task type can also
#: annotate a property with ``"x-wbosc-names": "frame" | "joint" | "contact" | "object"``.
_NAME_KEYS = {"frame": "frame", "body": "frame", "link": "frame", "joint": "joint", "joints": "joint",
              "contact": "contact", "contacts": "contact", "object": "object"}


def load_skill(path: str | Path, *, registry: Mapping[str, object] | None = None, text: str | None = None) -> Skill:
    """Load and check a skill file; raise :class:`SkillError` listing every error.

    ``registry``: task types (default ``primitives.registry.TASK_TYPES``). ``text``: parse this
    instead of reading ``path`` (``path`` is then only used in messages)."""
    skill, problems = check_skill(path, registry=registry, text=text)
    if skill is None:
        raise SkillError(problems)
    return skill


def check_skill(
    path: str | Path, *, registry: Mapping[str, object] | None = None, text: str | None = None
) -> tuple[Skill | None, list[Problem]]:
    """``(skill, problems)``: skill is None when there is at least one error."""
    problems = Problems()
    loader = _Loader(str(path), problems, registry)
    skill = loader.run(text)
    ordered = problems.sorted()
    if problems.errors:
        return None, ordered
    return skill, ordered


# -- merged, not yet validated pieces -----------------------------------------------------------
Item = tuple[YScalar, YNode]


@dataclass
class _Draft:
    """A task definition after ``use:`` expansion and ``base:`` merging."""

    items: dict[str, Item]
    span: Span
    template: str | None = None
    inherited: set[str] = field(default_factory=set)

    @property
    def name(self) -> str | None:
        entry = self.items.get("name")
        if entry and isinstance(entry[1], YScalar) and isinstance(entry[1].value, str):
            return entry[1].value
        return None


@dataclass
class _Merged:
    """A state after ``base:`` merging."""

    name: str
    span: Span
    items: dict[str, Item]  # every key but tasks
    levels: list[list[_Draft]]
    base: str | None = None
    abstract: bool = False


class _Loader:
    def __init__(self, file: str, problems: Problems, registry: Mapping[str, object] | None) -> None:
        self.file = file
        self.p = problems
        self.registry_arg = registry
        self.registry: Mapping[str, object] = {}
        self.types: dict[str, dict] = {}
        self.robot: RobotNames | None = None
        self.params: dict[str, ParameterSpec] = {}
        self.templates: dict[str, YMap] = {}
        self.used_templates: set[str] = set()
        self.scene_names: list[str] = []
        self.raw_states: dict[str, tuple[YScalar, YNode]] = {}
        self.merged: dict[str, _Merged | None] = {}
        self.edges: dict[str, set[str]] = {}  # state -> targets named, valid or not (reachability)

    # -- reporting helpers ----------------------------------------------------------------------
    def err(self, where: YNode | Span, message: str, hint: str = "") -> None:
        self.p.error(where.span if isinstance(where, YNode) else where, message, hint)

    def warn(self, where: YNode | Span, message: str, hint: str = "") -> None:
        self.p.warning(where.span if isinstance(where, YNode) else where, message, hint)

    def check_keys(self, node: YMap, allowed: Mapping[str, str] | set[str] | list[str], what: str) -> None:
        for key, (key_node, _) in node.items.items():
            if key not in allowed:
                self.err(key_node, f"unknown key '{key}' in {what}", did_you_mean(key, allowed) or one_of(allowed))

    def require(self, node: YMap, keys, what: str) -> bool:
        ok = True
        for key in keys:
            if key not in node:
                self.err(node, f"{what}: missing required key '{key}'")
                ok = False
        return ok

    def mapping(self, node: YNode | None, what: str) -> YMap | None:
        if isinstance(node, YMap):
            return node
        if node is not None:
            self.err(node, f"{what}: expected a mapping, got {kind(node)}")
        return None

    def sequence(self, node: YNode | None, what: str) -> YSeq | None:
        if isinstance(node, YSeq):
            return node
        if node is not None:
            self.err(node, f"{what}: expected a list, got {kind(node)}")
        return None

    def string(self, node: YNode | None, what: str) -> str | None:
        if isinstance(node, YScalar) and isinstance(node.value, str) and node.value:
            return node.value
        if node is not None:
            self.err(node, f"{what}: expected a name (string), got {kind(node)}")
        return None

    def boolean(self, node: YNode | None, what: str, default: bool = False) -> bool:
        if node is None:
            return default
        if isinstance(node, YScalar) and isinstance(node.value, bool):
            return node.value
        self.err(node, f"{what}: expected true or false, got {kind(node)}")
        return default

    def number(self, node: YNode | None, what: str, minimum: float | None = None,
               exclusive: bool = False) -> float | None:
        """A finite number (or a scalar $parameter); None (error reported) otherwise."""
        if node is None:
            return None
        value = self.resolve(node)
        if value is _BAD:
            return None
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            self.err(node, f"{what}: expected a number, got {kind(node)}")
            return None
        if minimum is not None and (value <= minimum if exclusive else value < minimum):
            self.err(node, f"{what}: must be {'>' if exclusive else '>='} {minimum:g}, got {value:g}")
            return None
        return float(value)

    # -- parameters -----------------------------------------------------------------------------
    def resolve(self, node: YNode) -> Any:
        """Plain value of ``node`` with ``$parameters`` substituted (``_BAD`` after an error)."""
        if isinstance(node, YScalar):
            value = node.value
            if isinstance(value, str) and value.startswith("$"):
                name = value[1:]
                if name in self.params:
                    return self.params[name].value
                hint = did_you_mean(name, self.params)
                hint = hint.replace("'", "'$", 1) if hint else (one_of("$" + p for p in self.params)
                                                               if self.params else "no parameters are defined")
                self.err(node, f"unknown parameter '{value}'", hint)
                return _BAD
            return value
        if isinstance(node, YSeq):
            values = [self.resolve(item) for item in node.items]
            return _BAD if any(v is _BAD for v in values) else values
        assert isinstance(node, YMap)
        values = {key: self.resolve(value) for key, (_, value) in node.items.items()}
        return _BAD if any(v is _BAD for v in values.values()) else values

    def parameter_name(self, node: YNode) -> str | None:
        if isinstance(node, YScalar) and isinstance(node.value, str) and node.value.startswith("$"):
            return node.value[1:]
        return None

    def load_parameters(self, node: YNode | None) -> None:
        params = self.mapping(node, "parameters")
        if params is None:
            return
        for name, (key, value) in params.items.items():
            if not _PARAM_NAME.match(name):
                self.err(key, f"parameter name '{name}' must be an identifier (letters, digits, _)")
                continue
            plain = to_python(value)
            ok = _is_number(plain) or (
                isinstance(plain, list) and plain and all(_is_number(v) for v in plain)
            ) or (isinstance(plain, dict) and plain and all(_is_number(v) for v in plain.values()))
            if not ok:
                self.err(value, f"parameter '{name}': expected a number, a list of numbers or a "
                                f"{{name: number}} mapping, got {kind(value)}")
                continue
            if isinstance(plain, (int, float)):
                plain = float(plain)
            elif isinstance(plain, list):
                plain = [float(v) for v in plain]
            else:
                plain = {k: float(v) for k, v in plain.items()}
            self.params[name] = ParameterSpec(name, plain, value.span)

    # -- robot, scene, templates ----------------------------------------------------------------
    def load_robot(self, node: YNode | None) -> str:
        name = self.string(node, "robot")
        if name is None:
            return ""
        from controller.robot_description import RobotDescriptionError, available_robots  # noqa: PLC0415
        try:
            self.robot = robot_names(name)
        except RobotDescriptionError as exc:
            robots = available_robots()
            if name not in robots and not name.endswith((".yaml", ".yml")):
                self.err(node, f"unknown robot '{name}'", unknown_name_hint(name, robots))
            else:
                self.err(node, f"robot '{name}' cannot be loaded: {exc}")
        except Exception as exc:  # a broken description or model must still be a message
            self.err(node, f"robot '{name}' cannot be loaded: {type(exc).__name__}: {exc}")
        return name

    def load_scene(self, node: YNode | None) -> list[SceneObjectSpec]:
        items = self.sequence(node, "scene")
        if items is None:
            return []
        schema = fmt.build_schema({})
        object_schema = schema["definitions"]["sceneObject"]
        result = []
        for index, entry in enumerate(items.items):
            obj = self.mapping(entry, f"scene[{index}]")
            if obj is None:
                continue
            name_node = obj.get("name")
            label = f"scene object '{name_node.value}'" if isinstance(name_node, YScalar) else f"scene[{index}]"
            self.check_keys(obj, fmt.SCENE_KEYS, label)
            if not self.require(obj, fmt.REQUIRED_SCENE, label):
                continue
            known = YMap(obj.span, {k: v for k, v in obj.items.items() if k in fmt.SCENE_KEYS})
            plain = self.resolve(known)
            if plain is _BAD:
                continue
            errors = jsonschema_lite.validate(object_schema, plain, schema)
            for path, message in errors:
                target = _node_at(known, path)
                self.err(target, f"{label}: {_path_prefix(path)}{message}")
            if errors:
                continue
            teleop = bool(plain.pop("teleop", False))
            try:
                scene_object = SceneObject.from_dict(plain)
            except (ValueError, TypeError) as exc:
                self.err(obj, str(exc))
                continue
            if scene_object.name in self.scene_names:
                self.err(name_node, f"duplicate scene object name '{scene_object.name}'")
                continue
            self.scene_names.append(scene_object.name)
            result.append(SceneObjectSpec(scene_object, teleop, obj.span))
        return result

    def load_templates(self, node: YNode | None) -> None:
        templates = self.mapping(node, "templates")
        if templates is None:
            return
        for name, (key, value) in templates.items.items():
            body = self.mapping(value, f"template '{name}'")
            if body is not None:
                self.templates[name] = body

    def expand(self, entry: YMap, what: str, stack: tuple[str, ...] = ()) -> _Draft | None:
        """A task entry with its ``use:`` template chain applied (entry keys win)."""
        use_node = entry.get("use")
        if use_node is None:
            return _Draft(dict(entry.items), entry.span)
        template = self.string(use_node, f"{what}: use")
        if template is None:
            return None
        if template not in self.templates:
            self.err(use_node, f"unknown template '{template}'", unknown_name_hint(template, self.templates))
            return None
        if template in stack:
            self.err(use_node, "template cycle: " + " -> ".join(stack + (template,)))
            return None
        self.used_templates.add(template)
        base = self.expand(self.templates[template], f"template '{template}'", stack + (template,))
        if base is None:
            return None
        items = dict(base.items)
        items.update({k: v for k, v in entry.items.items() if k != "use"})
        if "name" not in items:
            items["name"] = (YScalar(use_node.span, "name"), YScalar(use_node.span, template))
        own = set(entry.items)
        return _Draft(items, entry.span, template, {k for k in items if k not in own} - {"use"})

    # -- states: base merging -------------------------------------------------------------------
    def parse_levels(self, node: YNode | None, state: str) -> list[list[_Draft]]:
        entries = self.sequence(node, f"state '{state}': tasks")
        if entries is None:
            return []
        levels = []
        for index, entry in enumerate(entries.items):
            task = self.mapping(entry, f"state '{state}': tasks[{index}]")
            if task is None:
                continue
            if fmt.LEVEL_KEY in task:
                extra = [k for k in task.items if k != fmt.LEVEL_KEY]
                for key in extra:
                    self.err(task.items[key][0], f"unknown key '{key}' next to 'level'",
                             "a level entry holds only `level: [tasks]`; did you mean to indent it?")
                group = self.sequence(task.get(fmt.LEVEL_KEY), f"state '{state}': level")
                level = []
                for sub_index, sub in enumerate(group.items if group else []):
                    sub_task = self.mapping(sub, f"state '{state}': level[{sub_index}]")
                    if sub_task is None:
                        continue
                    if fmt.LEVEL_KEY in sub_task:
                        self.err(sub_task.items[fmt.LEVEL_KEY][0], "levels cannot be nested")
                        continue
                    draft = self.expand(sub_task, f"state '{state}'")
                    if draft is not None:
                        level.append(draft)
                if group is not None and not group.items:
                    self.err(group, "an empty level: list at least one task")
                if level:
                    levels.append(level)
            else:
                draft = self.expand(task, f"state '{state}'")
                if draft is not None:
                    levels.append([draft])
        return levels

    def merged_state(self, name: str, stack: tuple[str, ...] = ()) -> _Merged | None:
        if name in self.merged:
            return self.merged[name]
        key, node = self.raw_states[name]
        raw = self.mapping(node, f"state '{name}'")
        if raw is None:
            self.merged[name] = None
            return None
        self.check_keys(raw, fmt.STATE_KEYS, f"state '{name}'")
        own = _Merged(
            name=name,
            span=raw.span,
            items={k: v for k, v in raw.items.items() if k not in ("tasks",) + fmt.NOT_INHERITED},
            levels=self.parse_levels(raw.get("tasks"), name),
            abstract=self.boolean(raw.get("abstract"), f"state '{name}': abstract"),
        )
        base_node = raw.get("base")
        if base_node is None:
            for level in own.levels:
                for draft in level:
                    if fmt.BEFORE_KEY in draft.items:
                        self.err(draft.items.pop(fmt.BEFORE_KEY)[0], "before: only in a state with a base "
                                 "(without one, the order of `tasks` is the priority order)")
        result = own
        if base_node is not None:
            base_name = self.string(base_node, f"state '{name}': base")
            if base_name is not None and base_name not in self.raw_states:
                self.err(base_node, f"unknown base state '{base_name}'", unknown_name_hint(base_name, self.raw_states))
            elif base_name is not None and base_name in stack + (name,):
                cycle = stack + (name, base_name)
                self.err(base_node, "base cycle: " + " -> ".join(cycle[cycle.index(base_name):]))
            elif base_name is not None:
                base = self.merged_state(base_name, stack + (name,))
                if base is not None:
                    result = self.merge(base, own)
                result.base = base_name
        remove = self.sequence(raw.get("remove_tasks"), f"state '{name}': remove_tasks")
        for item in remove.items if remove else []:
            task_name = self.string(item, "remove_tasks")
            if task_name is None:
                continue
            before = sum(len(level) for level in result.levels)
            result.levels = [[d for d in level if d.name != task_name] for level in result.levels]
            result.levels = [level for level in result.levels if level]
            if sum(len(level) for level in result.levels) == before:
                names = [d.name for level in result.levels for d in level if d.name]
                self.err(item, f"remove_tasks: no inherited task '{task_name}'", unknown_name_hint(task_name, names))
        result.items = {k: v for k, v in result.items.items() if not _is_null(v[1])}
        for level in result.levels:
            for draft in level:
                draft.items = {k: v for k, v in draft.items.items() if not _is_null(v[1])}
                draft.inherited &= set(draft.items)
        self.merged[name] = result
        return result

    def merge(self, base: _Merged, own: _Merged) -> _Merged:
        """``own`` on top of ``base``: plain values overwritten, mappings merged, tasks by name."""
        items = dict(base.items)
        for key, (key_node, value) in own.items.items():
            if key in items and isinstance(items[key][1], YMap) and isinstance(value, YMap):
                items[key] = (key_node, _merge_maps(items[key][1], value))
            else:
                items[key] = (key_node, value)
        levels = [[_Draft(dict(d.items), d.span, d.template, set(d.inherited)) for d in level] for level in base.levels]
        index = {d.name: d for level in levels for d in level if d.name}
        moves: list[tuple[_Draft, YNode]] = []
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
            anchor = self.string(before_node, f"task '{draft.name}': before")
            if anchor is None:
                continue
            levels = [[d for d in level if d is not draft] for level in levels]
            levels = [level for level in levels if level]
            position = next((i for i, level in enumerate(levels) if any(d.name == anchor for d in level)), None)
            if position is None:
                names = [d.name for level in levels for d in level if d.name]
                self.err(before_node, f"before: no task '{anchor}' in state '{own.name}'", unknown_name_hint(anchor, names))
                levels.append([draft])
            else:
                levels.insert(position, [draft])
        return _Merged(own.name, own.span, items, levels, base.name, own.abstract)

    # -- states: checking -----------------------------------------------------------------------
    def state(self, merged: _Merged, state_names: list[str]) -> StateSpec | None:
        name = merged.name
        items = merged.items
        where = f"state '{name}'"
        get = lambda key: items[key][1] if key in items else None  # noqa: E731

        contacts: list[str] = []
        contact_list = self.sequence(get("contacts"), f"{where}: contacts")
        for node in contact_list.items if contact_list else []:
            contact = self.string(node, f"{where}: contacts")
            if contact is None:
                continue
            if self.robot is not None and contact not in self.robot.contacts:
                self.err(node, f"unknown contact '{contact}' for robot '{self.robot.description.name}'",
                         unknown_name_hint(contact, self.robot.contacts))
            elif contact in contacts:
                self.err(node, f"contact '{contact}' listed twice")
            else:
                contacts.append(contact)
        if not contacts and not merged.abstract:
            self.warn(merged.span, f"{where} has no contacts: nothing supports the robot")

        levels: list[tuple[TaskSpec, ...]] = []
        seen: dict[str, Span] = {}
        broken: list[str] = []  # named tasks with errors: conditions may still refer to them
        for priority, level in enumerate(merged.levels):
            built = []
            for draft in level:
                task = self.task(draft, priority, where)
                if task is None:
                    if draft.name:
                        broken.append(draft.name)
                    continue
                if task.name in seen:
                    self.err(draft.items["name"][1], f"duplicate task name '{task.name}' in {where} "
                                                     f"(first at line {seen[task.name].line})")
                    continue
                seen[task.name] = draft.items["name"][1].span
                built.append(task)
            if built:
                levels.append(tuple(built))

        posture = None
        posture_map = self.mapping(get("posture"), f"{where}: posture")
        if posture_map is not None:
            posture = self.posture(posture_map, len(levels), where)
            if posture is None:
                broken.append("posture")
            if posture is not None and posture.name in seen:
                self.err(posture_map, f"a task of {where} is already called '{posture.name}'")

        internal = self.internal_forces(get("internal_forces"), contacts, where)
        timeout = self.number(get("timeout"), f"{where}: timeout", 0.0, exclusive=True)
        on_timeout = self.state_ref(get("on_timeout"), state_names, f"{where}: on_timeout")
        if on_timeout is not None and get("timeout") is None:
            self.err(items["on_timeout"][0], f"{where}: on_timeout needs a timeout")

        task_names = [t.name for level in levels for t in level] + ([posture.name] if posture else [])
        task_names += [n for n in broken if n not in task_names]
        transitions = []
        transition_list = self.sequence(get("transitions"), f"{where}: transitions")
        edges = self.edges.setdefault(name, set())
        if isinstance(get("on_timeout"), YScalar):
            edges.add(str(get("on_timeout").value))
        for index, node in enumerate(transition_list.items if transition_list else []):
            if isinstance(node, YMap) and isinstance(node.get("to"), YScalar):
                edges.add(str(node.get("to").value))
            transition = self.transition(node, state_names, task_names, f"{where}: transitions[{index}]")
            if transition is not None:
                transitions.append(transition)
        description = get("description")
        return StateSpec(
            name=name,
            contacts=tuple(contacts),
            levels=tuple(levels),
            posture=posture,
            internal_forces=internal,
            transitions=tuple(transitions),
            timeout=timeout,
            on_timeout=on_timeout,
            span=merged.span,
            base=merged.base,
            description=str(description.value) if isinstance(description, YScalar) else "",
            abstract=merged.abstract,
        )

    def state_ref(self, node: YNode | None, state_names: list[str], what: str) -> str | None:
        target = self.string(node, what)
        if target is None:
            return None
        if target not in self.raw_states:
            self.err(node, f"{what}: unknown state '{target}'", unknown_name_hint(target, state_names))
            return None
        merged = self.merged.get(target)
        if merged is not None and merged.abstract:
            self.err(node, f"{what}: state '{target}' is abstract (a base only) and cannot be entered")
            return None
        return target

    # -- tasks ----------------------------------------------------------------------------------
    def task(self, draft: _Draft, priority: int, where: str, posture: bool = False) -> TaskSpec | None:
        items = draft.items
        node_of = lambda key: items[key][1] if key in items else None  # noqa: E731
        task_map = YMap(draft.span, items)
        name = self.string(node_of("name"), f"{where}: task name")
        if "name" not in items:
            self.err(draft.span, f"{where}: task without a name", "add `name: ...` (used by conditions and the GUI)")
        label = f"task '{name}'" if name else f"{where}: task"
        type_node = node_of("type")
        if type_node is None:
            self.err(draft.span, f"{label}: missing required key 'type'",
                     f"no inherited task has this name; add `type:` ({', '.join(sorted(self.types))}) "
                     "or `use: TEMPLATE`")
            return None
        type_name = self.string(type_node, f"{label}: type")
        if type_name is None:
            return None
        if type_name not in self.types:
            self.err(type_node, f"unknown task type '{type_name}'", unknown_name_hint(type_name, self.types))
            return None
        fragment = self.types[type_name]
        type_props = {k: v for k, v in fragment.get("properties", {}).items() if k not in fmt.TASK_COMMON_KEYS}
        allowed = {k for k in fmt.TASK_COMMON_KEYS if k != "use"} | set(type_props)
        if posture:
            allowed -= {"name", "type"}
        self.check_keys(YMap(draft.span, {k: v for k, v in items.items() if not (posture and k in ("name", "type"))}),
                        allowed, f"{label} ({type_name})" if not posture else f"{where}: posture")

        config: dict[str, Any] = {}
        config_ok = True
        for key, prop in type_props.items():
            node = node_of(key)
            if node is None:
                continue
            value = self.resolve(node)
            if value is _BAD:
                config_ok = False
                continue
            errors = jsonschema_lite.validate(prop, value, fragment)
            for path, message in errors:
                self.err(_node_at(node, path), f"{label}: {key}{_path_suffix(path)}: {message}")
            if errors:
                config_ok = False
                continue
            value = self.check_names(key, prop, node, value, label)
            if value is _BAD:
                config_ok = False
                continue
            config[key] = value
        for key in fragment.get("required", []):
            if key not in fmt.TASK_COMMON_KEYS and key not in items:
                self.err(draft.span, f"{label}: missing required key '{key}' for a {type_name} task")
                config_ok = False
        if "goal" in fragment.get("required", []) and "goal" not in items:
            self.err(draft.span, f"{label}: a {type_name} task needs a goal")

        kp = self.gain(node_of("kp"), f"{label}: kp")
        kd = self.gain(node_of("kd"), f"{label}: kd")
        max_velocity = self.number(node_of("max_velocity"), f"{label}: max_velocity", 0.0, exclusive=True)
        if kp is None:
            kp = fmt.default_kp(self.registry, type_name) if "kp" not in items else None
        if kp is None or (kd is None and "kd" in items):
            config_ok = False
        if kd is None and kp is not None:
            kd = tuple(2.0 * math.sqrt(k) for k in kp) if isinstance(kp, tuple) else 2.0 * math.sqrt(kp)

        goal = None
        if node_of("goal") is not None:
            goal = self.goal(node_of("goal"), fragment.get("properties", {}).get("goal"), label,
                             joint_goal="joints" in type_props)

        if config_ok and name and self.robot is not None:
            self.instantiate(type_name, name, {**config, "kp": _plain_gain(kp), "kd": _plain_gain(kd),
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

    def gain(self, node: YNode | None, what: str) -> float | tuple[float, ...] | None:
        if node is None:
            return None
        value = self.resolve(node)
        if value is _BAD:
            return None
        if isinstance(value, list) and value and all(_is_number(v) for v in value):
            if any(v < 0 for v in value):
                self.err(node, f"{what}: gains must be >= 0")
                return None
            return tuple(float(v) for v in value)
        if _is_number(value):
            if value < 0:
                self.err(node, f"{what}: must be >= 0, got {value:g}")
                return None
            return float(value)
        self.err(node, f"{what}: expected a number or a list of numbers (one per coordinate), got {kind(node)}")
        return None

    def posture(self, node: YMap, priority: int, where: str) -> TaskSpec | None:
        if "posture" not in self.types:
            self.err(node, f"{where}: posture needs a 'posture' task type, and the registry has none",
                     one_of(self.types))
            return None
        for key in ("name", "type"):
            if key in node:
                self.err(node.items[key][0], f"{where}: posture: '{key}' is implied (the residual posture is "
                                             "the task 'posture' of type 'posture')")
        items = {k: v for k, v in node.items.items() if k not in ("name", "type")}
        items["name"] = (YScalar(node.span, "name"), YScalar(node.span, "posture"))
        items["type"] = (YScalar(node.span, "type"), YScalar(node.span, "posture"))
        draft = _Draft(items, node.span)
        task = self.task(draft, priority, where, posture=True)
        if task is not None and self.robot is not None and "joints" in task.config:
            if set(task.config["joints"]) != set(self.robot.joints):
                self.err(node.items["joints"][1], f"{where}: the residual posture must cover all joints",
                         "remove `joints:` here, or put a partial posture task in `tasks`")
        if task is not None:
            task = TaskSpec(**{**task.__dict__, "locations": {k: v for k, v in task.locations.items()
                                                               if k not in ("name", "type")}})
        return task

    def check_names(self, key: str, prop: Mapping, node: YNode, value: Any, label: str) -> Any:
        """Check robot / scene names in a config value; expand joint wildcards."""
        kind_name = prop.get("x-wbosc-names") or _NAME_KEYS.get(key)
        if kind_name is None or self.robot is None:
            return value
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
                if not self.robot.has_frame(item):
                    self.err(item_node, f"{label}: unknown frame '{item}'",
                             unknown_name_hint(item, self.robot.frame_candidates()))
                    bad = True
                result.append(item)
            elif kind_name == "joint":
                matches = self.robot.expand_joints(item)
                if not matches:
                    what = "no joint matches" if any(c in item for c in "*?[") else "unknown joint"
                    self.err(item_node, f"{label}: {what} '{item}'", unknown_name_hint(item, self.robot.joints))
                    bad = True
                result.extend(m for m in matches if m not in result)
            elif kind_name == "contact":
                if item not in self.robot.contacts:
                    self.err(item_node, f"{label}: unknown contact '{item}'", unknown_name_hint(item, self.robot.contacts))
                    bad = True
                result.append(item)
            elif kind_name == "object":
                if item not in self.scene_names:
                    self.err(item_node, f"{label}: unknown scene object '{item}'", unknown_name_hint(item, self.scene_names))
                    bad = True
                result.append(item)
            else:
                result.append(item)
        if bad:
            return _BAD
        return result if many else result[0]

    def instantiate(self, type_name: str, name: str, config: dict, node: YMap, label: str) -> None:
        """Build the task once on the real robot model: catches what a schema cannot say.

        First without gains (to learn the task dimension and check per-coordinate gains), then
        with them."""
        cls = self.registry.get(type_name)
        from_config = getattr(cls, "from_config", None)
        if from_config is None or self.robot is None:
            return
        gains = {k: config[k] for k in fmt.GAIN_KEYS if k in config}
        plain = {k: v for k, v in config.items() if k not in fmt.GAIN_KEYS}
        try:
            task = from_config(name, plain, self.robot.model)
        except Exception as exc:  # any failure of the task's own checks is a user error here
            self.err(node, f"{label}: invalid {type_name} task: {str(exc) or type(exc).__name__}")
            return
        dim = getattr(task, "dim", None)
        for key in ("kp", "kd"):
            value = gains.get(key)
            if isinstance(value, list) and isinstance(dim, int) and len(value) not in (1, dim):
                self.err(node.get(key) or node, f"{label}: {key}: expected a number or {dim} values (one per "
                                                f"coordinate of this {type_name} task), got {len(value)}")
                return
        try:
            from_config(name, {**plain, **gains}, self.robot.model)
        except Exception as exc:
            self.err(node, f"{label}: invalid {type_name} task: {str(exc) or type(exc).__name__}")

    # -- goals ----------------------------------------------------------------------------------
    def goal(self, node: YNode, goal_schema: Mapping | None, label: str, joint_goal: bool = False,
             endpoint: bool = False) -> GoalSpec | None:
        forms = [k for k in fmt.GOAL_FORMS if isinstance(node, YMap) and k in node]
        if not forms:
            return self.constant(node, goal_schema, label, joint_goal)
        assert isinstance(node, YMap)
        if len(forms) > 1:
            self.err(node, f"{label}: a goal is one of {', '.join(fmt.GOAL_FORMS)}; got {' and '.join(forms)}")
            return None
        form = forms[0]
        if endpoint and form in ("ramp", "sinusoid"):
            self.err(node, f"{label}: a {form} cannot be nested inside a ramp or sinusoid")
            return None
        if form in fmt.REFERENCE_KEYS:
            self.check_keys(node, {form, fmt.OFFSET_KEY}, f"{label}: goal")
            target = self.string(node.get(form), f"{label}: goal {form}")
            offset = None
            if fmt.OFFSET_KEY in node:
                offset = self.resolve(node.get(fmt.OFFSET_KEY))
                if offset is _BAD:
                    return None
                if not (isinstance(offset, list) and offset and all(_is_number(v) for v in offset)):
                    self.err(node.get(fmt.OFFSET_KEY), f"{label}: offset: expected a list of numbers")
                    return None
                offset = tuple(float(v) for v in offset)
            if target is None:
                return None
            if form == "object":
                if target not in self.scene_names:
                    self.err(node.get(form), f"{label}: unknown scene object '{target}'",
                             unknown_name_hint(target, self.scene_names))
                    return None
                return ObjectGoal(target, offset, node.span)
            if self.robot is not None and not self.robot.has_frame(target):
                self.err(node.get(form), f"{label}: unknown frame '{target}'",
                         unknown_name_hint(target, self.robot.frame_candidates()))
                return None
            return FrameGoal(target, offset, node.span)

        if len(node.items) > 1:
            extra = next(k for k in node.items if k != form)
            self.err(node.items[extra][0], f"{label}: unknown key '{extra}' next to '{form}'",
                     f"put it inside `{form}:`" if extra in (fmt.RAMP_KEYS if form == "ramp" else fmt.SINUSOID_KEYS) else "")
        body = self.mapping(node.get(form), f"{label}: {form}")
        if body is None:
            return None
        if form == "ramp":
            self.check_keys(body, fmt.RAMP_KEYS, f"{label}: ramp")
            if not self.require(body, ("to", "duration"), f"{label}: ramp"):
                return None
            start = self.goal(body.get("from"), goal_schema, label, joint_goal, True) if "from" in body else None
            end = self.goal(body.get("to"), goal_schema, label, joint_goal, True)
            duration = self.number(body.get("duration"), f"{label}: ramp duration", 0.0)
            if end is None or duration is None or ("from" in body and start is None):
                return None
            return RampGoal(start, end, duration, node.span)
        self.check_keys(body, fmt.SINUSOID_KEYS, f"{label}: sinusoid")
        if not self.require(body, ("amplitude", "frequency"), f"{label}: sinusoid"):
            return None
        center = self.goal(body.get("center"), goal_schema, label, joint_goal, True) if "center" in body else None
        amplitude = self.resolve(body.get("amplitude"))
        if amplitude is not _BAD and not (_is_number(amplitude) or (
                isinstance(amplitude, list) and amplitude and all(_is_number(v) for v in amplitude)) or (
                isinstance(amplitude, dict) and all(_is_number(v) for v in amplitude.values()))):
            self.err(body.get("amplitude"), f"{label}: sinusoid amplitude: expected a number or a list of numbers")
            amplitude = _BAD
        frequency = self.number(body.get("frequency"), f"{label}: sinusoid frequency", 0.0)
        phase = self.number(body.get("phase"), f"{label}: sinusoid phase") if "phase" in body else 0.0
        fade_in = self.number(body.get("fade_in"), f"{label}: sinusoid fade_in", 0.0) if "fade_in" in body else 0.0
        if amplitude is _BAD or frequency is None or phase is None or fade_in is None or (
                "center" in body and center is None):
            return None
        if isinstance(amplitude, list):
            amplitude = tuple(float(v) for v in amplitude)
        return SinusoidGoal(center, amplitude, frequency, phase, fade_in, node.span)

    def constant(self, node: YNode, goal_schema: Mapping | None, label: str, joint_goal: bool) -> ConstantGoal | None:
        value = self.resolve(node)
        if value is _BAD:
            return None
        if goal_schema:
            errors = jsonschema_lite.validate(goal_schema, value)
            for path, message in errors:
                self.err(_node_at(node, path), f"{label}: goal{_path_suffix(path)}: {message}")
            if errors:
                return None
        if not _plain_goal(value):
            self.err(node, f"{label}: goal: expected numbers, a list of numbers, a mapping of those or a keyword, "
                           f"got {kind(node)}")
            return None
        if joint_goal and isinstance(value, dict) and self.robot is not None:
            for joint in value:
                if joint not in self.robot.joints:
                    target = node.items[joint][0] if isinstance(node, YMap) and joint in node.items else node
                    self.err(target, f"{label}: goal: unknown joint '{joint}'", unknown_name_hint(joint, self.robot.joints))
                    return None
        if isinstance(value, list):
            value = tuple(float(v) if _is_number(v) else v for v in value)
        return ConstantGoal(value, node.span, self.parameter_name(node))

    # -- internal forces ------------------------------------------------------------------------
    def internal_forces(self, node: YNode | None, contacts: list[str], where: str) -> InternalForceSpec:
        body = self.mapping(node, f"{where}: internal_forces")
        if body is None:
            return InternalForceSpec()
        self.check_keys(body, fmt.INTERNAL_FORCE_KEYS, f"{where}: internal_forces")
        tensions: dict[str, float] = {}
        moments: dict[str, float] = {}
        cops: dict[str, tuple[float, float]] = {}
        active = f"contacts of {where}: {', '.join(contacts) or 'none'}"
        for key, (key_node, value_node) in (self.mapping(body.get("tensions"), "tensions") or YMap(body.span)).items.items():
            names = key.split("-")
            if len(names) != 2 or not all(names):
                self.err(key_node, f"tension '{key}': name a pair of contacts as 'a-b'", active)
                continue
            missing = [n for n in names if n not in contacts]
            if missing:
                self.err(key_node, f"tension '{key}': '{missing[0]}' is not a contact of {where}",
                         did_you_mean(missing[0], contacts) or active)
                continue
            if names[0] == names[1]:
                self.err(key_node, f"tension '{key}': a tension is between two different contacts")
                continue
            value = self.number(value_node, f"tension '{key}'")
            if value is not None:
                tensions[key] = value
        for key, (key_node, value_node) in (self.mapping(body.get("normal_moments"), "normal_moments") or YMap(body.span)).items.items():
            if key not in contacts:
                self.err(key_node, f"normal_moments: '{key}' is not a contact of {where}",
                         did_you_mean(key, contacts) or active)
                continue
            value = self.number(value_node, f"normal moment '{key}'")
            if value is not None:
                moments[key] = value
        for key, (key_node, value_node) in (self.mapping(body.get("cop"), "cop") or YMap(body.span)).items.items():
            if key not in contacts:
                self.err(key_node, f"cop: '{key}' is not a contact of {where}", did_you_mean(key, contacts) or active)
                continue
            if self.robot is not None and self.robot.contacts.get(key) != "flat":
                self.err(key_node, f"cop: contact '{key}' is a point contact; only flat contacts have a CoP")
                continue
            value = self.resolve(value_node)
            if value is _BAD:
                continue
            if not (isinstance(value, list) and len(value) == 2 and all(_is_number(v) for v in value)):
                got = f"{len(value)} values" if isinstance(value, list) else kind(value_node)
                self.err(value_node, f"cop '{key}': expected [x, y] (m, sole frame), got {got}")
                continue
            cops[key] = (float(value[0]), float(value[1]))
        return InternalForceSpec(tensions, moments, cops, body.span)

    # -- transitions and conditions -------------------------------------------------------------
    def transition(self, node: YNode, state_names: list[str], tasks: list[str], what: str) -> TransitionSpec | None:
        body = self.mapping(node, what)
        if body is None:
            return None
        self.check_keys(body, fmt.TRANSITION_KEYS, "a transition")
        if not self.require(body, fmt.REQUIRED_TRANSITION, what):
            return None
        target = self.state_ref(body.get("to"), state_names, f"{what}: to")
        condition = self.condition(body.get("when"), tasks, f"{what}: when")
        confirm = self.boolean(body.get("confirm"), f"{what}: confirm")
        if target is None or condition is None:
            return None
        return TransitionSpec(target, condition, confirm, body.span)

    def condition(self, node: YNode | None, tasks: list[str], what: str, depth: int = 0) -> Condition | None:
        body = self.mapping(node, what)
        if body is None:
            return None
        if len(body.items) != 1:
            if not body.items:
                self.err(body, f"{what}: empty condition", one_of(fmt.CONDITION_KEYS))
            else:
                self.err(body, f"{what}: a condition has exactly one key, got {', '.join(body.items)}",
                         "combine conditions with all: [...] or any: [...]")
            return None
        key, (key_node, value) = next(iter(body.items.items()))
        span = body.span
        if key not in fmt.CONDITION_KEYS:
            self.err(key_node, f"unknown condition '{key}'", unknown_name_hint(key, fmt.CONDITION_KEYS))
            return None
        if key == "after":
            seconds = self.number(value, "after", 0.0)
            return None if seconds is None else After(seconds, span)
        if key == "event":
            name = self.string(value, "event")
            return None if name is None else Event(name, span)
        if key == "fallen":
            if not (isinstance(value, YScalar) and isinstance(value.value, bool)):
                self.err(value, f"fallen: expected true or false, got {kind(value)}")
                return None
            return Fallen(value.value, span)
        if key in ("all", "any"):
            items = self.sequence(value, key)
            if items is None:
                return None
            if not items.items:
                self.err(items, f"{key}: list at least one condition")
                return None
            subs = [self.condition(item, tasks, f"{key}[{i}]", depth + 1) for i, item in enumerate(items.items)]
            if any(s is None for s in subs):
                return None
            return (AllOf if key == "all" else AnyOf)(tuple(subs), span)  # type: ignore[arg-type]
        if key == "not":
            sub = self.condition(value, tasks, "not", depth + 1)
            return None if sub is None else Not(sub, span)
        args = self.mapping(value, key)
        if args is None:
            return None
        if key == "converged":
            self.check_keys(args, fmt.CONVERGED_KEYS, "converged")
            if not self.require(args, ("task", "error"), "converged"):
                return None
            task = self.task_ref(args.get("task"), tasks, "converged")
            error = self.number(args.get("error"), "converged error", 0.0)
            speed = self.number(args.get("speed"), "converged speed", 0.0) if "speed" in args else None
            if task is None or error is None or ("speed" in args and speed is None):
                return None
            return Converged(task, error, speed, span)
        if key == "infeasible":
            self.check_keys(args, fmt.INFEASIBLE_KEYS, "infeasible")
            if not self.require(args, ("task", "condition"), "infeasible"):
                return None
            task = self.task_ref(args.get("task"), tasks, "infeasible")
            threshold = self.number(args.get("condition"), "infeasible condition", 1.0)
            duration = self.number(args.get("for"), "infeasible for", 0.0) if "for" in args else 0.0
            if task is None or threshold is None or duration is None:
                return None
            return Infeasible(task, threshold, duration, span)
        # contact_force
        self.check_keys(args, fmt.CONTACT_FORCE_KEYS, "contact_force")
        if not self.require(args, ("contact",), "contact_force"):
            return None
        contact = self.string(args.get("contact"), "contact_force contact")
        if contact is not None and self.robot is not None and contact not in self.robot.contacts:
            self.err(args.get("contact"), f"contact_force: unknown contact '{contact}'",
                     unknown_name_hint(contact, self.robot.contacts))
            contact = None
        if "above" not in args and "below" not in args:
            self.err(args, "contact_force: give `above: N` and/or `below: N`")
            return None
        above = self.number(args.get("above"), "contact_force above") if "above" in args else None
        below = self.number(args.get("below"), "contact_force below") if "below" in args else None
        if contact is None or ("above" in args and above is None) or ("below" in args and below is None):
            return None
        return ContactForce(contact, above, below, span)

    def task_ref(self, node: YNode | None, tasks: list[str], what: str) -> str | None:
        name = self.string(node, f"{what} task")
        if name is not None and name not in tasks:
            self.err(node, f"{what}: no task '{name}' in this state", unknown_name_hint(name, tasks))
            return None
        return name

    # -- the whole file -------------------------------------------------------------------------
    def run(self, text: str | None) -> Skill | None:
        root = read_yaml(self.file, self.p, text)
        if root is None:
            return None
        if not isinstance(root, YMap):
            self.err(root, f"a skill file is a mapping (robot:, states:, ...), got {kind(root)}")
            return None
        try:
            self.types = fmt.task_type_schemas(self.registry_arg)
            if self.registry_arg is None:
                from primitives.registry import TASK_TYPES  # noqa: PLC0415
                self.registry = TASK_TYPES
            else:
                self.registry = self.registry_arg
        except fmt.RegistryUnavailable as exc:
            self.err(root, str(exc))
            return None
        self.check_keys(root, fmt.TOP_KEYS, "the skill")
        for key in fmt.REQUIRED_TOP:
            if key not in root:
                self.err(root, f"missing required top-level key '{key}'")

        robot = self.load_robot(root.get("robot"))
        scene = self.load_scene(root.get("scene"))
        self.load_parameters(root.get("parameters"))
        self.load_templates(root.get("templates"))

        states_map = self.mapping(root.get("states"), "states")
        if states_map is not None:
            if not states_map.items:
                self.err(states_map, "states: define at least one state")
            self.raw_states = dict(states_map.items)
        for name in self.raw_states:
            self.merged_state(name)
        state_names = [n for n, m in self.merged.items() if m is None or not m.abstract]
        states: dict[str, StateSpec] = {}
        for name in self.raw_states:
            merged = self.merged.get(name)
            if merged is not None:
                spec = self.state(merged, state_names)
                if spec is not None:
                    states[name] = spec

        initial = None
        if "initial_state" in root:
            initial = self.state_ref(root.get("initial_state"), state_names, "initial_state")
        terminal = []
        terminal_list = self.sequence(root.get("terminal"), "terminal")
        for node in terminal_list.items if terminal_list else []:
            target = self.state_ref(node, state_names, "terminal")
            if target is not None:
                terminal.append(target)

        for template, (key, _) in (root.get("templates").items.items()
                                   if isinstance(root.get("templates"), YMap) else []):
            if template not in self.used_templates:
                self.warn(key, f"template '{template}' is never used")
                self.check_template(template)
        if initial is not None:
            self.check_reachability(initial, states, terminal)

        name_node = root.get("name")
        description = root.get("description")
        if self.p.errors or initial is None:
            return None
        return Skill(
            name=str(name_node.value) if isinstance(name_node, YScalar) else Path(self.file).stem,
            path=self.file,
            robot=robot,
            description=str(description.value) if isinstance(description, YScalar) else "",
            scene=tuple(scene),
            parameters=dict(self.params),
            initial_state=initial,
            states=states,
            terminal=tuple(terminal),
            span=root.span,
            warnings=tuple(self.p.warnings),
        )

    def check_template(self, name: str) -> None:
        """An unused template is still checked (as a task of its own)."""
        draft = self.expand(self.templates[name], f"template '{name}'")
        if draft is None:
            return
        if "name" not in draft.items:
            draft.items["name"] = (YScalar(draft.span, "name"), YScalar(draft.span, name))
        if "type" in draft.items:
            self.task(draft, 0, f"template '{name}'")

    def check_reachability(self, initial: str, states: dict[str, StateSpec], terminal: list[str]) -> None:
        reached, frontier = {initial}, [initial]
        while frontier:
            for target in self.edges.get(frontier.pop(), ()):
                if target not in reached:
                    reached.add(target)
                    frontier.append(target)
        for name, state in states.items():
            key = self.raw_states[name][0]
            if state.abstract:
                continue
            if name not in reached:
                self.warn(key, f"state '{name}' is unreachable from initial_state '{initial}'")
        if terminal and not any(t in reached for t in terminal):
            self.warn(self.raw_states[terminal[0]][0], "no terminal state is reachable: the skill can never succeed")


# -- helpers ------------------------------------------------------------------------------------
def _is_null(node: YNode) -> bool:
    return isinstance(node, YScalar) and node.value is None and node.plain


def _is_number(value: object) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


def _plain_goal(value: object) -> bool:
    if _is_number(value) or isinstance(value, str):
        return True
    if isinstance(value, list):
        return bool(value) and all(_is_number(v) for v in value)
    if isinstance(value, dict):
        return bool(value) and all(_is_number(v) or (isinstance(v, list) and v and all(_is_number(x) for x in v))
                                   for v in value.values())
    return False


def _plain_gain(gain: float | tuple[float, ...] | None) -> object:
    return list(gain) if isinstance(gain, tuple) else gain


def _merge_maps(base: YMap, own: YMap) -> YMap:
    """Deep merge for state keys (``posture``, ``internal_forces``); a ``goal`` is replaced whole."""
    items = dict(base.items)
    for key, (key_node, value) in own.items.items():
        if key in items and key != "goal" and isinstance(items[key][1], YMap) and isinstance(value, YMap):
            items[key] = (key_node, _merge_maps(items[key][1], value))
        else:
            items[key] = (key_node, value)
    return YMap(own.span, items)


def _node_at(node: YNode, path: tuple) -> YNode:
    """Deepest node along ``path`` (a parameter's value has no nodes: stop at the reference)."""
    for part in path:
        if isinstance(node, YMap) and isinstance(part, str) and part in node.items:
            node = node.items[part][1]
        elif isinstance(node, YSeq) and isinstance(part, int) and part < len(node.items):
            node = node.items[part]
        else:
            break
    return node


def _path_suffix(path: tuple) -> str:
    """``.b[1]``-style text of a path below a key."""
    return "".join(f"[{p}]" if isinstance(p, int) else f".{p}" for p in path)


def _path_prefix(path: tuple) -> str:
    """``a.b[1]: `` for a non-empty path, else ``""``."""
    return _path_suffix(path).lstrip(".") + ": " if path else ""
