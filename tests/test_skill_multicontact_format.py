"""The skill format's compliant multi-contact keys: contacts on objects, automatic tensions,
internal-force gains, ``start_motion``, ``for:`` on ``contact_force`` and tension inheritance.

Real files and the real G1 description: errors name the line and say what to do.
"""

from __future__ import annotations

from wbosc.behaviors.format.conditions.contact_force import ContactForce
from wbosc.behaviors.format.goal_kinds.ramp import RampGoal
from wbosc.behaviors.format.goal_kinds.sinusoid import SinusoidGoal
from wbosc.behaviors.format.loader import check_skill, load_skill
from wbosc.behaviors.runtime.conditions import ConditionContext, holds, track_durations

HEAD = """\
robot: g1
scene:
  - {name: table_top, shape: box, size: [0.5, 0.9, 0.04], position: [0.45, 0.0, 0.68], mobility: mocap,
     motion: {sinusoid: {amplitude: [0, 0, 0.02], frequency: 0.6}}}
  - {name: shelf, shape: box, size: [0.2, 0.2, 0.2], position: [1.0, 0.0, 0.5]}
states:
"""
STATES = """\
  stand:
    contacts: [left_foot, right_foot]
    tasks:
      - {name: com, type: com, kp: 400.0}
    posture: {goal: home, kp: 50.0}
    internal_forces:
      tensions: {left_foot-right_foot: {ramp: {to: 5.0, duration: 1.0}}}
    transitions:
      - {to: lean, when: {contact_force: {contact: left_hand_flat, above: 5.0, for: 0.05}}}
  lean:
    base: stand
    contacts:
      - left_foot
      - right_foot
      - {name: left_hand_flat, on: table_top}
      - {name: right_hand, normal: [0, 0, 2]}
    start_motion: table_top
    internal_forces:
      tensions: {auto: true, left_hand_flat-right_foot: {sinusoid: {amplitude: 3.0, frequency: 0.5}},
                 left_foot-right_foot: {sinusoid: {amplitude: 1.0, frequency: 0.5}}}
      kp: 0.3
      ki: 30.0
      limit: 10.0
      blend: 0.8
    transitions:
      - {to: done, when: {after: 1.0}}
  done:
    base: lean
    internal_forces:
      tensions: {auto: false, left_foot-right_foot: auto, left_hand_flat-right_foot: 2.0}   # merged per pair
initial_state: stand
terminal: [done]
"""


def _problems(tmp_path, states: str) -> list[str]:
    path = tmp_path / "skill.yaml"
    path.write_text(HEAD + states)
    skill, problems = check_skill(path)
    return [str(p) for p in problems if p.severity == "error"]


def test_the_multicontact_keys_load(tmp_path) -> None:
    path = tmp_path / "skill.yaml"
    path.write_text(HEAD + STATES)
    skill = load_skill(path)
    lean, done, stand = skill.states["lean"], skill.states["done"], skill.states["stand"]
    assert lean.contacts == ("left_foot", "right_foot", "left_hand_flat", "right_hand")
    assert lean.supports["left_hand_flat"].on == "table_top" and lean.supports["left_hand_flat"].normal is None
    assert lean.supports["right_hand"].on is None and lean.supports["right_hand"].normal == (0.0, 0.0, 1.0)
    assert lean.start_motion == ("table_top",) and done.start_motion == ()  # an entry action: not inherited
    forces = lean.internal_forces
    assert forces.auto_all and (forces.kp, forces.ki, forces.limit, forces.blend) == (0.3, 30.0, 10.0, 0.8)
    # a child's tension goal replaces the base's whole: a sinusoid over a ramp, not a mix of both
    assert isinstance(stand.internal_forces.tensions["left_foot-right_foot"], RampGoal)
    assert isinstance(forces.tensions["left_foot-right_foot"], SinusoidGoal)
    # per-pair automatic tensions in the mapping form; the other listed tension fixed
    assert not done.internal_forces.auto_all and done.internal_forces.auto_pairs == ("left_foot-right_foot",)
    assert done.internal_forces.tensions["left_hand_flat-right_foot"] == 2.0
    condition = stand.transitions[0].when
    assert isinstance(condition, ContactForce) and condition.duration == 0.05


def test_tensions_auto_shorthand(tmp_path) -> None:
    states = STATES.replace(
        """      tensions: {auto: true, left_hand_flat-right_foot: {sinusoid: {amplitude: 3.0, frequency: 0.5}},
                 left_foot-right_foot: {sinusoid: {amplitude: 1.0, frequency: 0.5}}}""", "      tensions: auto")
    path = tmp_path / "skill.yaml"
    path.write_text(HEAD + states)
    lean = load_skill(path).states["lean"]
    assert lean.internal_forces.auto_all and not lean.internal_forces.tensions


def test_contact_errors_name_the_line(tmp_path) -> None:
    errors = _problems(tmp_path, STATES.replace("{name: left_hand_flat, on: table_top}",
                                                "{name: left_hand_flat, on: tabel}"))
    assert any("no scene object 'tabel'" in e and "table_top" in e and ":21:" in e for e in errors), errors
    assert len(errors) == 1, errors  # the contact is kept: nothing cascades from it
    errors = _problems(tmp_path, STATES.replace("{name: left_hand_flat, on: table_top}",
                                                "{name: left_hand_flat, normal: [0, 0, 1]}"))
    assert any("is flat: its normal is its own surface's" in e for e in errors), errors
    errors = _problems(tmp_path, STATES.replace("normal: [0, 0, 2]", "normal: [0, 0, 0]"))
    assert any("normal: expected a non-zero [x, y, z]" in e for e in errors), errors
    errors = _problems(tmp_path, STATES.replace("{name: right_hand, normal: [0, 0, 2]}",
                                                "{name: right_hand, under: shelf}"))
    assert any("unknown key 'under'" in e for e in errors), errors


def test_start_motion_needs_a_moving_object(tmp_path) -> None:
    errors = _problems(tmp_path, STATES.replace("start_motion: table_top", "start_motion: shelf"))
    assert any("'shelf' is not a scene object with a `motion:`" in e for e in errors), errors
    errors = _problems(tmp_path, STATES.replace("start_motion: table_top", "start_motion: [table_tip]"))
    assert any("table_tip" in e and "table_top" in e for e in errors), errors


def test_auto_twice_is_an_error(tmp_path) -> None:
    errors = _problems(tmp_path, STATES.replace("left_foot-right_foot: {sinusoid: {amplitude: 1.0, frequency: 0.5}}}",
                                                "left_foot-right_foot: auto}"))
    assert any("every tension is already automatic" in e for e in errors), errors


def test_contact_force_holds_only_after_its_duration(tmp_path) -> None:
    condition = ContactForce("left_hand_flat", 5.0, None, None, duration=0.05)
    context = ConditionContext(0.0, None, {}, {"left_hand_flat": 8.0}, set(), False)
    held = []
    for tick in range(100):
        context.time_in_state = tick * 0.001
        context.contact_forces["left_hand_flat"] = 8.0 if tick != 30 else 1.0  # one dip resets the clock
        track_durations(condition, context)
        held.append(holds(condition, context))
    assert not any(held[:81]) and all(held[81:])
