"""``expect:`` and ``sweep:`` in the skill format: parsed with their positions, checked against the
skill (states, tasks, contacts, internal forces, links, objects) with ``file:line:col`` problems and
hints, expanded into reproducible cases, and checked against a run's metrics.

Real files, the real G1 description and model, the real loader: no mocks.
"""

from __future__ import annotations

from pathlib import Path

import pytest
from standing_skills import standing_skill

from wbosc.behaviors.format.expectations import AT_LEAST, AT_MOST, ENTERED, EQUAL, NOT_ENTERED
from wbosc.behaviors.format.loader import SkillError, check_skill, load_skill
from wbosc.behaviors.format.schema import build_schema
from wbosc.behaviors.format.schema_validation import validate
from wbosc.behaviors.format.sweep_file import load_sweep_target
from wbosc.behaviors.headless.case import case_skill
from wbosc.behaviors.headless.expectations import evaluate, failure_summary
from wbosc.controller.problems import Problems
from wbosc.controller.yaml_source import read_yaml, to_python

REPO = Path(__file__).resolve().parents[1]

BASE = standing_skill("skill", after=0.5, header="""\
scene:
  - name: table
    shape: box
    size: [0.5, 0.9, 0.04]
    position: [0.45, 0.0, 0.68]
    mobility: mocap
    motion: {sinusoid: {amplitude: [0.0, 0.0, 0.02], frequency: 0.6}}
parameters:
  tight: 0.001
""")

EXPECT = """\
expect:
  final_state: done
  fell: false
  safe_mode: false
  completed: true
  states:
    done: {by: 0.6, tasks: {com: {err_max: 0.002}}, internal_forces: {tension:left_foot-right_foot: {err_rms: 0.5}}}
    stand: true
  tasks:
    com: {err_max: $tight, err_rms: 0.0005}
  contacts:
    left_foot: {lost_ticks: 0, slipping_ticks: 0}
  internal_forces:
    tension:left_foot-right_foot: {err_max: 1.0}
  saturated_ticks: 0
  joint_limit_hits: 0
  metrics:
    contacts.left_foot.normal_force_min: {min: 50, max: 400}
    internal_force_feasibility.infeasible_ticks: 0
"""


def _write(tmp_path: Path, text: str, name: str = "skill.yaml") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def _problems(tmp_path: Path, text: str) -> list[str]:
    skill, problems = check_skill(_write(tmp_path, text))
    return [str(p) for p in problems if p.severity == "error"]


def test_expectations_load_with_their_lines(tmp_path: Path) -> None:
    path = _write(tmp_path, BASE + EXPECT)
    skill = load_skill(path)
    found = {(e.key, e.relation): e for e in skill.expectations}
    offset = BASE.count("\n")
    line = lambda text: offset + EXPECT.splitlines().index(text) + 1
    assert found["final_state", EQUAL].bound == "done"
    assert found["final_state", EQUAL].location == f"{path}:{line('  final_state: done')}"
    assert found["safe_mode", EQUAL].figure == ("safety", "reason") and found["safe_mode", EQUAL].bound is None
    assert found["states.done.by", ENTERED].bound == 0.6
    assert found["states.stand", ENTERED].bound is None
    in_state = found["states.done.tasks.com.err_max", AT_MOST]
    assert in_state.figure == ("tasks_in_state", "done", "com", "err_max") and in_state.bound == 0.002
    force = found["states.done.internal_forces.tension:left_foot-right_foot.err_rms", AT_MOST]
    assert force.figure == ("internal_forces_in_state", "done", "tension:left_foot-right_foot", "err_rms")
    assert found["tasks.com.err_max", AT_MOST].bound == 0.001  # a $parameter
    assert found["tasks.com.err_max", AT_MOST].span.line == line("    com: {err_max: $tight, err_rms: 0.0005}")
    assert found["contacts.left_foot.lost_ticks", AT_MOST].bound == 0
    assert found["internal_forces.tension:left_foot-right_foot.err_max", AT_MOST].bound == 1.0
    assert found["joint_limit_hits", AT_MOST].bound == 0
    assert found["contacts.left_foot.normal_force_min", AT_LEAST].bound == 50
    assert found["contacts.left_foot.normal_force_min", AT_MOST].bound == 400
    assert found["internal_force_feasibility.infeasible_ticks", EQUAL].bound == 0
    assert len(skill.expectations) == 18


