"""The skill format's vocabulary (keys and their meaning) and its JSON Schema.

The key tables below are the single source of truth: the loader checks files against them (with
did-you-mean hints) and :func:`build_schema` turns them, plus the task types of the registry
(``wbosc.primitives.registry.TASK_TYPES``, each with a ``CONFIG_SCHEMA`` fragment) and the
conditions and goal kinds of :mod:`wbosc.behaviors.format.registry` (each with its own schema
fragment), into a draft-07 JSON Schema for editors
(yaml-language-server: ``# yaml-language-server: $schema=skill.schema.json``).
"""

from __future__ import annotations

import json
from collections.abc import Iterable, Mapping
from dataclasses import fields

from wbosc.behaviors.format.expectations import EXPECT_SCHEMA
from wbosc.behaviors.format.goal_kind import either
from wbosc.behaviors.format.registry import CONDITIONS, GOAL_KINDS, keyed_goal_kinds
from wbosc.behaviors.format.schema_refs import described, ref
from wbosc.behaviors.format.sweeps import SWEEP_SCHEMA
from wbosc.controller.robot_description import available_robots
from wbosc.controller.scene import MOBILITIES, SHAPES, SceneObject

JSON_SCHEMA_DIALECT = "http://json-schema.org/draft-07/schema#"
PARAMETER_PATTERN = r"^\$[A-Za-z_][A-Za-z0-9_]*$"
#: kp used when neither the task nor its type (``DEFAULT_KP`` class attribute) gives one.
DEFAULT_KP = 100.0

TOP_KEYS: dict[str, str] = {
    "robot": "A shipped robot (the name of a controller/robots/<name>.yaml, e.g. g1) or the path of a robot "
             "description YAML file, relative to the skill file.",
    "name": "Skill name (defaults to the file name).",
    "description": "Free text shown in tools.",
    "scene": "Objects placed in the world: tables, boxes, doors, obstacles.",
    "parameters": "Named numbers / vectors / {name: number} mappings, used as $name in goals and numeric fields.",
    "templates": "Reusable task definitions; a task entry uses one with `use: NAME`.",
    "initial_state": "The state the skill starts in.",
    "states": "The state machine: each state is an action primitive (contacts + prioritized tasks).",
    "terminal": "States in which the skill has succeeded.",
    "physics": "Contact solver settings, e.g. for a sustained grasp: {impratio: 10, noslip_iterations: 5}.",
    "model_rate": "Hz at which the dynamic model and operators are updated (default: every 1 kHz servo tick); "
                  "must divide 1000, e.g. 500 or 250.",
    "expect": "What a run must achieve (states reached, bounds on errors, no fall...): checked by headless runs, "
              "collected by pytest.",
    "sweep": "Run the skill over many cases (seeds, pushes, friction, masses, support motion, sensor noise).",
    "joint_limits": "Joint limits held by every state at its top priority: true (margin 0.05 rad, all joints but "
                    "those carrying the state's contacts), or the keys of a joint_limits task (margin, margins, "
                    "joints, ramp, ...). A state with a joint_limits task of its own uses that one. Default: off.",
    "guard": "Guard every state's stack (beyond the seed): forces softened along the directions the levels above "
             "took (a joint-limit lock taking a reach's joint) and motion slowed on the ticks it would tip a sole "
             "(support_scale in log.csv). For skills whose tasks run into their joint limits. Default: false.",
}
GUARD_SCHEMA: dict = {"type": "boolean"}
#: The servo rate of the simulated plant (1 ms physics step): ``model_rate`` must divide it.
SERVO_RATE_HZ = 1000.0
MODEL_RATE_SCHEMA: dict = {"type": "number", "exclusiveMinimum": 0, "maximum": SERVO_RATE_HZ}
REQUIRED_TOP = ("robot", "initial_state", "states")
PHYSICS_SCHEMA: dict = {
    "type": "object",
    "properties": {
        "impratio": {"type": "number", "minimum": 1,
                     "description": "Friction-to-normal impedance ratio (elliptic cones)"},
        "noslip_iterations": {"type": "integer", "minimum": 0, "maximum": 50,
                              "description": "Extra solver iterations that stop friction from creeping"},
    },
    "additionalProperties": False,
}

