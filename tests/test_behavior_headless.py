"""Shipped skills as CI runs them, and `wbosc run SKILL --headless` as a user's CI does.

Every skill in ``yaml_skills/`` states what it must achieve (``expect:``) and is a test: pytest's
plugin runs them (``python -m pytest yaml_skills -n 2 --junitxml``, the real plugin in a real
pytest process, two skills at a time: CI has 2 cores), and every one must pass. What the
expectations do not say is checked here on the same runs' folders: metrics.json, log.csv,
transitions.csv and the PNG plots have their documented shape. The console script's own runs
check the rest: a run is deterministic per seed and a seed changes its start; a failing skill
exits 1, a skill whose expectation fails exits 5 naming it; a joint at its stop never breaks the
outputs.
"""

from __future__ import annotations

import csv
import json
import os
import subprocess
import sys
import xml.etree.ElementTree as ET
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest
from console import WBOSC

from wbosc.behaviors.format.loader import load_skill
from wbosc.behaviors.format.robot_names import robot_names
from wbosc.behaviors.recording.reader import Recording

REPO = Path(__file__).resolve().parents[1]
SKILLS = sorted((REPO / "yaml_skills").glob("*.yaml"))
TIMING_KEYS = {"tick_us", "rtf"}
TIMESTEP_S = 0.001  # the simulated plant's default step, which the shipped skills use
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"

FAILING_SKILL = """\
name: stuck
robot: g1
states:
  wait:
    contacts: [left_foot, right_foot]
    tasks:
      - {name: com, type: com, kp: 400.0}
      - {name: pelvis, type: orientation, frame: pelvis, goal: [0, 0, 0], kp: 400.0}
    posture: {goal: {right_elbow_joint: 2.6}, kp: 400.0}   # beyond the elbow's 2.0944 rad stop
    transitions:
      - {to: done, when: {event: never_sent}}
    timeout: 0.3                     # no on_timeout: the skill fails
  done:
    contacts: [left_foot, right_foot]
    posture: {goal: home}
initial_state: wait
terminal: [done]
"""


#: A robot whose home posture rests a wrist at its stop (as a gripper rests at its own): every
#: logged tick marks a joint at a limit.
AT_STOP_HOME = {"left_wrist_roll_joint": -1.972222054}  # the URDF's lower limit
STILL_SKILL = """\
name: still
robot: robots/at_stop.yaml
states:
  stand:
    contacts: [left_foot, right_foot]
    tasks:
      - {name: com, type: com, kp: 400.0}
    posture: {goal: home, kp: 50.0}
    transitions:
      - {to: done, when: {after: 0.3}}
  done:
    contacts: [left_foot, right_foot]
    tasks:
      - {name: com, type: com, kp: 400.0}
    posture: {goal: home, kp: 50.0}
initial_state: stand
terminal: [done]
"""


#: The still skill with an expectation no run meets, on a known line.
MISSED = STILL_SKILL.replace("name: still", "name: missed") + """\
expect:
  fell: false
  tasks:
    com: {err_max: 1.0e-12}
"""
MISSED_LINE = MISSED.splitlines().index("    com: {err_max: 1.0e-12}") + 1


def _robot_at_stop(folder: Path) -> None:
    """``folder/robots/at_stop.yaml``: the G1 with :data:`AT_STOP_HOME` in its home posture."""
    text = (REPO / "controller" / "robots" / "g1.yaml").read_text()
    home = "".join(f"  {joint}: {angle}\n" for joint, angle in AT_STOP_HOME.items())
    (folder / "robots").mkdir()
    (folder / "robots" / "at_stop.yaml").write_text(text.replace("\nhome:\n", f"\nhome:\n{home}", 1))


@dataclass
class Run:
    skill: Path
    out: Path
    returncode: int
    stdout: str
    stderr: str

    @property
    def metrics(self) -> dict:
        return json.loads((self.out / "metrics.json").read_text())


def _run(skill: Path, out: Path, *extra: str) -> Run:
    result = subprocess.run(
        [*WBOSC, "run", str(skill), "--headless", "--out", str(out), "--quiet", *extra],
        capture_output=True, text=True, timeout=300, cwd=REPO, env=ENV,
    )
    return Run(skill, out, result.returncode, result.stdout, result.stderr)


ENV = {**os.environ, "PYTHONWARNINGS": "ignore", "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1"}


