"""The JSON Schema of the skill format: built from the task registry, accepts the shipped skills."""

from __future__ import annotations

import json
from pathlib import Path

import jsonschema
import pytest
import yaml

from wbosc.behaviors.format import schema as fmt
from wbosc.behaviors.format import schema_validation
from wbosc.behaviors.format.registry import CONDITIONS
from wbosc.behaviors.format.schema import build_schema, schema_json
from wbosc.controller.problems import Problems
from wbosc.controller.yaml_source import read_yaml, to_python
from wbosc.primitives.registry import TASK_TYPES

REPO = Path(__file__).resolve().parents[1]
SKILLS = sorted((REPO / "yaml_skills").glob("*.yaml"))


@pytest.fixture(scope="module")
def schema() -> dict:
    return json.loads(schema_json())


def test_structure(schema: dict) -> None:
    assert schema["$schema"] == "http://json-schema.org/draft-07/schema#"
    assert set(schema["properties"]) == set(fmt.TOP_KEYS)
    assert schema["required"] == list(fmt.REQUIRED_TOP)
    definitions = schema["definitions"]
    assert set(definitions["state"]["properties"]) == set(fmt.STATE_KEYS)
    assert set(definitions["condition"]["properties"]) == set(CONDITIONS)
    assert set(definitions["transition"]["properties"]) == set(fmt.TRANSITION_KEYS)
    assert set(definitions["sceneObject"]["properties"]) == set(fmt.SCENE_KEYS)
    assert definitions["task"]["properties"]["type"]["anyOf"][0]["enum"] == sorted(TASK_TYPES)
    for key in ("robot", "states", "initial_state"):
        assert schema["properties"][key]["description"]
    for key, prop in definitions["state"]["properties"].items():
        assert prop.get("description"), key


def test_every_ref_resolves(schema: dict) -> None:
    def walk(node):
        if isinstance(node, dict):
            if "$ref" in node:
                name = node["$ref"].removeprefix("#/definitions/")
                assert name in schema["definitions"], node["$ref"]
            for value in node.values():
                walk(value)
        elif isinstance(node, list):
            for value in node:
                walk(value)
    walk(schema)


def test_type_specific_keys_come_from_the_registry(schema: dict) -> None:
    per_type = {branch["if"]["properties"]["type"]["const"]: branch["then"]
                for branch in schema["definitions"]["task"]["allOf"]}
    assert set(per_type) == set(TASK_TYPES)
    for name, cls in TASK_TYPES.items():
        for key in cls.CONFIG_SCHEMA.get("properties", {}):
            assert key in per_type[name]["properties"], (name, key)
        assert per_type[name]["additionalProperties"] is False


def test_schema_from_a_custom_registry() -> None:
    custom = {"wrench": {"properties": {"frame": {"type": "string"}, "axes": {"type": "string"}},
                         "required": ["frame"]}}
    schema = build_schema(custom)
    (branch,) = schema["definitions"]["task"]["allOf"]
    assert branch["if"]["properties"]["type"]["const"] == "wrench"
    assert branch["then"]["required"] == ["frame"]


@pytest.mark.parametrize("path", SKILLS, ids=lambda p: p.name)
def test_accepts_shipped_skills(schema: dict, path: Path) -> None:
    problems = Problems()
    data = to_python(read_yaml(path, problems))  # YAML 1.2, as the loader (and editors) read it: `on:` is a key
    assert not problems.items
    assert schema_validation.validate(schema, data) == []
    jsonschema.Draft7Validator.check_schema(schema)  # the committed schema is valid Draft 7
    assert list(jsonschema.Draft7Validator(schema).iter_errors(data)) == []


def test_rejects_obvious_mistakes(schema: dict) -> None:
    data = yaml.safe_load((REPO / "yaml_skills" / "reach.yaml").read_text())
    data["states"]["look"]["tasks"][0]["type"] = "gazee"
    data["states"]["look"]["transitions"][0]["when"] = {"converged": {"task": "gaze"}}
    data["bogus"] = 1
    errors = schema_validation.validate(schema, data)
    paths = {path for path, _ in errors}
    assert ("bogus",) in paths
    assert ("states", "look", "tasks", 0, "type") in paths
    assert any(p[:4] == ("states", "look", "transitions", 0) for p in paths)


@pytest.mark.parametrize("robot, valid", [("g1", True), ("robots/my_robot.yaml", True), ("../r.yml", True),
                                          ("g2", False), ("", False)])
def test_robot_is_a_shipped_name_or_a_description_file(schema: dict, robot: str, valid: bool) -> None:
    data = yaml.safe_load((REPO / "yaml_skills" / "stand.yaml").read_text())
    data["robot"] = robot
    assert (schema_validation.validate(schema, data) == []) is valid


@pytest.mark.parametrize("task, valid", [
    ({"name": "c", "type": "com", "goal": [0.0, "$dy", 0.7]}, True),
    ({"name": "c", "type": "com", "goal": [0.0, 0.7]}, False),
    ({"name": "c", "type": "com", "goal": {"ramp": {"to": [0.0, 0.7], "duration": 1.0}}}, False),
    ({"name": "c", "type": "com", "goal": {"ramp": {"to": {"frame": "left_foot", "offset": "$o"}, "duration": 1.0}}},
     True),
    ({"name": "c", "type": "com", "goal": {"frame": "left_foot", "offset": [0.0, 0.1]}}, False),
    ({"name": "o", "type": "orientation", "frame": "pelvis", "goal": {"rpy": [0.0, 0.0]}}, False),
    ({"name": "p", "type": "pose", "frame": "right_foot", "goal": {"position": "$p", "rpy": [0, 0, 0]}}, True),
    ({"name": "p", "type": "pose", "frame": "right_foot", "goal": [0.0, 0.0, 0.0]}, False),
    ({"name": "k", "type": "posture", "goal": {"left_knee_joint": "$bend"}}, True),
    ({"name": "k", "type": "posture", "goal": {"object": "box"}}, False),
    ({"name": "k", "type": "posture", "goal": "hom"}, False),
], ids=lambda v: str(v) if isinstance(v, bool) else v["type"] + " " + str(v["goal"]))
def test_goal_shapes_per_task_type(schema: dict, task: dict, valid: bool) -> None:
    """Editors see each type's goal shape (with $parameters anywhere) and the goal forms it accepts."""
    skill = {"robot": "g1", "initial_state": "a", "states": {"a": {"tasks": [task]}}}
    assert (schema_validation.validate(schema, skill) == []) is valid


def test_committed_schema_file_is_current(schema: dict) -> None:
    """behaviors/skill.schema.json is what editors load; regenerate with `wbosc schema -o ...`."""
    committed = json.loads((REPO / "behaviors" / "skill.schema.json").read_text())
    assert committed == schema, "run: wbosc schema -o behaviors/skill.schema.json"