SCENE_KEYS: dict[str, str] = {
    "name": "Object name, used by goals ({object: NAME}) and the plant.",
    "shape": "box | sphere | cylinder.",
    "size": "box: [x, y, z] full extents; sphere: [radius]; cylinder: [radius, height].",
    "position": "Centre in the world [x, y, z] (m).",
    "rpy": "Orientation roll, pitch, yaw (rad).",
    "mobility": "fixed | free | hinged | mocap.",
    "hinge_axis": "Hinge axis in the object frame (hinged objects).",
    "hinge_anchor": "Point of the hinge axis in the object frame (hinged objects).",
    "mass": "Mass in kg (free and hinged objects).",
    "rgba": "Colour [r, g, b, a] in 0..1.",
    "friction": "Sliding friction coefficient.",
    "collide": "If false the object is a marker: drawn, but it touches nothing (default true).",
    "teleop": "If true the operator can move the object (mocap) from the GUI / teleop.",
    "motion": "Mocap objects: a scripted motion over time, {sinusoid: {amplitude: [x, y, z], frequency}} "
              "around `position` or {ramp: {to: [x, y, z], duration}} from it (e.g. a moving obstacle).",
}
assert set(SCENE_KEYS) - {"teleop", "motion"} == {f.name for f in fields(SceneObject)}, "SCENE_KEYS out of date"
REQUIRED_SCENE = ("name", "shape", "size", "position")

STATE_KEYS: dict[str, str] = {
    "base": "Inherit from another state: plain values are overwritten, mappings merged, tasks merged by name.",
    "abstract": "If true the state only serves as a base: it is never entered.",
    "description": "Free text.",
    "contacts": "Contacts supporting the robot in this state: names from the robot description, or "
                "{name, on: OBJECT, normal: [x, y, z]} for a contact on a (moving) scene object or surface.",
    "start_motion": "Scene objects whose scripted motion starts when the state is entered (a name or a list).",
    "tasks": "Prioritized tasks, highest priority first; `level: [...]` groups tasks of equal priority.",
    "remove_tasks": "Names of inherited tasks to drop.",
    "posture": "Residual posture task, controlled in the null space left by all tasks.",
    "internal_forces": "References for internal forces between contacts: tensions, normal_moments, cop.",
    "timeout": "Seconds; if no transition fired by then, go to on_timeout or fail the skill.",
    "on_timeout": "State entered when the timeout expires (default: the skill fails).",
    "transitions": "Tried in order each tick; the first whose condition holds is taken.",
    "pause_when": "Breakpoints: a condition (or a list) that pauses a live run, step by step from there, in the tick "
                  "it starts to hold (headless runs note it in metrics.json and go on).",
}
NOT_INHERITED = ("base", "abstract", "remove_tasks")
#: State keys that are done on entry, not inherited by a state based on this one.
ENTRY_ACTIONS = ("start_motion",)

TASK_COMMON_KEYS: dict[str, str] = {
    "name": "Task name, unique in the state (used by conditions, the GUI and base merging).",
    "type": "Task type (from the task registry).",
    "use": "Name of a template to start from; keys given here override it.",
    "kp": "Proportional gain (stiffness).",
    "kd": "Derivative gain (damping); default 2*sqrt(kp).",
    "max_velocity": "Saturation of the commanded task velocity (units of the task per second).",
    "goal": "Constant, $parameter, {object|frame: NAME, offset: [...]}, {ramp: ...} or {sinusoid: ...}.",
}
GAIN_KEYS = ("kp", "kd", "max_velocity")
#: In a state with a base: put this (new or inherited) task on its own level just above NAME's.
BEFORE_KEY = "before"
LEVEL_KEY = "level"

