"""Skill validation: broken files give precise ``file:line:col`` problems, never exceptions.

Everything here uses real files (pytest's tmp_path), the real G1 description and Pinocchio model
and the real task registry: no mocks.
"""

from __future__ import annotations

import random
from pathlib import Path

import pytest

from wbosc.behaviors.format.loader import SkillError, check_skill, load_skill
from wbosc.controller.yaml_source import MAX_DEPTH, MAX_FILE_BYTES

REPO = Path(__file__).resolve().parents[1]

VALID = """\
robot: g1
scene:
  - {name: box, shape: box, size: [0.1, 0.1, 0.1], position: [0.4, -0.2, 0.75]}
parameters:
  reach_kp: 300.0
  lift: [0.0, 0.0, 0.1]
templates:
  hand: {type: position, frame: right_hand, kp: $reach_kp}
states:
  stand:
    contacts: [left_foot, right_foot]
    tasks:
      - {name: com, type: com, kp: 400.0}
      - {name: pelvis, type: orientation, frame: pelvis, goal: [0.0, 0.0, 0.0]}
    posture: {goal: home, kp: 50.0}
    transitions:
      - {to: reach, when: {after: 0.5}}
  reach:
    base: stand
    tasks:
      - {use: hand, name: right_hand, goal: {ramp: {to: {object: box, offset: $lift}, duration: 2.0}}}
      - {name: gaze, type: gaze, goal: {object: box}}
    transitions:
      - {to: done, when: {converged: {task: right_hand, error: 0.01}}}
      - {to: stand, when: {infeasible: {task: right_hand, condition: 1000.0, for: 0.5}}}
  done:
    base: stand
    transitions: []
initial_state: stand
terminal: [done]
"""


def write(tmp_path: Path, text: str | bytes, name: str = "skill.yaml") -> Path:
    path = tmp_path / name
    if isinstance(text, bytes):
        path.write_bytes(text)
    else:
        path.write_text(text)
    return path


def position_of(text: str, marker: str, occurrence: int = 1) -> tuple[int, int]:
    """1-based (line, col) of the n-th occurrence of ``marker`` in ``text``."""
    index = -1
    for _ in range(occurrence):
        index = text.index(marker, index + 1)
    line = text.count("\n", 0, index) + 1
    col = index - (text.rfind("\n", 0, index) + 1) + 1
    return line, col


def errors_of(path: Path) -> list[str]:
    skill, problems = check_skill(path)
    assert skill is None, "expected the skill to be rejected"
    return [str(p) for p in problems if p.severity == "error"]


def test_valid_skill_loads(tmp_path: Path) -> None:
    skill, problems = check_skill(write(tmp_path, VALID))
    assert skill is not None, [str(p) for p in problems]
    assert problems == []
    assert list(skill.states) == ["stand", "reach", "done"]


