"""Conditions and goal kinds are self-describing: one module each, found by the registry.

The shipped ones all come from their modules (keys, schema fragments); a condition written here,
in a package of its own registered through the registry's public API, is parsed (with
``file:line:col`` problems), validated against the JSON Schema, and evaluated by a real runner
on the real G1 in MuJoCo, with no other file touched.
"""

from __future__ import annotations

import sys
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import jsonschema
import numpy as np
import pytest

from wbosc.behaviors.format import schema_validation
from wbosc.behaviors.format.loader import check_skill, load_skill
from wbosc.behaviors.format.registry import CONDITIONS, GOAL_KINDS, Kinds
from wbosc.behaviors.format.schema import build_schema
from wbosc.behaviors.runtime.conditions import describe
from wbosc.behaviors.runtime.runner import BehaviorRunner
from wbosc.controller.problems import Problems
from wbosc.controller.yaml_source import read_yaml, to_python


def test_every_condition_and_goal_kind_comes_from_its_module() -> None:
    assert sorted(CONDITIONS) == ["after", "all", "any", "blocked", "contact_force", "converged", "event",
                                  "fallen", "infeasible", "not"]
    assert sorted(GOAL_KINDS) == ["constant", "frame", "object", "ramp", "sinusoid"]
    for key, condition in CONDITIONS.items():
        assert condition.KEY == key and condition.__module__.startswith("wbosc.behaviors.format.conditions.")
        assert condition.SCHEMA["description"], key
    assert [key for key, kind in GOAL_KINDS.items() if kind.PLAIN] == ["constant"]
    assert sorted(key for key, kind in GOAL_KINDS.items() if kind.TRAJECTORY) == ["ramp", "sinusoid"]
    definitions = build_schema()["definitions"]
    assert definitions["condition"]["properties"] == {key: c.SCHEMA for key, c in CONDITIONS.items()}


@contextmanager
def _package_of_own(tmp_path: Path, monkeypatch: pytest.MonkeyPatch, name: str, modules: dict[str, str]
                    ) -> Iterator[str]:
    """A package ``name`` with ``modules`` (file stem: source), importable for the duration."""
    package = tmp_path / name
    package.mkdir()
    (package / "__init__.py").write_text(f'"""{name}: written by a test."""\n')
    for stem, source in modules.items():
        (package / f"{stem}.py").write_text(source)
    monkeypatch.syspath_prepend(str(tmp_path))
    try:
        yield name
    finally:
        for module in [m for m in sys.modules if m == name or m.startswith(name + ".")]:
            del sys.modules[module]


@contextmanager
def _registered(kinds: Kinds, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, package: str, key: str,
                source: str) -> Iterator[Any]:
    """The class ``key`` of module ``package.key`` (``source``), registered in ``kinds`` through the
    registry's public API for the duration."""
    with _package_of_own(tmp_path, monkeypatch, package, {key: source}):
        added = kinds.add_package(package)
        try:
            assert added == (key,)
            yield kinds[key]
        finally:
            kinds.remove(added)
    assert key not in kinds


LATE = """\
from dataclasses import dataclass
from wbosc.behaviors.format.conditions.after import After

@dataclass(frozen=True)
class Late(After):
    KEY = "after"
"""