INTERNAL_FORCE_KEYS: dict[str, str] = {
    "tensions": "{contactA-contactB: N}: internal tension between two contacts; a number, a ramp, a sinusoid or "
                "`auto`. `tensions: auto` (or `auto: true` in the mapping): every tension automatic, listed "
                "ones offsets from their automatic values.",
    "normal_moments": "{contact: N m}: internal moment about the contact normal.",
    "cop": "{contact: [x, y]}: desired centre of pressure, contact frame, relative to the surface centre.",
    "kp": "Proportional gain of the feedback on the sensed internal forces (default 0).",
    "ki": "Integral gain (1/s) of the feedback on the sensed internal forces (default 0: open loop, Eq 57).",
    "limit": "Clamp of each coordinate's integral term, N or N m (anti-windup, default 20).",
    "blend": "Seconds over which, when contacts are added, internal forces go from their sensed values to the "
             "references (default 0.5).",
}
#: ``tensions:`` value (or a pair's) that asks for automatic tensions; ``auto: true`` in the mapping.
AUTO = "auto"
CONTACT_KEYS: dict[str, str] = {
    "name": "Contact name (from the robot description).",
    "on": "Scene object the contact rests on: its motion enters the contact constraint, its face gives a point "
          "contact's normal.",
    "normal": "Surface normal [x, y, z] (world, from the surface into the robot) of a point contact.",
}

TRANSITION_KEYS: dict[str, str] = {
    "to": "Target state.",
    "when": "Condition (structured data, never code).",
    "confirm": "If true, in step-by-step mode the runner waits for the operator before switching.",
}
REQUIRED_TRANSITION = ("to", "when")

#: In a task type's ``CONFIG_SCHEMA`` goal entry: the goal kinds (keys of
#: ``wbosc.behaviors.format.registry.GOAL_KINDS``) the type accepts besides constants; default all.
#: The rest of the entry is the schema of a constant goal.
GOAL_FORMS_KEY = "x-wbosc-goal-forms"


# -- registry access ----------------------------------------------------------------------------
class RegistryUnavailable(RuntimeError):
    pass


def task_type_schemas(registry: Mapping[str, object] | None = None) -> dict[str, dict]:
    """``{type name: CONFIG_SCHEMA}`` from the registry (default ``wbosc.primitives.registry``).

    ``registry`` may map names to task classes (with ``CONFIG_SCHEMA``) or directly to schema
    fragments (dicts)."""
    if registry is None:
        try:
            from wbosc.primitives.registry import TASK_TYPES  # noqa: PLC0415 (the engine is optional here)
        except Exception as exc:  # ImportError, or an error inside the registry module
            raise RegistryUnavailable(
                f"the task type registry (primitives.registry) cannot be imported: {exc}") from exc
        registry = TASK_TYPES
    result = {}
    for name, entry in registry.items():
        schema = entry if isinstance(entry, Mapping) else getattr(entry, "CONFIG_SCHEMA", None)
        result[str(name)] = dict(schema) if isinstance(schema, Mapping) else {"properties": {}}
    return result


def default_kp(registry: Mapping[str, object] | None, type_name: str) -> float:
    entry = (registry or {}).get(type_name)
    value = getattr(entry, "DEFAULT_KP", None)
    return float(value) if isinstance(value, (int, float)) and not isinstance(value, bool) else DEFAULT_KP


# -- JSON Schema --------------------------------------------------------------------------------
def _props(table: Mapping[str, str], schemas: Mapping[str, dict]) -> dict:
    return {key: described(schemas.get(key, {}), text) for key, text in table.items()}


def _nullable(props: dict) -> dict:
    """``key: null`` removes an inherited value (states and tasks)."""
    return {key: {"anyOf": [{k: v for k, v in schema.items() if k != "description"}, {"type": "null"}],
                  **({"description": schema["description"]} if "description" in schema else {})}
            for key, schema in props.items()}