# (name, old, new, marker in the new text, occurrence, expected message)
EDITS = [
    ("typo'd task type", "type: com,", "type: postrue,", "postrue", 1,
     "error: unknown task type 'postrue'; did you mean 'posture'?"),
    ("unknown frame", "frame: pelvis", "frame: pelvs", "pelvs", 1,
     "error: task 'pelvis': unknown frame 'pelvs'; did you mean 'pelvis'?"),
    ("unknown frame in a template", "frame: right_hand", "frame: rigth_hand", "rigth_hand", 1,
     "unknown frame 'rigth_hand'; did you mean 'right_hand'?"),
    ("unknown transition target", "{to: done,", "{to: dne,", "dne", 1,
     "to: unknown state 'dne'; did you mean 'done'?"),
    ("unknown task in converged", "task: right_hand, error", "task: right_hnd, error", "right_hnd", 1,
     "converged: no task 'right_hnd' in this state; did you mean 'right_hand'?"),
    ("wrong type: duration", "duration: 2.0", "duration: soon", "soon", 1,
     "ramp duration: expected a number, got the string 'soon'"),
    ("wrong type: kp", "kp: 400.0", "kp: high", "high", 1,
     "kp: expected a number or a list of numbers (one per coordinate), got the string 'high'"),
    ("negative gain", "kp: 400.0", "kp: -4", "-4", 1, "kp: must be >= 0, got -4"),
    ("unknown contact", "[left_foot, right_foot]", "[left_foot, right_fot]", "right_fot", 1,
     "unknown contact 'right_fot' for robot 'g1'; did you mean 'right_foot'?"),
    ("unknown state key", "    posture:", "    postur:", "postur", 1,
     "unknown key 'postur' in state 'stand'; did you mean 'posture'?"),
    ("unknown task key", "goal: {object: box}}", "goall: {object: box}}", "goall", 1,
     "unknown key 'goall' in task 'gaze' (gaze); did you mean 'goal'?"),
    ("unknown initial state", "initial_state: stand", "initial_state: stnd", "stnd", 1,
     "initial_state: unknown state 'stnd'; did you mean 'stand'?"),
    ("missing initial state", "initial_state: stand\n", "", "robot", 1,
     "missing required top-level key 'initial_state'"),
    ("unknown scene object", "{object: box, offset", "{object: bx, offset", "bx", 1,
     "unknown scene object 'bx'; did you mean 'box'?"),
    ("unknown template", "use: hand", "use: hnd", "hnd", 1, "unknown template 'hnd'; did you mean 'hand'?"),
    ("unknown parameter", "offset: $lift", "offset: $lfit", "$lfit", 1,
     "unknown parameter '$lfit'; did you mean '$lift'?"),
    ("base cycle", "  stand:\n    contacts", "  stand:\n    base: done\n    contacts",
     "stand\n    transitions: []", 1, "base cycle: stand -> done -> stand"),
    ("unknown base", "base: stand", "base: stnad", "stnad", 1, "unknown base state 'stnad'; did you mean 'stand'?"),
    ("unknown joint in a posture goal", "goal: home", "goal: {left_kne_joint: 0.3}", "left_kne_joint", 1,
     "goal: unknown joint 'left_kne_joint'; did you mean 'left_knee_joint'?"),
    ("partial residual posture", "posture: {goal: home,", "posture: {joints: [left_knee_joint], goal: home,",
     "[left_knee_joint]", 1, "the residual posture must cover all joints"),
    ("unknown condition", "{after: 0.5}", "{aftr: 0.5}", "aftr", 1, "unknown condition 'aftr'; did you mean 'after'?"),
    ("two keys in a condition", "{after: 0.5}", "{after: 0.5, event: go}", "{after: 0.5, event", 1,
     "a condition has exactly one key"),
    ("kp per coordinate, wrong count", "kp: 400.0", "kp: [1.0, 2.0]", "[1.0, 2.0]", 1,
     "kp: expected a number or 3 values (one per coordinate of this com task), got 2"),
    ("com axes rejected by the type's schema", "{name: com, type: com,", "{name: com, type: com, axes: xq,", "xq", 1,
     "axes: 'xq' does not match"),
    ("duplicate task name", "{name: pelvis,", "{name: com,", "com, type: orientation", 1,
     "duplicate task name 'com'"),
    ("scene object without size", "size: [0.1, 0.1, 0.1], ", "", "{name: box", 1,
     "missing required key 'size'"),
    ("unknown robot", "robot: g1", "robot: g2", "g2", 1, "unknown robot 'g2'; expected one of: g1"),
    ("transition to an abstract state", "  stand:\n    contacts", "  stand:\n    abstract: true\n    contacts",
     "stand, when: {infeasible", 1, "state 'stand' is abstract"),
    ("duplicate key", "initial_state: stand\n", "initial_state: stand\ninitial_state: done\n",
     "initial_state: done", 1, "duplicate key 'initial_state'"),
    ("tension with a contact not in the state", "    posture:",
     "    internal_forces: {tensions: {left_foot-right_hand: 1.0}}\n    posture:",
     "left_foot-right_hand", 1, "'right_hand' is not a contact of state 'stand'"),
    ("before without a base", "{name: pelvis,", "{before: com, name: pelvis,", "before", 1,
     "before: only in a state with a base"),
    # goals: constants (also ramp end points, sinusoid centres, $parameters) against the type's goal schema
    ("CoM goal of 2 numbers", "{name: com, type: com, kp: 400.0}",
     "{name: com, type: com, kp: 400.0, goal: [0.0, 0.68]}",
     "[0.0, 0.68]", 1, "error: task 'com': goal: expected a list of 3 values, got 2"),
    ("orientation goal with a word", "goal: [0.0, 0.0, 0.0]}", "goal: [0.0, zero, 0.0]}", "zero", 1,
     "task 'pelvis': goal[1]: expected a number"),
    ("orientation {rpy} of 2 numbers", "goal: [0.0, 0.0, 0.0]}", "goal: {rpy: [0.0, 0.0]}}", "[0.0, 0.0]}", 1,
     "task 'pelvis': goal.rpy: expected a list of 3 values, got 2"),
    ("posture goal keyword typo", "goal: home", "goal: hom", "hom", 1,
     "task 'posture': goal: expected 'home' or {joint name: angle (rad)}"),
    ("posture goal on a scene object", "goal: home", "goal: {object: box}", "{object: box}, kp", 1,
     "task 'posture': a posture goal cannot be an object reference; it is a constant, a ramp or a sinusoid"),
    ("ramp to a parameter of the wrong shape", "{name: com, type: com, kp: 400.0}",
     "{name: com, type: com, kp: 400.0, goal: {ramp: {to: $reach_kp, duration: 1.0}}}", "$reach_kp, duration", 1,
     "task 'com': goal: expected a list; $reach_kp is defined at line 5"),
    ("sinusoid centre of 2 numbers", "goal: {object: box}}",
     "goal: {sinusoid: {center: [1.0, 0.0], amplitude: 0.1, frequency: 0.5}}}", "[1.0, 0.0]", 1,
     "task 'gaze': goal: expected a list of 3 values, got 2"),
    ("sinusoid amplitude of 2 numbers", "goal: {object: box}}",
     "goal: {sinusoid: {amplitude: [0.1, 0.0], frequency: 0.5}}}", "[0.1, 0.0]", 1,
     "task 'gaze': sinusoid amplitude: 2 numbers for a goal of 3"),
    ("scene motion amplitude of 4 numbers", "position: [0.4, -0.2, 0.75]}",
     "position: [0.4, -0.2, 0.75], mobility: mocap, "
     "motion: {sinusoid: {amplitude: [0.1, 0.0, 0.0, 0.0], frequency: 0.5}}}",
     "[0.1, 0.0, 0.0, 0.0]", 1, "scene object 'box': motion: sinusoid amplitude: 4 numbers for a goal of 3"),
    ("reference offset of 2 numbers", "lift: [0.0, 0.0, 0.1]", "lift: [0.0, 0.1]", "$lift", 1,
     "task 'right_hand': offset: expected [x, y, z] (world axes), got 2 values; $lift is defined at line 6"),
    ("pose goal without a position", "{name: gaze, type: gaze, goal: {object: box}}",
     "{name: foot, type: pose, frame: right_foot, goal: {rpy: [0.0, 0.0, 0.0]}}", "{rpy:", 1,
     "task 'foot': goal: missing required key 'position'"),
    ("misspelt goal form", "goal: {object: box}}", "goal: {objct: box}}", "{objct", 1,
     "task 'gaze': goal: expected a list; did you mean 'object'?"),
    ("model rate not dividing the servo rate", "robot: g1\n", "robot: g1\nmodel_rate: 300\n", "300", 1,
     "model_rate: 300 Hz does not divide the 1000 Hz servo rate"),
    ("model rate above the servo rate", "robot: g1\n", "robot: g1\nmodel_rate: 2000\n", "2000", 1, "model_rate"),
    ("a repulsion task sharing a level with an ordinary task",
     "      - {name: pelvis, type: orientation, frame: pelvis, goal: [0.0, 0.0, 0.0]}",
     "      - level:\n"
     "          - {name: keep_off, type: obstacle, object: box, spheres: [{frame: right_hand, radius: 0.05}]}"
     "\n          - {name: pelvis, type: orientation, frame: pelvis, goal: [0.0, 0.0, 0.0]}",
     "{name: pelvis", 1,
     "task 'pelvis' (orientation) cannot share a level with 'keep_off' (obstacle): the level mixes one-sided"),
    ("two contacts on one body", "contacts: [left_foot, right_foot]",
     "contacts: [left_foot, right_foot, right_hand, right_hand_flat]", "right_hand_flat", 1,
     "contacts 'right_hand' and 'right_hand_flat' are on one rigid body (moved by 'right_wrist_yaw_joint')"),
    ("a force task sharing a level with a motion task",
     "      - {name: pelvis, type: orientation, frame: pelvis, goal: [0.0, 0.0, 0.0]}",
     "      - level:\n          - {name: pelvis, type: orientation, frame: pelvis, goal: [0.0, 0.0, 0.0]}"
     "\n          - {name: squeeze, type: dual_hand_tension, goal: 10.0}",
     "{name: squeeze", 1,
     "task 'squeeze' (dual_hand_tension) cannot share a level with 'pelvis' (orientation): the level mixes force-"),
]


