"""The loaded representation: base merging, templates, levels, parameters, goals, spans."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from wbosc.behaviors.format.conditions.after import After
from wbosc.behaviors.format.conditions.all_of import AllOf
from wbosc.behaviors.format.conditions.any_of import AnyOf
from wbosc.behaviors.format.conditions.contact_force import ContactForce
from wbosc.behaviors.format.conditions.converged import Converged
from wbosc.behaviors.format.conditions.event import Event
from wbosc.behaviors.format.conditions.fallen import Fallen
from wbosc.behaviors.format.conditions.infeasible import Infeasible
from wbosc.behaviors.format.conditions.negation import Not
from wbosc.behaviors.format.goal_kinds.constant import ConstantGoal
from wbosc.behaviors.format.goal_kinds.frame import FrameGoal
from wbosc.behaviors.format.goal_kinds.object import ObjectGoal
from wbosc.behaviors.format.goal_kinds.ramp import RampGoal
from wbosc.behaviors.format.goal_kinds.sinusoid import SinusoidGoal
from wbosc.behaviors.format.loader import load_skill
from wbosc.behaviors.runtime.conditions import describe
from wbosc.controller.problems import Span
from wbosc.primitives.registry import TASK_TYPES

REPO = Path(__file__).resolve().parents[1]

SKILL = """\
robot: g1
scene:
  - {name: box, shape: box, size: [0.1, 0.1, 0.1], position: [0.4, -0.2, 0.75], mobility: mocap, teleop: true}
parameters:
  hand_kp: 300.0
  sway: [0.0, 0.03, 0.0]
  bend: {left_knee_joint: 0.6, right_knee_joint: 0.6}
templates:
  hand: {type: position, frame: right_hand, kp: $hand_kp, max_velocity: 0.5}
states:
  base_stance:
    abstract: true
    contacts: [left_foot, right_foot]
    tasks:
      - {name: com, type: com, kp: [100.0, 100.0, 400.0]}
      - level:
          - {name: pelvis, type: orientation, frame: pelvis, goal: [0.0, 0.0, 0.0]}
          - {name: torso, type: orientation, frame: torso}
    posture: {goal: home, kp: 40.0}
    internal_forces:
      tensions: {left_foot-right_foot: 5.0}
      normal_moments: {left_foot: 0.0}
      cop: {right_foot: [0.01, 0.0]}
    timeout: 5.0
  sway:
    base: base_stance
    tasks:
      - name: com
        goal: {sinusoid: {amplitude: $sway, frequency: 0.3, fade_in: 1.0}}
      - {use: hand, name: right_hand, goal: {frame: right_hand, offset: [0.1, 0.0, 0.0]}}
      - {name: gaze, type: gaze, goal: {object: box}, before: right_hand}
    transitions:
      - to: crouch
        when: {all: [{after: 2.0}, {not: {fallen: true}}]}
        confirm: true
      - to: crouch
        when: {any: [{event: go}, {contact_force: {contact: left_foot, below: 10.0}}]}
      - to: crouch
        when: {infeasible: {task: right_hand, condition: 500.0, for: 0.2}}
  crouch:
    base: sway
    remove_tasks: [gaze]
    tasks:
      - {name: right_hand, kp: 50.0}
      - {name: knees, type: posture, joints: ["*_knee_joint"], goal: {ramp: {to: $bend, duration: 1.0}}}
    posture: {kp: 20.0}
    internal_forces:
      tensions: {left_foot-right_foot: 0.0}
    timeout: null
    transitions:
      - {to: sway, when: {converged: {task: knees, error: 0.01, speed: 0.05}}}