def _or_parameter(schema: Mapping) -> dict:
    return {"anyOf": [_with_parameters(schema), ref("parameter")]}


def _with_parameters(schema: Mapping) -> dict:
    """``schema`` accepting a ``$parameter`` for any value inside it (the loader substitutes them first)."""
    result = dict(schema)
    for key in ("properties", "patternProperties"):
        if key in schema:
            result[key] = {name: _or_parameter(sub) for name, sub in schema[key].items()}
    for key in ("items", "additionalProperties"):
        if isinstance(schema.get(key), Mapping):
            result[key] = _or_parameter(schema[key])
    for key in ("anyOf", "oneOf", "allOf"):
        if key in schema:
            result[key] = [_with_parameters(sub) for sub in schema[key]]
    return result


def _goal_kind_schemas(constant: dict, forms: Iterable[str], endpoint: dict) -> tuple[list[dict], list[dict]]:
    """The alternatives of a goal whose constants have schema ``constant`` and which accepts the
    goal kinds ``forms`` besides constants: (those of an end point, those of a trajectory between
    end points of schema ``endpoint``)."""
    endpoints = [ref("parameter")]
    trajectories: list[dict] = []
    for kind in GOAL_KINDS.values():
        if kind.PLAIN or kind.KEY in forms:
            (trajectories if kind.TRAJECTORY else endpoints).append(kind.schema(endpoint, constant))
    return endpoints, trajectories


def _trajectories_of(value: dict) -> list[dict]:
    """A plain value driven by a trajectory (a tension, a scene motion) whose end points are ``value``."""
    return [kind.schema(value, value) for kind in GOAL_KINDS.values() if kind.TRAJECTORY]


def _untyped_goals() -> dict[str, dict]:
    """Definitions ``goalValue`` and ``endpoint``: a goal of a task whose type is not known yet
    (the type's own branch then checks the shape of its constants)."""
    keyed = keyed_goal_kinds()
    any_constant = {"anyOf": [
        {"type": ["number", "string"]},
        {"type": "array", "items": ref("number")},
        {"type": "object", "not": {"anyOf": [{"required": [key]} for key in keyed]}},
    ]}
    endpoints, trajectories = _goal_kind_schemas(any_constant, keyed, ref("endpoint"))
    nouns = [kind.NOUN for kind in keyed.values()]
    reference_nouns = [kind.NOUN for kind in keyed.values() if not kind.TRAJECTORY]
    return {
        "goalValue": {"description": f"a goal: a constant, a $parameter or {either(nouns)}",
                      "anyOf": [ref("endpoint"), *trajectories]},
        "endpoint": {"description": f"a goal end point: a constant, a $parameter or {either(reference_nouns)}",
                     "anyOf": endpoints},
    }


def _typed_goals(type_name: str, goal_schema: Mapping) -> dict[str, dict]:
    """Definitions ``goal.TYPE`` and ``endpoint.TYPE``: the type's constant goal schema (plus
    ``$parameters``) and the goal kinds the type accepts, with constant end points of that shape."""
    forms = goal_schema.get(GOAL_FORMS_KEY, list(keyed_goal_kinds()))
    constant = _with_parameters({k: v for k, v in goal_schema.items() if k != GOAL_FORMS_KEY})
    typed_endpoint = ref(f"endpoint.{type_name}")
    endpoints, trajectories = _goal_kind_schemas(constant, forms, typed_endpoint)
    return {
        f"goal.{type_name}": {"description": f"a {type_name} goal: " + goal_schema.get("description", "constant"),
                              "anyOf": [typed_endpoint, *trajectories]},
        f"endpoint.{type_name}": {"description": f"a {type_name} goal end point", "anyOf": endpoints},
    }