@pytest.mark.parametrize("name, old, new, marker, occurrence, message", EDITS, ids=[e[0] for e in EDITS])
def test_broken_skill_reports_position_and_message(
    tmp_path: Path, name: str, old: str, new: str, marker: str, occurrence: int, message: str
) -> None:
    assert old in VALID, f"test table out of date: {old!r}"
    text = VALID.replace(old, new, 1)
    path = write(tmp_path, text)
    line, col = position_of(text, marker, occurrence)
    errors = errors_of(path)
    expected = f"{path}:{line}:{col}: "
    matching = [e for e in errors if e.startswith(expected) and message in e]
    assert matching, f"no error at {expected} containing {message!r}; got:\n" + "\n".join(errors)


RAW_CASES = [
    ("python tag", "robot: !!python/object/apply:os.system ['true']\nstates: {}\ninitial_state: a\n", 1, 8,
     "tag '!!python/object/apply:os.system' is not allowed"),
    ("python name tag", "robot: g1\nstates:\n  a: !!python/name:os.system\ninitial_state: a\n", 3, 6,
     "tag '!!python/name:os.system' is not allowed"),
    ("empty file", "", 1, 1, "empty file"),
    ("only comments", "# nothing here\n\n", 1, 1, "empty file"),
    ("top-level list", "- robot: g1\n", 1, 1, "a skill file is a mapping"),
    ("top-level scalar", "hello\n", 1, 1, "a skill file is a mapping"),
    ("two documents", "robot: g1\n---\nrobot: g1\n", 2, 1, "more than one YAML document"),
    ("syntax error", "robot: g1\nstates: [a, b\n", 2, 9, "the '[' opened here is not closed on its line"),
    ("tab indentation", "robot: g1\nstates:\n\ta: {}\n", 3, 1, "a tab character in the indentation"),
    ("control character", "robot: g1\x07\n", 1, 10, "not a readable YAML text file"),
]