@dataclass
class Shipped:
    """pytest's run of ``yaml_skills/``: its output, the JUnit test cases by name, the run folders."""

    output: str
    returncode: int
    cases: dict[str, ET.Element]
    folders: Path

    def metrics(self, skill: str) -> dict:
        return json.loads((self.folder(skill) / "metrics.json").read_text())

    def folder(self, skill: str) -> Path:
        return self.folders / skill / "nominal"


@pytest.fixture(scope="module")
def shipped(tmp_path_factory: pytest.TempPathFactory) -> Shipped:
    """Every shipped skill run by the pytest plugin, two at a time, with a JUnit report."""
    pytest.importorskip("xdist")
    root = tmp_path_factory.mktemp("shipped")
    junit = root / "junit.xml"
    result = subprocess.run(
        [sys.executable, "-m", "pytest", str(REPO / "yaml_skills"), "-n", "2", f"--junitxml={junit}",
         f"--wbosc-out={root / 'runs'}", "-p", "no:cacheprovider", "-q"],
        capture_output=True, text=True, timeout=1200, cwd=REPO, env=ENV,
    )
    cases = {case.get("name"): case for case in ET.parse(junit).getroot().iter("testcase")} if junit.exists() else {}
    return Shipped(result.stdout + result.stderr, result.returncode, cases, root / "runs" / "yaml_skills")


@pytest.fixture(scope="module")
def runs(tmp_path_factory: pytest.TempPathFactory, shipped: Shipped) -> dict[str, Run]:
    """The console script's runs: the shortest skill from a seeded start (twice; ``shipped`` ran
    it from home), a failing skill, a skill missing its expectation, a robot resting at a stop
    (after ``shipped``: never four runs on two cores)."""
    root = tmp_path_factory.mktemp("headless")
    failing = root / "stuck.yaml"
    failing.write_text(FAILING_SKILL)
    look_around = REPO / "yaml_skills" / "look_around.yaml"
    jobs: dict[str, tuple] = {}
    for copy in ("look_around#2", "look_around#3"):  # the same seed twice
        jobs[copy] = (look_around, root / copy.replace("#", "-"), "--seed", "5", "--no-plots")
    jobs["stuck"] = (failing, root / "stuck", "--no-plots")
    jobs["stuck-plots"] = (failing, root / "stuck-plots")
    _robot_at_stop(root)
    (root / "still.yaml").write_text(STILL_SKILL)
    jobs["at_stop"] = (root / "still.yaml", root / "at_stop")
    (root / "missed.yaml").write_text(MISSED)
    jobs["missed"] = (root / "missed.yaml", root / "missed", "--no-plots")
    with ThreadPoolExecutor(max_workers=2) as pool:
        futures = {name: pool.submit(_run, *job) for name, job in jobs.items()}
        return {name: future.result() for name, future in futures.items()}


def test_every_shipped_skill_states_its_expectations() -> None:
    """No shipped skill without its own success criteria: at least completion at a terminal state,
    no fall, no safe mode, and bounds on its tasks."""
    for path in SKILLS:
        skill = load_skill(path)
        keys = {e.key for e in skill.expectations}
        assert {"completed", "fell", "safe_mode", "final_state", "saturated_ticks", "joint_limit_hits"} <= keys, path
        assert next(e.bound for e in skill.expectations if e.key == "final_state") in skill.terminal, path
        assert any(key.startswith("tasks.") for key in keys), path


@pytest.mark.parametrize("skill", [s.stem for s in SKILLS])
def test_skill_meets_its_expectations_under_pytest(shipped: Shipped, skill: str) -> None:
    name = load_skill(REPO / "yaml_skills" / f"{skill}.yaml").name
    assert name in shipped.cases, f"pytest did not collect {skill}:\n{shipped.output[-3000:]}"
    case = shipped.cases[name]
    problems = [element.text or element.get("message") for element in (*case.iter("failure"), *case.iter("error"))]
    assert not problems, "\n".join(str(p) for p in problems)
    metrics = shipped.metrics(skill)
    assert metrics["expectations"] and all(outcome["passed"] for outcome in metrics["expectations"])


def test_pytest_on_the_shipped_skills_passes(shipped: Shipped) -> None:
    assert set(shipped.cases) == {load_skill(path).name for path in SKILLS}  # sweep files are not collected
    assert shipped.returncode == 0, shipped.output[-3000:]
    assert f"{len(SKILLS)} passed" in shipped.output