def build_schema(registry: Mapping[str, object] | None = None, robot: object | None = None) -> dict:
    """The JSON Schema of a skill file, with the task types of ``registry``.

    ``robot``: optional :class:`wbosc.controller.robot_description.RobotDescription`; its contact names
    become enums (better completion)."""
    types = task_type_schemas(registry)
    number = ref("number")
    contact = {"type": "string", "minLength": 1}
    if robot is not None:
        contact = {"type": "string", "enum": sorted(robot.contacts)}  # type: ignore[attr-defined]  # robot: a description (typed object), which has contacts
    pair = {"type": "string", "pattern": r"^[^-\s]+-[^-\s]+$"}
    vector3 = {"type": "array", "items": {"type": "number"}, "minItems": 3, "maxItems": 3}

    definitions: dict[str, dict] = {
        "parameter": {"type": "string", "pattern": PARAMETER_PATTERN, "description": "$name of a parameter"},
        "number": {"anyOf": [{"type": "number"}, ref("parameter")], "description": "a number or a $parameter"},
        "vector": {"type": "array", "items": number, "minItems": 1},
        "vector3": {"type": "array", "items": number, "minItems": 3, "maxItems": 3},
        "gain": {
            "description": "a gain >= 0: a number, one number per task coordinate, or a $parameter",
            "anyOf": [
                {"type": "number", "minimum": 0},
                {"type": "array", "items": {"anyOf": [{"type": "number", "minimum": 0}, ref("parameter")]},
                 "minItems": 1},
                ref("parameter"),
            ],
        },
        "contact": contact,
        "sceneObject": {
            "type": "object",
            "properties": _props(SCENE_KEYS, {
                "name": {"type": "string", "minLength": 1},
                "shape": {"type": "string", "enum": sorted(SHAPES)},
                "size": {"type": "array", "items": {"type": "number", "exclusiveMinimum": 0},
                         "minItems": 1, "maxItems": 3},
                "position": {"type": "array", "items": {"type": "number"}, "minItems": 3, "maxItems": 3},
                "rpy": {"type": "array", "items": {"type": "number"}, "minItems": 3, "maxItems": 3},
                "mobility": {"type": "string", "enum": list(MOBILITIES)},
                "hinge_axis": {"type": "array", "items": {"type": "number"}, "minItems": 3, "maxItems": 3},
                "hinge_anchor": {"type": "array", "items": {"type": "number"}, "minItems": 3, "maxItems": 3},
                "mass": {"type": "number", "exclusiveMinimum": 0},
                "rgba": {"type": "array", "items": {"type": "number", "minimum": 0, "maximum": 1},
                         "minItems": 4, "maxItems": 4},
                "friction": {"type": "number", "exclusiveMinimum": 0},
                "collide": {"type": "boolean"},
                "teleop": {"type": "boolean"},
                "motion": {"anyOf": _trajectories_of(vector3)},
            }),
            "required": list(REQUIRED_SCENE),
            "additionalProperties": False,
        },
        "parameterValue": {
            "anyOf": [
                {"type": "number"},
                {"type": "array", "items": {"type": "number"}, "minItems": 1},
                {"type": "object", "additionalProperties": {"type": "number"}},
            ],
            "description": "a number, a list of numbers or a {name: number} mapping",
        },
        **_untyped_goals(),
        "condition": {
            "description": "a condition: " + ", ".join(CONDITIONS),
            "type": "object",
            "properties": {key: condition.SCHEMA for key, condition in CONDITIONS.items()},
            "minProperties": 1,
            "maxProperties": 1,
            "additionalProperties": False,
        },
        "transition": {
            "type": "object",
            "properties": _props(TRANSITION_KEYS, {
                "to": {"type": "string", "minLength": 1},
                "when": ref("condition"),
                "confirm": {"type": "boolean"},
            }),
            "required": list(REQUIRED_TRANSITION),
            "additionalProperties": False,
        },
        "internalForces": {
            "type": "object",
            "properties": _props(INTERNAL_FORCE_KEYS, {
                "tensions": {"anyOf": [
                    {"const": AUTO},
                    {"type": "object", "propertyNames": {"anyOf": [pair, {"const": AUTO}]},
                     "properties": {AUTO: {"type": "boolean"}},
                     "additionalProperties": {"anyOf": [number, {"const": AUTO}, *_trajectories_of(number)]}},
                ]},
                "normal_moments": {"type": "object", "additionalProperties": number},
                "cop": {"type": "object",
                        "additionalProperties": {"type": "array", "items": number, "minItems": 2, "maxItems": 2}},
                "kp": {"anyOf": [{"type": "number", "minimum": 0}, ref("parameter")]},
                "ki": {"anyOf": [{"type": "number", "minimum": 0}, ref("parameter")]},
                "limit": {"anyOf": [{"type": "number", "minimum": 0}, ref("parameter")]},
                "blend": {"anyOf": [{"type": "number", "minimum": 0}, ref("parameter")]},
            }),
            "additionalProperties": False,
        },
    }

    common = _nullable(_props(TASK_COMMON_KEYS, {
        "name": {"type": "string", "minLength": 1},
        "type": {"type": "string", "enum": sorted(types)},
        "use": {"type": "string", "minLength": 1},
        "kp": ref("gain"),
        "kd": ref("gain"),
        "max_velocity": {"anyOf": [{"type": "number", "exclusiveMinimum": 0}, ref("parameter")]},
        "goal": ref("goalValue"),
    }))
    common[BEFORE_KEY] = {"type": "string", "description": "States with a base only: place this task on its own "
                                                             "level just above the level of the named task."}
    per_type = []
    all_type_keys: dict[str, dict] = {}
    for type_name, fragment in sorted(types.items()):
        type_props = _nullable({k: v for k, v in fragment.get("properties", {}).items() if k not in TASK_COMMON_KEYS})
        goal_schema = fragment.get("properties", {}).get("goal")
        props = {**common, **type_props, "type": {"const": type_name}}
        if goal_schema:
            definitions.update(_typed_goals(type_name, goal_schema))
            props["goal"] = {"anyOf": [ref(f"goal.{type_name}"), {"type": "null"}],
                             "description": TASK_COMMON_KEYS["goal"]}
        all_type_keys.update(type_props)
        per_type.append({
            "if": {"properties": {"type": {"const": type_name}}, "required": ["type"]},
            "then": {
                "properties": props,
                "required": [k for k in fragment.get("required", []) if k not in ("name", "type", "goal")],
                "additionalProperties": False,
            },
        })
    definitions["task"] = {
        "type": "object",
        "description": "a task: {name, type, ...}, {use: TEMPLATE, ...}, or {name, ...} updating an inherited task",
        "properties": {**all_type_keys, **common},
        "anyOf": [{"required": ["name"]}, {"required": ["use"]}],
        "allOf": per_type,
    }
    definitions["template"] = {
        "type": "object",
        "description": "a task definition (name optional: defaults to the template name)",
        "properties": {**all_type_keys, **common},
        "allOf": per_type,
    }
    definitions["taskEntry"] = {
        "description": "a task, or `level: [tasks]` for tasks of equal priority",
        "anyOf": [
            ref("task"),
            {
                "type": "object",
                "properties": {LEVEL_KEY: {"type": "array", "items": ref("task"), "minItems": 1,
                                           "description": "Tasks sharing one priority level."}},
                "required": [LEVEL_KEY],
                "additionalProperties": False,
            },
        ],
    }
    posture_fragment = types.get("posture", {})
    posture_props = {k: v for k, v in posture_fragment.get("properties", {}).items() if k not in TASK_COMMON_KEYS}
    posture_common = {k: v for k, v in common.items() if k in ("kp", "kd", "max_velocity", "goal")}
    if posture_fragment.get("properties", {}).get("goal"):
        posture_common["goal"] = {"anyOf": [ref("goal.posture")], "description": TASK_COMMON_KEYS["goal"]}
    definitions["posture"] = {
        "type": "object",
        "description": STATE_KEYS["posture"],
        "properties": {**posture_props, **posture_common},
        "additionalProperties": False,
    }
    definitions["state"] = {
        "type": "object",
        "properties": _nullable(_props(STATE_KEYS, {
            "base": {"type": "string"},
            "abstract": {"type": "boolean"},
            "description": {"type": "string"},
            "contacts": {"type": "array", "items": {"anyOf": [ref("contact"), {
                "type": "object",
                "properties": _props(CONTACT_KEYS, {"name": ref("contact"), "on": {"type": "string", "minLength": 1},
                                                    "normal": ref("vector3")}),
                "required": ["name"],
                "additionalProperties": False,
            }]}, "uniqueItems": True},
            "start_motion": {"anyOf": [{"type": "string", "minLength": 1},
                                       {"type": "array", "items": {"type": "string", "minLength": 1}}]},
            "tasks": {"type": "array", "items": ref("taskEntry")},
            "remove_tasks": {"type": "array", "items": {"type": "string"}},
            "posture": ref("posture"),
            "internal_forces": ref("internalForces"),
            "timeout": number,
            "on_timeout": {"type": "string"},
            "transitions": {"type": "array", "items": ref("transition")},
            "pause_when": {"anyOf": [ref("condition"), {"type": "array", "items": ref("condition")}]},
        })),
        "additionalProperties": False,
    }
    robots = _robot_names()
    return {
        "$schema": JSON_SCHEMA_DIALECT,
        "$id": "https://wbosc.dev/schemas/skill.schema.json",
        "title": "wbosc skill",
        "description": "A whole-body skill: a state machine whose states are action primitives "
                       "(contacts + prioritized task objects), see behaviors/FORMAT.md.",
        "type": "object",
        "properties": _props(TOP_KEYS, {
            "robot": {"type": "string", "anyOf": [
                {"enum": robots, "description": "a robot shipped in controller/robots"} if robots else {"minLength": 1},
                {"pattern": r"\.ya?ml$", "description": "a robot description file, relative to this skill file"},
            ]},
            "name": {"type": "string"},
            "description": {"type": "string"},
            "scene": {"type": "array", "items": ref("sceneObject")},
            "parameters": {"type": "object", "propertyNames": {"pattern": r"^[A-Za-z_][A-Za-z0-9_]*$"},
                           "additionalProperties": ref("parameterValue")},
            "templates": {"type": "object", "additionalProperties": ref("template")},
            "initial_state": {"type": "string"},
            "states": {"type": "object", "additionalProperties": ref("state"), "minProperties": 1},
            "terminal": {"type": "array", "items": {"type": "string"}},
            "physics": PHYSICS_SCHEMA,
            "model_rate": MODEL_RATE_SCHEMA,
            "expect": _with_parameters(EXPECT_SCHEMA),
            "sweep": _with_parameters(SWEEP_SCHEMA),
            "joint_limits": _default_limits_schema(types, common),
            "guard": GUARD_SCHEMA,
        }),
        "required": list(REQUIRED_TOP),
        "additionalProperties": False,
        "definitions": definitions,
    }


def _default_limits_schema(types: Mapping[str, dict], common: dict) -> dict:
    """``joint_limits:``: true / false, or the keys of a joint_limits task but its name and type."""
    fragment = types.get("joint_limits", {})
    props = {k: v for k, v in fragment.get("properties", {}).items() if k not in TASK_COMMON_KEYS}
    props.update({k: common[k] for k in ("kp", "kd")})
    return {"anyOf": [{"type": "boolean"}, {"type": "object", "properties": _nullable(props),
                                            "additionalProperties": False}]}


def _robot_names() -> list[str]:
    try:
        return available_robots()
    except Exception:  # pragma: no cover - a broken install must not break the schema
        return []


def schema_json(registry: Mapping[str, object] | None = None, robot: object | None = None) -> str:
    return json.dumps(build_schema(registry, robot), indent=2, sort_keys=False)