@pytest.mark.parametrize("name, text, line, col, message", RAW_CASES, ids=[c[0] for c in RAW_CASES])
def test_unsafe_or_unreadable_yaml(tmp_path: Path, name: str, text: str, line: int, col: int, message: str) -> None:
    path = write(tmp_path, text)
    errors = errors_of(path)
    assert any(e.startswith(f"{path}:{line}:{col}: error: ") and message in e for e in errors), errors


SLIP_BASE = """\
name: x
robot: g1
states:
  a:
    contacts: [left_foot]
    tasks:
      - {name: com, type: com}
    timeout: 1.0
initial_state: a
"""

#: Slips of hand-written YAML: (name, edit of SLIP_BASE, line:col of the mistake, words, hint).
SLIPS = [
    ("indented less", ("    timeout: 1.0", "   timeout: 1.0"), "8:4", "indented by 3 spaces", "indent it by 4 or 2"),
    ("indented more", ("    timeout: 1.0", "     timeout: 1.0"), "8:6", "indented by 5 spaces", "indent it by 6 or 4"),
    ("missing colon", ("    timeout: 1.0", "    timeout 1.0"), "8:5", "`timeout 1.0` has no ':'",
     "write `timeout: 1.0`"),  # PyYAML says line 9
    ("missing colon before a block", ("    tasks:\n", "    tasks\n"), "6:5", "`tasks` has no ':'", "write `tasks:`"),
    ("tab", ("    timeout: 1.0", "\ttimeout: 1.0"), "8:1", "a tab character", "spaces only"),
    ("list not closed", ("[left_foot]", "[left_foot"), "5:15", "'[' opened here is not closed", "close it with ']'"),
    ("mapping not closed", ("{name: com, type: com}", "{name: com, type: com"), "7:9", "'{' opened here",
     "close it with '}'"),
    ("no space after a dash", ("      - {name", "      -{name"), "7:7", "needs a space after it",
     "write `- {name: com, type: com}`"),
    ("quote not closed", ("name: x", "name: 'x"), "1:7", "quote ' opened here is never closed", "end the text with '"),
]


@pytest.mark.parametrize("name, edit, position, words, hint", SLIPS, ids=[s[0] for s in SLIPS])
def test_yaml_slips_point_at_the_mistake_with_a_hint(tmp_path: Path, name: str, edit: tuple[str, str],
                                                     position: str, words: str, hint: str) -> None:
    """A syntax error names the line that holds the mistake (PyYAML often names the next one) and
    says how to mend it, in an author's words rather than the parser's."""
    path = write(tmp_path, SLIP_BASE.replace(*edit, 1))
    (problem,) = check_skill(path)[1]
    assert str(problem).startswith(f"{path}:{position}: error: "), str(problem)
    assert words in problem.message and hint in problem.hint, str(problem)
    assert "<block" not in str(problem) and "simple key" not in str(problem)