@pytest.mark.parametrize("skill", [s.stem for s in SKILLS])
def test_metrics_shape(shipped: Shipped, skill: str) -> None:
    metrics = shipped.metrics(skill)
    for key in ("skill", "sim_time_s", "fell", "completed", "final_state", "states", "tasks", "tick_us", "rtf",
                "tasks_in_state", "internal_forces_in_state", "expectations"):
        assert key in metrics, key
    assert metrics["skill"] == skill
    states = metrics["states"]
    assert states and states[-1]["name"] == metrics["final_state"]
    for interval in states:
        assert set(interval) >= {"name", "t_enter", "t_exit"}
        assert 0.0 <= interval["t_enter"] <= interval["t_exit"] <= metrics["sim_time_s"] + 1e-9
    for earlier, later in zip(states, states[1:]):
        assert earlier["t_exit"] == pytest.approx(later["t_enter"])
    assert metrics["tasks"]
    assert set(metrics["tasks_in_state"]) == {interval["name"] for interval in states}
    for state, tasks in metrics["tasks_in_state"].items():  # a task's statistics in a state are within its run's
        for name, stats in tasks.items():
            assert stats["err_max"] <= metrics["tasks"][name]["err_max"] + 1e-12, (state, name)
    for outcome in metrics["expectations"]:
        assert set(outcome) >= {"expectation", "measured", "passed", "location"}
        assert outcome["location"].startswith(str(REPO / "yaml_skills" / f"{skill}.yaml") + ":")
    for name, stats in metrics["tasks"].items():
        assert set(stats) >= {"err_final", "err_max", "err_rms", "cond_max"}, name
        assert 0.0 <= stats["err_final"] <= stats["err_max"] + 1e-12
        assert stats["err_rms"] <= stats["err_max"] + 1e-12
        assert stats["cond_max"] is None or stats["cond_max"] >= 1.0
    assert set(metrics["tick_us"]) >= {"median", "p99"}
    assert 0 < metrics["tick_us"]["median"] <= metrics["tick_us"]["p99"]
    # rtf = simulated / wall seconds, and the control time of a tick is part of its wall time
    # (with the physics step and the recording), whatever the machine's load
    wall_per_tick_us = 1e6 * TIMESTEP_S / metrics["rtf"]
    assert metrics["tick_us"]["median"] < wall_per_tick_us, (metrics["tick_us"], metrics["rtf"])


@pytest.mark.parametrize("skill", [s.stem for s in SKILLS])
def test_log_and_plots(shipped: Shipped, skill: str) -> None:
    out = shipped.folder(skill)
    metrics = shipped.metrics(skill)
    with open(out / "log.csv", newline="") as handle:
        reader = csv.DictReader(handle)
        columns = reader.fieldnames or []
        rows = list(reader)
    assert columns[:2] == ["time", "state"]
    for column in ("com_x", "com_y", "com_z", "fn:left_foot", "cop_x:left_foot", "cop_y:left_foot"):
        assert column in columns, column
    for task in metrics["tasks"]:
        assert f"err:{task}" in columns and f"kappa:{task}" in columns, task
    joints = robot_names(load_skill(REPO / "yaml_skills" / f"{skill}.yaml").robot).joints
    assert [c[len("tau:"):] for c in columns if c.startswith("tau:")] == list(joints)  # one per joint
    assert {row["state"] for row in rows} <= {s["name"] for s in metrics["states"]}
    table = np.genfromtxt(out / "log.csv", delimiter=",", names=True, dtype=None, encoding="utf-8",
                          deletechars="")  # behaviors/headless/README.md's recipe
    assert list(table.dtype.names) == columns and len(table) == len(rows)
    assert table["com_z"].dtype == float and np.all(np.isfinite(table["com_z"]))
    times = [float(row["time"]) for row in rows]
    assert times == sorted(times) and times[-1] <= metrics["sim_time_s"] + 1e-9

    table = np.genfromtxt(out / "log.csv", delimiter=",", names=True, dtype=None, encoding="utf-8")
    assert len(table) == len(rows)
    assert np.all(np.isfinite(table["com_z"])) and np.all(table["com_z"] > 0.4)

    with open(out / "transitions.csv", newline="") as handle:
        transitions = list(csv.reader(handle))
    assert transitions[0] == ["time", "from", "to", "cause"]
    assert [t[2] for t in transitions[1:]] == [s["name"] for s in metrics["states"]]

    for name in ("errors.png", "com.png", "contacts.png", "torques.png"):
        data = (out / name).read_bytes()
        assert data[:8] == PNG_MAGIC and len(data) > 1000, name

    with Recording.open(out) as recording:  # the run, recorded for wbosc replay, ends where the metrics do
        assert recording.complete and [t["to"] for t in recording.transitions] == [t[2] for t in transitions[1:]]
        assert recording.end_time == pytest.approx(metrics["sim_time_s"], abs=5e-3)