@pytest.mark.parametrize(("block", "line", "message", "hint"), [
    ("expect:\n  final_stat: done\n", 2, "unknown key 'final_stat' in expect", "did you mean 'final_state'"),
    ("expect:\n  final_state: dne\n", 2, "unknown state 'dne'", "did you mean 'done'"),
    ("expect:\n  tasks:\n    cmo: {err_max: 0.1}\n", 3, "'cmo' is not a task of the skill", "did you mean 'com'"),
    ("expect:\n  tasks:\n    com: {err_mx: 0.1}\n", 3, "unknown key 'err_mx'", "did you mean 'err_max'"),
    ("expect:\n  tasks:\n    com: {err_max: -1}\n", 3, "must be >= 0", ""),
    ("expect:\n  contacts:\n    left_hand: {lost_ticks: 0}\n", 3, "'left_hand' is not a contact of a state", ""),
    ("expect:\n  contacts:\n    left_foot: {lost_ticks: 1.5}\n", 3, "expected a whole number of ticks", ""),
    ("expect:\n  internal_forces:\n    tension:left_foot-left_hand: {err_max: 1}\n", 3,
     "is not an internal force of a state's contact set", "did you mean 'tension:left_foot-right_foot'"),
    ("expect:\n  states:\n    done: {by: 1, task: {}}\n", 3, "unknown key 'task'", "did you mean 'tasks'"),
    ("expect:\n  states:\n    done: {internal_forces: {tension:left_foot-right_fot: {err_max: 1}}}\n", 3,
     "is not an internal force of state 'done'", "did you mean 'tension:left_foot-right_foot'"),
    ("expect:\n  fell: 0\n", 2, "expected true or false", ""),
    ("expect:\n  metrics:\n    rtf: {min: 1}\n", 3, "timing figure", ""),
    ("expect:\n  metrics:\n    task.com.err_max: 0.1\n", 3, "not a figure of metrics.json", "did you mean 'tasks'"),
    ("expect:\n  metrics:\n    tasks.com.err_max: {maximum: 1}\n", 3, "unknown key 'maximum'", "did you mean 'max'"),
    ("expect: {}\n", 1, "state at least one expectation", ""),
])
def test_expectation_mistakes_point_at_the_line(tmp_path: Path, block: str, line: int, message: str,
                                                hint: str) -> None:
    problems = _problems(tmp_path, BASE + block)
    expected_line = BASE.count("\n") + line
    assert any(f":{expected_line}:" in p and message in p and hint in p for p in problems), problems


def test_evaluate_against_metrics(tmp_path: Path) -> None:
    skill = load_skill(_write(tmp_path, BASE + EXPECT))
    metrics = {
        "final_state": "done", "fell": False, "completed": True, "safety": None,
        "states": [{"name": "stand", "t_enter": 0.0, "t_exit": 0.5}, {"name": "done", "t_enter": 0.5, "t_exit": 1.0}],
        "tasks": {"com": {"err_max": 0.0004, "err_rms": 0.0007}},  # err_rms misses its bound of 0.0005
        "tasks_in_state": {"done": {"com": {"err_max": 0.0001}}},
        "contacts": {"left_foot": {"lost_ticks": 0, "slipping_ticks": 3, "normal_force_min": 120.0}},
        "internal_forces": {"tension:left_foot-right_foot": {"err_max": 0.2}},
        "saturated_ticks": 0, "joint_limit_hits": [{"joint": "x"}],  # one hit: over the bound of 0
        "internal_force_feasibility": {"infeasible_ticks": 0},
    }
    outcomes = evaluate(skill.expectations, metrics)
    failed = {o.expectation.key: o for o in outcomes if not o.passed}
    assert set(failed) == {"tasks.com.err_rms", "contacts.left_foot.slipping_ticks", "joint_limit_hits",
                           "states.done.internal_forces.tension:left_foot-right_foot.err_rms"}  # not measured
    assert failed["tasks.com.err_rms"].verdict() == "measured 0.0007, over by 0.0002 (40 %)"
    assert failed["joint_limit_hits"].measured == 1  # a list counts its entries
    summary = failure_summary(outcomes)
    assert summary.startswith("4 of 18 expectations failed: ") and "tasks.com.err_rms <= 0.0005" in summary
    assert f"({skill.expectations[0].span.file}:" in summary

    late = {**metrics, "states": [{"name": "stand", "t_enter": 0.0, "t_exit": 0.9},
                                  {"name": "done", "t_enter": 0.9, "t_exit": 1.0}], "safety": {"reason": "fell"}}
    outcomes = {o.expectation.key: o for o in evaluate(skill.expectations, late)}
    assert not outcomes["states.done.by"].passed
    assert outcomes["states.done.by"].verdict() == "entered at 0.900 s, 0.3 s late"
    assert not outcomes["safe_mode"].passed and outcomes["safe_mode"].measured == "fell"
    never = {**metrics, "states": [{"name": "stand", "t_enter": 0.0, "t_exit": 1.0}], "contacts": {}}
    outcomes = {o.expectation.key: o for o in evaluate(skill.expectations, never)}
    assert outcomes["states.done.by"].verdict() == "never entered"
    assert "not measured" in outcomes["contacts.left_foot.lost_ticks"].verdict()
    assert not outcomes["contacts.left_foot.lost_ticks"].passed