def test_python_tag_is_never_constructed(tmp_path: Path) -> None:
    marker = tmp_path / "pwned"
    text = f"robot: !!python/object/apply:os.system ['touch {marker}']\nstates: {{}}\ninitial_state: a\n"
    errors_of(write(tmp_path, text))
    assert not marker.exists()


def test_alias_bomb(tmp_path: Path) -> None:
    lines = ["a0: &a0 [x, x, x, x, x, x, x, x, x, x]"]
    for i in range(1, 9):
        refs = ", ".join([f"*a{i - 1}"] * 10)
        lines.append(f"a{i}: &a{i} [{refs}]")
    path = write(tmp_path, "\n".join(lines) + "\n")
    errors = errors_of(path)
    assert len(errors) == 1 and "alias bomb" in errors[0], errors
    assert errors[0].startswith(f"{path}:")


def test_many_aliases(tmp_path: Path) -> None:
    text = "a: &a 1\nb: [" + ", ".join(["*a"] * 500) + "]\n"
    errors = errors_of(write(tmp_path, text))
    assert any("too many aliases" in e for e in errors), errors


def test_deep_nesting_flow(tmp_path: Path) -> None:
    path = write(tmp_path, "robot: " + "[" * 10000 + "]" * 10000 + "\n")
    errors = errors_of(path)
    assert any(f"nesting deeper than {MAX_DEPTH} levels" in e for e in errors), errors


def test_deep_nesting_block(tmp_path: Path) -> None:
    text = "".join("  " * i + f"k{i}:\n" for i in range(MAX_DEPTH + 10))
    errors = errors_of(write(tmp_path, text))
    assert any("nesting deeper" in e for e in errors), errors


def test_binary_garbage(tmp_path: Path) -> None:
    data = b"robot: g1\n" + bytes(random.Random(1).randrange(128, 256) for _ in range(200))
    path = write(tmp_path, data)
    errors = errors_of(path)
    assert len(errors) == 1 and errors[0].startswith(f"{path}:2:1: error: not a UTF-8 text file"), errors