initial_state: sway
terminal: [crouch]
"""


@pytest.fixture()
def skill(tmp_path: Path):
    path = tmp_path / "skill.yaml"
    path.write_text(SKILL)
    return load_skill(path)


def line_of(marker: str, occurrence: int = 1) -> int:
    index = -1
    for _ in range(occurrence):
        index = SKILL.index(marker, index + 1)
    return SKILL.count("\n", 0, index) + 1


def test_top_level(skill) -> None:
    assert skill.robot == "g1"
    assert skill.name == "skill"
    assert skill.initial_state == "sway"
    assert skill.terminal == ("crouch",)
    assert skill.runnable_states() == ["sway", "crouch"]
    (box,) = skill.scene
    assert box.name == "box" and box.teleop and box.object.mobility == "mocap"
    assert skill.scene_objects()[0].size == (0.1, 0.1, 0.1)
    assert skill.parameters["sway"].value == [0.0, 0.03, 0.0]


def test_levels_templates_and_before(skill) -> None:
    sway = skill.states["sway"]
    assert [[t.name for t in level] for level in sway.levels] == [
        ["com"], ["pelvis", "torso"], ["gaze"], ["right_hand"]
    ]
    assert [t.priority for t in sway.tasks] == [0, 1, 1, 2, 3]
    hand = sway.task("right_hand")
    assert hand.type == "position" and hand.template == "hand"
    assert hand.config == {"frame": "right_hand"}
    assert hand.kp == 300.0 and hand.kd == pytest.approx(2 * math.sqrt(300.0)) and hand.max_velocity == 0.5
    assert hand.goal == FrameGoal("right_hand", (0.1, 0.0, 0.0), hand.goal.span)


def test_base_merging(skill) -> None:
    base, sway, crouch = (skill.states[n] for n in ("base_stance", "sway", "crouch"))
    assert base.abstract and not sway.abstract
    assert sway.base == "base_stance" and crouch.base == "sway"
    com = sway.task("com")
    assert com.kp == (100.0, 100.0, 400.0) and com.kd == pytest.approx((20.0, 20.0, 40.0))
    assert "kp" in com.inherited and "goal" not in com.inherited
    assert isinstance(com.goal, SinusoidGoal) and com.goal.center is None
    assert com.goal.amplitude == (0.0, 0.03, 0.0) and com.goal.fade_in == 1.0 and com.goal.phase == 0.0
    # crouch: gaze removed, right_hand re-tuned in place, knees appended, timeout removed by null
    assert [[t.name for t in level] for level in crouch.levels] == [
        ["com"], ["pelvis", "torso"], ["right_hand"], ["knees"]
    ]
    assert crouch.task("right_hand").kp == 50.0 and crouch.task("right_hand").max_velocity == 0.5
    assert crouch.timeout is None and sway.timeout == 5.0
    assert crouch.posture.kp == 20.0 and crouch.posture.goal.value == "home"  # posture mapping merged
    assert crouch.internal_forces.tensions == {"left_foot-right_foot": 0.0}
    assert crouch.internal_forces.normal_moments == {"left_foot": 0.0}  # nested mapping merged
    assert crouch.internal_forces.cop == {"right_foot": (0.01, 0.0)}
    assert [t.to for t in crouch.transitions] == ["sway"]  # lists are replaced


def test_joint_wildcards_and_ramp_to_parameter(skill) -> None:
    knees = skill.states["crouch"].task("knees")
    assert knees.config["joints"] == ["left_knee_joint", "right_knee_joint"]
    assert knees.kp == TASK_TYPES["posture"].DEFAULT_KP
    assert isinstance(knees.goal, RampGoal) and knees.goal.start is None and knees.goal.duration == 1.0
    assert knees.goal.end.value == {"left_knee_joint": 0.6, "right_knee_joint": 0.6}
    assert knees.goal.end.parameter == "bend"


def test_goals_and_conditions(skill) -> None:
    sway = skill.states["sway"]
    assert isinstance(sway.task("gaze").goal, ObjectGoal) and sway.task("gaze").goal.object == "box"
    assert sway.task("pelvis").goal == ConstantGoal((0.0, 0.0, 0.0), sway.task("pelvis").goal.span)
    assert sway.task("torso").goal is None  # no goal: hold the value at state entry
    first, second, third = sway.transitions
    assert first.confirm and not second.confirm
    assert isinstance(first.when, AllOf)
    after, negation = first.when.conditions
    assert after == After(2.0, after.span) and isinstance(negation, Not) and negation.condition.value is True
    assert isinstance(negation.condition, Fallen)
    assert isinstance(second.when, AnyOf)
    event, force = second.when.conditions
    assert isinstance(event, Event) and event.name == "go"
    assert (isinstance(force, ContactForce) and force.contact == "left_foot" and force.below == 10.0
            and force.above is None)
    assert third.when == Infeasible("right_hand", 500.0, 0.2, third.when.span)
    converged = skill.states["crouch"].transitions[0].when
    assert converged == Converged("knees", 0.01, 0.05, converged.span)


def test_spans_point_at_the_source(skill) -> None:
    """The GUI saves tuned gains back: kp's node position must be where kp is written."""
    sway, crouch = skill.states["sway"], skill.states["crouch"]
    hand_kp = sway.task("right_hand").locations["kp"]  # from the template
    assert (hand_kp.line, hand_kp.col) == (line_of("kp: $hand_kp"),
                                           SKILL.splitlines()[line_of("kp: $hand_kp") - 1].index("$hand_kp") + 1)
    assert crouch.task("right_hand").locations["kp"].line == line_of("kp: 50.0")
    com_kp = crouch.task("com").locations["kp"]  # inherited from the abstract base
    assert com_kp.line == line_of("kp: [100.0")
    assert "kd" not in crouch.task("com").locations  # default: insert it at the task's span
    assert sway.span.line == line_of("  sway:\n    base") + 1
    assert (sway.transitions[0].span.line == line_of("- to: crouch")
            and sway.transitions[0].span.file.endswith("skill.yaml"))
    assert skill.graph()[0][:2] == ("sway", "crouch")


def test_shipped_examples_load() -> None:
    stand = load_skill(REPO / "yaml_skills" / "stand.yaml")
    assert stand.initial_state == "settle" and stand.terminal == ("done",)
    assert all(s.contacts == ("left_foot", "right_foot") for s in stand.states.values())
    reach = load_skill(REPO / "yaml_skills" / "reach.yaml")
    assert [t.name for t in reach.states["reach"].tasks] == ["com", "pelvis", "right_hand", "gaze"]
    assert isinstance(reach.states["hold"].task("right_hand").goal, FrameGoal)


def test_condition_labels_bracket_nested_combinations() -> None:
    """Transition labels (runner log, state-machine graph, GUI) keep the structure of all / any / not."""
    span = Span("skill.yaml", 1, 1)
    after, converged, event = After(1.5, span), Converged("gaze", 0.03, None, span), Event("next", span)
    assert describe(AnyOf((after, event), span)) == "after 1.5 s or event 'next'"  # top level: no brackets
    assert describe(AnyOf((AllOf((after, converged), span), event), span)) == \
        "(after 1.5 s and gaze converged) or event 'next'"
    assert describe(AllOf((after, AnyOf((converged, event), span)), span)) == \
        "after 1.5 s and (gaze converged or event 'next')"
    assert describe(AllOf((after, Not(AnyOf((converged, event), span), span)), span)) == \
        "after 1.5 s and not (gaze converged or event 'next')"
    assert describe(AllOf((AnyOf((event,), span), after), span)) == "event 'next' and after 1.5 s"  # one-item any
    look_around = load_skill(REPO / "yaml_skills" / "look_around.yaml")
    (transition,) = look_around.states["follow_ball"].transitions
    assert describe(transition.when) == "(after 1.5 s and gaze converged) or event 'next'"