def test_a_state_never_entered(tmp_path: Path) -> None:
    skill = load_skill(_write(tmp_path, BASE + "expect:\n  states: {stand: false}\n"))
    (expectation,) = skill.expectations
    assert expectation.relation == NOT_ENTERED
    assert [o.passed for o in evaluate(skill.expectations, {"states": [{"name": "done", "t_enter": 0.0}]})] == [True]
    assert [o.passed for o in evaluate(skill.expectations, {"states": [{"name": "stand", "t_enter": 0.0}]})] == [False]


SWEEP = """\
sweep:
  grid:
    push.magnitude: {range: [20, 61, 20]}
    push.direction: [forward, [0, 1, 0]]
  random:
    count: 3
    seed: 7
    draw:
      mass_error: {uniform: [-0.1, 0.1]}
      seed: {integers: [0, 99]}
  set: {push.body: torso_link, push.start: 0.2, support.frequency: 0.8}
  duration: 2.0
  maps: [{x: push.magnitude, y: push.direction, figure: tasks.com.err_max}]
"""


def test_a_sweep_expands_reproducibly(tmp_path: Path) -> None:
    skill = load_skill(_write(tmp_path, BASE + SWEEP))
    sweep = skill.sweep
    assert sweep is not None and sweep.duration == 2.0 and sweep.parameters == [
        "push.magnitude", "push.direction", "mass_error", "seed"]
    cases = sweep.cases()
    assert len(cases) == 3 * 2 * 3
    assert [c["push.magnitude"] for c in cases[::6]] == [20.0, 40.0, 60.0]
    assert [c["push.direction"] for c in cases[:6]] == ["forward"] * 3 + [[0.0, 1.0, 0.0]] * 3
    draws = [(c["mass_error"], c["seed"]) for c in cases[:3]]
    assert [(c["mass_error"], c["seed"]) for c in cases[3:6]] == draws  # each grid point, the same draws
    assert all(-0.1 <= m < 0.1 and isinstance(s, int) and 0 <= s <= 99 for m, s in draws)
    assert len(set(draws)) == 3
    assert all(c["push.body"] == "torso_link" and c["support.frequency"] == 0.8 for c in cases)
    assert load_skill(_write(tmp_path, BASE + SWEEP, "again.yaml")).sweep.cases() == cases  # same file, same cases