def test_huge_file(tmp_path: Path) -> None:
    path = write(tmp_path, "# padding\n" * (MAX_FILE_BYTES // 10 + 1))
    errors = errors_of(path)
    assert errors == [f"{path}:1:1: error: file is larger than {MAX_FILE_BYTES // 1024} KiB; "
                      "a skill file is a few hundred lines"]


def test_missing_file_and_directory(tmp_path: Path) -> None:
    assert "cannot read file" in errors_of(tmp_path / "nope.yaml")[0]
    assert "is a directory" in errors_of(tmp_path)[0]


def test_all_problems_are_collected(tmp_path: Path) -> None:
    text = (VALID.replace("type: com,", "type: comm,").replace("frame: pelvis", "frame: pelvs")
            .replace("{to: done,", "{to: dne,"))
    errors = errors_of(write(tmp_path, text))
    assert len(errors) >= 3
    assert (any("'comm'" in e for e in errors) and any("'pelvs'" in e for e in errors)
            and any("'dne'" in e for e in errors))


def test_unreachable_state_is_a_warning(tmp_path: Path) -> None:
    text = VALID.replace("initial_state: stand", "  orphan:\n    base: stand\ninitial_state: stand")
    path = write(tmp_path, text)
    skill, problems = check_skill(path)
    assert skill is not None, [str(p) for p in problems]
    line, col = position_of(text, "orphan")
    assert [str(p) for p in problems] == [
        f"{path}:{line}:{col}: warning: state 'orphan' is unreachable from initial_state 'stand'"
    ]
    assert skill.warnings == tuple(problems)


def test_terminal_states_inherit_no_transitions(tmp_path: Path) -> None:
    """Issue 8: a terminal state inherited its base's transitions and timeout (carry.yaml's
    `holding` and dodge.yaml's `done` had transitions to themselves); it has none now, while
    transitions it lists itself are kept."""
    holding = load_skill(REPO / "yaml_skills" / "carry.yaml").states["holding"]
    assert holding.transitions == () and holding.timeout is None and holding.on_timeout is None
    assert load_skill(REPO / "yaml_skills" / "dodge.yaml").states["done"].transitions == ()
    text = VALID.replace("  done:\n    base: stand\n    transitions: []\n",
                         "  done:\n    base: stand\n    timeout: 3.0\n"
                         "  final:\n    base: done\n")
    skill = load_skill(write(tmp_path, text.replace("terminal: [done]", "terminal: [final]")))
    assert skill.states["done"].transitions[0].to == "reach" and skill.states["done"].timeout == 3.0
    assert skill.states["final"].transitions == () and skill.states["final"].timeout is None


def test_an_inherited_transition_to_the_state_itself_is_warned_about(tmp_path: Path) -> None:
    """`reach` without transitions of its own inherits stand's `to: reach`: it would re-enter
    itself every time the condition holds. A warning (not an error) at that transition."""
    start = VALID.index("    transitions:\n      - {to: done")
    end = VALID.index("  done:")
    path = write(tmp_path, VALID[:start] + VALID[end:])
    skill, problems = check_skill(path)
    assert skill is not None
    loops = [p for p in problems if "a transition to itself" in p.message]
    assert len(loops) == 1 and loops[0].severity == "warning"
    assert str(loops[0]).startswith(f"{path}:17:9: warning: state 'reach' inherits from 'stand' a transition to itself")
    assert not any("a transition to itself" in p.message for p in check_skill(write(tmp_path, VALID, "ok.yaml"))[1])


def test_an_unused_template_that_is_not_a_mapping_is_an_error_not_an_exception(tmp_path: Path) -> None:
    """The check of unused templates looked the template up among the valid ones (KeyError)."""
    path = write(tmp_path, VALID.replace("templates:\n", "templates:\n  spare: 3\n"))
    errors = errors_of(path)
    assert any(":" in e and "template 'spare': expected a mapping, got the number 3" in e for e in errors), errors


@pytest.mark.parametrize(("written", "iterations"), [("3.0", 3), ("-0.0", 0)])
def test_an_integral_float_of_noslip_iterations_is_its_integer(tmp_path: Path, written: str, iterations: int) -> None:
    """The schema's integer admits 3.0 and -0.0; the plant's options take an int (it raised ValueError)."""
    skill = load_skill(write(tmp_path, VALID.replace("robot: g1\n",
                                                     f"robot: g1\nphysics: {{noslip_iterations: {written}}}\n")))
    assert skill.physics.noslip_iterations == iterations and isinstance(skill.physics.noslip_iterations, int)


def test_load_skill_raises_with_all_problems(tmp_path: Path) -> None:
    path = write(tmp_path, VALID.replace("type: com,", "type: comm,"))
    with pytest.raises(SkillError) as info:
        load_skill(path)
    assert "did you mean 'com'?" in str(info.value)
    assert info.value.problems and all(str(path) in str(p) for p in info.value.problems)


def test_random_corruptions_never_raise(tmp_path: Path) -> None:
    """Fuzz: deleting, duplicating and replacing characters of a valid skill gives problems, not exceptions."""
    rng = random.Random(1234)
    alphabet = list("abc:-[]{}&*!%@`'\"#|>\n \t$0.5,?")
    for i in range(300):
        chars = list(VALID)
        for _ in range(rng.randint(1, 6)):
            position = rng.randrange(len(chars))
            action = rng.random()
            if action < 0.4:
                del chars[position]
            elif action < 0.7:
                chars[position] = rng.choice(alphabet)
            else:
                chars.insert(position, chars[position] * rng.randint(1, 3))
        path = write(tmp_path, "".join(chars), f"fuzz{i}.yaml")
        skill, problems = check_skill(path)  # must not raise
        assert skill is not None or any(p.severity == "error" for p in problems)
        for problem in problems:
            assert str(problem).startswith(f"{path}:")


@pytest.mark.parametrize("path", sorted((REPO / "yaml_skills").glob("*.yaml")), ids=lambda p: p.name)
def test_shipped_skills_are_valid(path: Path) -> None:
    """No errors; no warnings either, but for reach_beyond.yaml's deliberate out-of-reach goal
    (seed Fig. 10: tests/test_reach.py checks that warning)."""
    skill, problems = check_skill(path)
    if path.name == "reach_beyond.yaml":
        problems = [p for p in problems if p.severity == "error"]
    assert skill is not None and not problems, "\n".join(str(p) for p in problems)