def test_same_seed_same_run_and_the_seed_changes_the_start(shipped: Shipped, runs: dict[str, Run]) -> None:
    first, second = (runs[name].metrics for name in ("look_around#2", "look_around#3"))
    nominal = shipped.metrics("look_around")  # the same skill from home
    assert nominal["seed"] is None and first["seed"] == second["seed"] == 5
    strip = lambda m: {k: v for k, v in m.items() if k not in TIMING_KEYS}
    assert strip(first) == strip(second)
    log = (runs["look_around#2"].out / "log.csv").read_text()
    assert log == (runs["look_around#3"].out / "log.csv").read_text()
    from_home = (shipped.folder("look_around") / "log.csv").read_text()
    assert log.partition("\n")[0] == from_home.partition("\n")[0]  # the same columns,
    assert log != from_home  # other values: a perturbed start, still completed
    assert first["completed"] is True and first["fell"] is False
    assert strip(first)["tasks"] != strip(nominal)["tasks"]


def test_a_missed_expectation_exits_5_naming_it(runs: dict[str, Run]) -> None:
    run = runs["missed"]
    assert "Traceback" not in run.stderr, run.stderr
    assert run.returncode == 5, run.stderr
    metrics = run.metrics
    assert metrics["completed"] is True  # it did everything else
    (missed,) = [o for o in metrics["expectations"] if not o["passed"]]
    assert missed["location"] == f"{run.skill}:{MISSED_LINE}" and missed["bound"] == 1e-12
    assert missed["measured"] > 1e-12 and missed["verdict"].startswith(f"measured {missed['measured']:.4g}, over by")
    # the summary line says which and by how much, even with --quiet
    assert "1 of 2 expectations failed: tasks.com.err_max <= 1e-12 measured" in run.stderr
    assert f"({run.skill}:{MISSED_LINE})" in run.stderr


def test_failing_skill_exits_nonzero(runs: dict[str, Run]) -> None:
    run = runs["stuck"]
    assert "Traceback" not in run.stderr, run.stderr
    assert run.returncode == 1
    metrics = run.metrics
    assert metrics["completed"] is False and metrics["fell"] is False
    assert "timed out after 0.3 s" in metrics["failure"]
    assert metrics["final_state"] == "wait"
    # the elbow driven into its stop: which joint and when, in the metrics, log.csv and the failure
    (hit,) = metrics["joint_limit_hits"]
    assert (hit["joint"], hit["side"], hit["state"]) == ("right_elbow_joint", "upper", "wait")
    assert 0.05 < hit["time"] < 0.3
    assert f"joint limits hit in this state: right_elbow_joint (upper) at {hit['time']:.3f} s" in metrics["failure"]
    with open(run.out / "log.csv", newline="") as handle:
        marks = [(float(row["time"]), row["at_limit"]) for row in csv.DictReader(handle)]
    assert {mark for _, mark in marks} == {"", "right_elbow_joint:upper"}
    assert min(t for t, mark in marks if mark) == pytest.approx(hit["time"], abs=0.006)  # every 5th tick logged
    assert metrics["sim_time_s"] == pytest.approx(0.3, abs=0.01)
    assert not (run.out / "errors.png").exists()  # --no-plots


@pytest.mark.parametrize("name", ["stuck-plots", "at_stop"])
def test_a_joint_at_its_stop_never_breaks_the_outputs(runs: dict[str, Run], name: str) -> None:
    """log.csv's text columns (``state``, ``at_limit``) stay text for every reader: a run whose
    joints touch their stops (driven there, or resting there at home) writes every plot and ends
    with its own exit code, never an internal error (3)."""
    run = runs[name]
    assert "Traceback" not in run.stderr and "internal error" not in run.stderr, run.stderr
    assert run.returncode == (1 if name == "stuck-plots" else 0), run.stderr
    with open(run.out / "log.csv", newline="") as handle:
        marks = {row["at_limit"] for row in csv.DictReader(handle)}
    assert marks - {""}, "the run was meant to touch a stop"
    if name == "at_stop":
        assert marks == {"left_wrist_roll_joint:lower"}  # on every logged tick, from the first
    for png in ("errors.png", "goals.png", "com.png", "contacts.png", "torques.png"):
        data = (run.out / png).read_bytes()
        assert data[:8] == PNG_MAGIC and len(data) > 1000, png