@pytest.mark.parametrize(("block", "line", "message", "hint"), [
    ("sweep:\n  grid:\n    push.magnitdue: [1]\n", 3, "unknown parameter 'push.magnitdue'",
     "did you mean 'push.magnitude'"),
    ("sweep:\n  grid:\n    push.magnitude: [-5]\n", 3, "must be >= 0", ""),
    ("sweep:\n  grid:\n    push.direction: [sideways]\n", 3, "expected one of forward", ""),
    ("sweep:\n  set:\n    push.body: torso_lnk\n", 3, "'torso_lnk' is not a link of the robot",
     "did you mean 'torso_link'"),
    ("sweep:\n  set:\n    support.object: floor\n", 3, "is not a scene object with a motion", "table"),
    ("sweep:\n  grid:\n    seed: [1.5]\n", 3, "expected a whole number", ""),
    ("sweep:\n  grid: {seed: [1]}\n  set: {seed: 2}\n", 3, "'seed' is already given in grid", ""),
    ("sweep:\n  random: {count: 2, draw: {push.direction: {uniform: [0, 1]}}}\n", 2, "drawn with choice", ""),
    ("sweep:\n  random: {count: 2, draw: {friction: {normal: [0.8, 0.1]}}}\n", 2, "must be >= 0", "use uniform"),
    ("sweep:\n  grid: {seed: {range: [0, 10, 0]}}\n", 2, "the step must be non-zero", ""),
    ("sweep:\n  grid: {seed: {range: [0, 1000000]}}\n", 2, "more than 100000", ""),
    ("sweep:\n  grid: {seed: [1, 2]}\n  maps: [{x: seed, y: friction}]\n", 3,
     "expected a parameter the sweep varies", ""),
    ("sweep:\n  gird: {seed: [1]}\n", 2, "unknown key 'gird' in sweep", "did you mean 'grid'"),
])
def test_sweep_mistakes_point_at_the_line(tmp_path: Path, block: str, line: int, message: str, hint: str) -> None:
    problems = _problems(tmp_path, BASE + block)
    expected_line = BASE.count("\n") + line
    assert any(f":{expected_line}:" in p and message in p and hint in p for p in problems), problems


def test_a_sweep_file_names_its_skill_and_replaces_its_expectations(tmp_path: Path) -> None:
    _write(tmp_path, BASE + EXPECT, "skill.yaml")
    (tmp_path / "sweeps").mkdir()
    text = "skill: ../skill.yaml\ndescription: how hard a push\nsweep:\n  grid: {push.magnitude: [10, 20]}\n"
    sweep_path = _write(tmp_path, text + "expect: {fell: false}\n", "sweeps/push.yaml")
    skill, target = load_sweep_target(sweep_path)
    assert skill.name == "skill" and target.name == "push" and target.skill_path == str(tmp_path / "skill.yaml")
    assert [e.key for e in target.expectations] == ["fell"] and len(skill.expectations) == 18
    assert [c["push.magnitude"] for c in target.sweep.cases()] == [10.0, 20.0]

    broken = _write(tmp_path, "skill: ../skill.yaml\nsweep:\n  grid: {push.magnitude: [10]}\n"
                              "expect: {final_state: nowhere}\n", "sweeps/broken.yaml")
    with pytest.raises(SkillError) as error:
        load_sweep_target(broken)
    assert f"{broken}:4:" in str(error.value) and "unknown state 'nowhere'" in str(error.value)
    missing = _write(tmp_path, "skill: ../nope.yaml\nsweep: {grid: {seed: [1]}}\n", "sweeps/missing.yaml")
    with pytest.raises(SkillError, match="no such file"):
        load_sweep_target(missing)
    with pytest.raises(SkillError, match="has no sweep: block"):
        load_sweep_target(tmp_path / "skill.yaml")


def test_the_schema_describes_expect_and_sweep(tmp_path: Path) -> None:
    """Editors see the same keys: a file with expect: and sweep: validates against the JSON
    Schema, and a mistyped key does not."""
    schema = build_schema()
    path = _write(tmp_path, BASE + EXPECT + SWEEP)
    document = to_python(read_yaml(str(path), Problems()))
    assert validate(schema, document) == []
    document["expect"]["tasks"]["com"]["err_mx"] = 1.0
    assert any("err_mx" in message for _, message in validate(schema, document))


def test_a_case_changes_the_support_motion(tmp_path: Path) -> None:
    """``support.*`` parameters change the scene object's sinusoid: a number is the amplitude along
    its direction, a vector replaces it; the rest of the skill is the same."""
    skill = load_skill(_write(tmp_path, BASE))
    varied = case_skill(skill, {"support.amplitude": 0.03, "support.frequency": 0.8})
    (table,) = varied.scene
    assert table.motion.amplitude == pytest.approx((0.0, 0.0, 0.03)) and table.motion.frequency == 0.8
    assert table.motion.fade_in == skill.scene[0].motion.fade_in and varied.states == skill.states
    sideways = case_skill(skill, {"support.object": "table", "support.amplitude": [0.0, 0.01, 0.0]})
    assert sideways.scene[0].motion.amplitude == (0.0, 0.01, 0.0) and sideways.scene[0].motion.frequency == 0.6
    assert case_skill(skill, {"seed": 3}) is skill