def test_a_key_cannot_be_registered_twice(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    with _package_of_own(tmp_path, monkeypatch, "second_after", {"late": LATE}) as package:
        with pytest.raises(TypeError, match="condition 'after' of second_after.late is already defined by "
                                            "wbosc.behaviors.format.conditions.after"):
            CONDITIONS.add_package(package)
    assert CONDITIONS["after"].__module__ == "wbosc.behaviors.format.conditions.after"


#: A condition written by a user: the hand (any task) has been pushed away from its goal.
DIVERGED = '''\
"""``diverged``: a task's error norm above a threshold (it is being pushed away from its goal)."""

from __future__ import annotations

from dataclasses import dataclass

from wbosc.behaviors.format.condition import Condition, ConditionContext
from wbosc.behaviors.format.schema_refs import described, ref
from wbosc.controller.problems import Span


@dataclass(frozen=True)
class Diverged(Condition):
    KEY = "diverged"
    SCHEMA = {
        "type": "object",
        "properties": {
            "task": described({"type": "string"}, "Task name in this state."),
            "error": described(ref("number"), "Error norm threshold."),
        },
        "required": ["task", "error"],
        "additionalProperties": False,
        "description": "{task, error}: the task's error norm above a threshold.",
    }

    task: str
    error: float
    span: Span

    @classmethod
    def parse(cls, reader, value, span):
        args = reader.arguments(value, cls)
        if args is None:
            return None
        task = reader.task(args.get("task"), "diverged")
        error = reader.number(args.get("error"), "diverged error", 0.0)
        return None if task is None or error is None else cls(task, error, span)

    def holds(self, context: ConditionContext) -> bool:
        return context.primitive.task(self.task).error_norm > self.error

    def describe(self, nested: bool = False) -> str:
        return f"{self.task} diverged (error > {self.error:g})"
'''

SKILL = """\
robot: g1
initial_state: hold
terminal: [pushed]
states:
  hold:
    contacts: [left_foot, right_foot]
    tasks:
      - {name: com, type: com, kp: 400.0}
      - {name: hand, type: position, frame: right_hand, kp: 100.0, goal: {frame: right_hand}}
    posture: {goal: home, kp: 50.0}
    transitions:
      - {to: pushed, when: {diverged: {task: hand, error: 0.02}}}
      - {to: moved, when: {after: 0.2}}
  moved:
    base: hold
    tasks:
      - {name: hand, goal: {frame: right_hand, offset: [0.1, 0.0, 0.0]}}
    transitions:
      - {to: pushed, when: {all: [{diverged: {task: hand, error: 0.05}}, {not: {fallen: true}}]}}
  pushed:
    base: hold
    transitions: []
"""


@pytest.fixture
def diverged(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Iterator[Any]:
    """The ``diverged`` condition, from a package of its own, registered for one test."""
    with _registered(CONDITIONS, tmp_path, monkeypatch, "my_conditions", "diverged", DIVERGED) as diverged:
        yield diverged


def _at(text: str, marker: str) -> str:
    """``line:col`` (1-based) of ``marker`` in ``text``."""
    index = text.index(marker)
    return f"{text.count(chr(10), 0, index) + 1}:{index - text.rfind(chr(10), 0, index)}"


def _errors(path: Path, text: str) -> list[str]:
    path.write_text(text)
    skill, problems = check_skill(path)
    assert skill is None
    return [str(p).removeprefix(f"{path}:") for p in problems if p.severity == "error"]


def test_a_condition_of_ones_own_is_parsed_and_checked(tmp_path: Path, diverged: Any) -> None:
    path = tmp_path / "push.yaml"
    path.write_text(SKILL)
    skill = load_skill(path)
    first = skill.states["hold"].transitions[0].when
    assert first == diverged("hand", 0.02, first.span)
    assert f"{first.span.line}:{first.span.col}" == _at(SKILL, "{diverged: {task: hand, error: 0.02}}")
    assert describe(skill.states["moved"].transitions[0].when) == "hand diverged (error > 0.05) and not (fallen)"

    text = SKILL.replace("{task: hand, error: 0.02}", "{task: hand, eror: 0.02}")
    assert _errors(tmp_path / "broken.yaml", text) == [  # in file order
        f"{_at(text, '{task: hand, eror')}: error: diverged: missing required key 'error'",
        f"{_at(text, 'eror')}: error: unknown key 'eror' in diverged; did you mean 'error'?",
    ]
    text = SKILL.replace("{task: hand, error: 0.02}", "{task: hnd, error: -1}")
    assert _errors(tmp_path / "broken.yaml", text) == [
        f"{_at(text, 'hnd')}: error: diverged: no task 'hnd' in this state; did you mean 'hand'?",
        f"{_at(text, '-1')}: error: diverged error: must be >= 0, got -1",
    ]


def test_a_condition_of_ones_own_is_in_the_json_schema(tmp_path: Path, diverged: Any) -> None:
    schema = build_schema()
    assert schema["definitions"]["condition"]["properties"]["diverged"] == diverged.SCHEMA
    jsonschema.Draft7Validator.check_schema(schema)
    path = tmp_path / "push.yaml"
    path.write_text(SKILL)
    problems = Problems()
    data = to_python(read_yaml(path, problems))
    assert schema_validation.validate(schema, data) == []
    data["states"]["hold"]["transitions"][0]["when"] = {"diverged": {"task": "hand"}}
    assert [path for path, _ in schema_validation.validate(schema, data)] == [
        ("states", "hold", "transitions", 0, "when", "diverged")]


def test_a_condition_of_ones_own_drives_a_real_run(tmp_path: Path, diverged: Any) -> None:
    """While the hand holds still the condition stays false (the timer fires); once the goal is
    10 cm away it holds at the first tick of the state."""
    path = tmp_path / "push.yaml"
    path.write_text(SKILL)
    runner = BehaviorRunner(load_skill(path))
    for _ in range(400):
        runner.tick()
        if runner.current_state == "pushed":
            break
    assert [(r.from_state, r.to_state, r.cause) for r in runner.log] == [
        (None, "hold", runner.log[0].cause),
        ("hold", "moved", "after 0.2 s"),
        ("moved", "pushed", "hand diverged (error > 0.05) and not (fallen)"),
    ]
    assert runner.log[2].time - runner.log[1].time == pytest.approx(0.001, abs=1e-9)  # the first tick in moved
    assert not runner.fallen


#: A goal kind written by a user: hold the value at state entry, then jump to `to` at `at` seconds.
STEP = '''\
"""``{step: {to, at}}``: the value at state entry until ``at`` seconds, then ``to``."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from wbosc.behaviors.format.goal_kind import GoalKind, GoalSource, GoalTrack
from wbosc.behaviors.format.goal_kinds.trajectory import Trajectory
from wbosc.behaviors.format.schema_refs import ref
from wbosc.controller.problems import Span


@dataclass(frozen=True)
class StepGoal(Trajectory):
    KEY = "step"
    NOUN = "a step"
    DESCRIPTION = "{to, at}: the value at state entry until `at` s, then `to`."
    ARGUMENTS = {"to": "Value after the step.", "at": "Seconds in state."}
    REQUIRED = ("to", "at")

    end: GoalKind
    at: float
    span: Span

    @classmethod
    def argument_schemas(cls, endpoint):
        return {"to": endpoint, "at": ref("number")}

    @classmethod
    def parse(cls, reader, node):
        body = reader.body(node, cls)
        if body is None:
            return None
        end = reader.endpoint(body.get("to"))
        at = reader.number(body.get("at"), "step at", 0.0)
        return None if end is None or at is None else cls(end, at, node.span)

    def track(self, source: GoalSource) -> GoalTrack:
        before, after = source.current(), self.end.endpoint(source)()
        zero = np.zeros_like(after)
        return GoalTrack(lambda t: (before if t < self.at else after, zero, zero), moving=True, settles_at=self.at)
'''

STEP_SKILL = """\
robot: g1
scene:
  - {name: marker, shape: box, size: [0.02, 0.02, 0.02], position: [0.5, 0.0, 1.2], mobility: mocap,
     collide: false, motion: {step: {to: [0.5, 0.0, 1.4], at: 0.05}}}
initial_state: stand
states:
  stand:
    contacts: [left_foot, right_foot]
    tasks:
      - {name: com, type: com, kp: 400.0}
      - {name: hand, type: position, frame: right_hand, kp: 100.0,
         goal: {step: {to: {frame: right_hand, offset: [0.0, 0.0, 0.05]}, at: 0.05}}}
    posture: {goal: home, kp: 50.0}
"""


@pytest.fixture
def step(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Iterator[Any]:
    """The ``step`` goal kind, from a package of its own, registered for one test."""
    with _registered(GOAL_KINDS, tmp_path, monkeypatch, "my_goal_kinds", "step", STEP) as step:
        yield step


def test_a_goal_kind_of_ones_own_is_parsed_checked_and_in_the_schema(tmp_path: Path, step: Any) -> None:
    path = tmp_path / "step.yaml"
    path.write_text(STEP_SKILL)
    skill = load_skill(path)
    assert isinstance(skill.states["stand"].task("hand").goal, step)  # a task goal: its type accepts every kind
    assert isinstance(skill.scene[0].motion, step)  # a scene motion: any trajectory kind
    text = STEP_SKILL.replace("{frame: right_hand, offset: [0.0, 0.0, 0.05]}, at", "[0.3, 0.0], at")
    assert _errors(tmp_path / "broken.yaml", text) == [
        f"{_at(text, '[0.3, 0.0]')}: error: task 'hand': goal: expected a list of 3 values, got 2"]
    text = STEP_SKILL.replace("{frame: right_hand, offset: [0.0, 0.0, 0.05]}", "{ramp: {to: [0, 0, 1], duration: 1}}")
    assert _errors(tmp_path / "broken.yaml", text) == [
        f"{_at(text, '{ramp: {to')}: error: task 'hand': a ramp cannot be nested inside a ramp, sinusoid or step"]

    schema = build_schema()
    jsonschema.Draft7Validator.check_schema(schema)
    hand_goal = schema["definitions"]["goal.position"]["anyOf"]
    assert step.schema({"$ref": "#/definitions/endpoint.position"}, {}) in hand_goal
    problems = Problems()
    data = to_python(read_yaml(path, problems))
    assert schema_validation.validate(schema, data) == []
    del data["states"]["stand"]["tasks"][1]["goal"]["step"]["at"]
    assert schema_validation.validate(schema, data) != []


def test_a_goal_kind_of_ones_own_drives_a_task_and_a_scene_object(tmp_path: Path, step: Any) -> None:
    """The hand's goal and the marker (measured on the plant) hold, then jump at 0.05 s."""
    path = tmp_path / "step.yaml"
    path.write_text(STEP_SKILL)
    runner = BehaviorRunner(load_skill(path))
    hand = runner.task("hand")
    start = hand.goal_vector().copy()
    for _ in range(30):
        runner.tick()
    assert runner.time_in_state < 0.05
    np.testing.assert_array_equal(hand.goal_vector(), start)
    np.testing.assert_allclose(runner.plant.object_pose("marker")[0], [0.5, 0.0, 1.2], atol=1e-9)
    for _ in range(40):
        runner.tick()
    np.testing.assert_allclose(hand.goal_vector(), start + [0.0, 0.0, 0.05], atol=1e-12)
    np.testing.assert_allclose(runner.plant.object_pose("marker")[0], [0.5, 0.0, 1.4], atol=1e-9)
