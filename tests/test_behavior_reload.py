"""Hot reload while a runner runs: real files, real engine (SkillWatcher.poll between ticks)."""

from __future__ import annotations

import os
import re
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from wbosc.behaviors.format.loader import load_skill
from wbosc.behaviors.runtime.hot_reload import SkillWatcher
from wbosc.behaviors.runtime.runner import BehaviorRunner

SKILL = """\
name: reloadable
robot: g1
states:
  stance:
    abstract: true
    contacts: [left_foot, right_foot]
    tasks:
      - {name: com, type: com, kp: 400.0}
      - {name: pelvis, type: orientation, frame: pelvis, goal: [0, 0, 0], kp: 400.0}
    posture: {goal: home, kp: 50.0}
  shift:
    base: stance
    tasks:
      - {name: com, goal: {ramp: {to: [0.03, 0.03, 0.67], duration: 1.0}}}
    transitions:
      - {to: done, when: {converged: {task: com, error: 0.002}}}
  done:
    base: stance
initial_state: shift
terminal: [done]
"""


def write(path: Path, text: str) -> None:
    """Write and make sure the watcher sees a new stamp even within the mtime resolution."""
    before = path.stat().st_mtime_ns if path.exists() else 0
    path.write_text(text)
    stamp = max(path.stat().st_mtime_ns, before + 1_000_000)
    os.utime(path, ns=(stamp, stamp))


@pytest.fixture
def setup(tmp_path: Path) -> tuple[Path, BehaviorRunner, SkillWatcher]:
    path = tmp_path / "reloadable.yaml"
    write(path, SKILL)
    runner = BehaviorRunner(load_skill(path))
    return path, runner, SkillWatcher(path, interval=0.0)


def tick(runner: BehaviorRunner, seconds: float) -> None:
    for _ in range(int(round(seconds / runner.dt))):
        runner.tick()
        assert not runner.plant.fallen()


def test_nothing_changed_polls_none(setup) -> None:
    path, runner, watcher = setup
    tick(runner, 0.01)
    assert watcher.poll(runner) is None


def test_valid_edit_is_live_and_keeps_the_goal_continuous(setup) -> None:
    path, runner, watcher = setup
    tick(runner, 0.5)  # half way along the ramp
    com = runner.task("com")
    goal_before = com.goal.copy()
    step = np.linalg.norm(com.goal_velocity) * runner.dt
    elapsed = runner.time_in_state
    write(path, SKILL.replace("{name: com, type: com, kp: 400.0}", "{name: com, type: com, kp: 300.0}"))
    result = watcher.poll(runner)
    assert result is not None and result.ok, result
    assert result.problems == [] and "continuing in 'shift'" in result.message
    assert runner.current_state == "shift"
    assert runner.time_in_state == pytest.approx(elapsed)
    live = runner.task("com")
    assert np.allclose(live.policy.kp, 300.0)
    assert np.allclose(live.policy.kd, 2 * np.sqrt(300.0))
    assert runner.skill.states["shift"].task("com").kp == 300.0
    # the ramp goes on where it was: no jump of the goal at the reload
    runner.tick()
    assert np.linalg.norm(live.goal - goal_before) <= 2 * step + 1e-9
    tick(runner, 1.0)
    assert runner.current_state == "done"
    assert np.allclose(runner.robot.com(), [0.03, 0.03, 0.67], atol=3e-3)


def test_broken_edit_is_rejected_and_the_old_skill_runs_on(setup) -> None:
    path, runner, watcher = setup
    tick(runner, 0.2)
    skill, state, com = runner.skill, runner.current_state, runner.task("com")
    kp = com.policy.kp.copy()
    broken = SKILL.replace("kp: 400.0}\n      - {name: pelvis", "kp: -4.0}\n      - {name: pelvis").replace(
        "to: done,", "to: dnoe,")
    write(path, broken)
    result = watcher.poll(runner)
    assert result is not None and not result.ok
    assert "still running the previous version" in result.message
    assert len(result.problems) == 2
    for line in result.problems:
        assert re.match(rf"^{re.escape(str(path))}:\d+:\d+: error: ", line), line
    assert any(re.match(rf"^{re.escape(str(path))}:8:\d+: error: .*kp", line) for line in result.problems)
    assert any("unknown state 'dnoe'" in line for line in result.problems)
    assert runner.skill is skill and runner.current_state == state and runner.task("com") is com
    assert np.array_equal(com.policy.kp, kp)
    time = runner.time
    tick(runner, 0.1)
    assert runner.time > time and runner.current_state == state
    # a YAML syntax error is rejected the same way
    write(path, SKILL.replace("states:\n", "states: [\n"))
    result = watcher.poll(runner)
    assert result is not None and not result.ok and result.problems
    assert re.match(rf"^{re.escape(str(path))}:\d+:\d+: error: ", result.problems[0])
    # fixing the file again is accepted
    write(path, SKILL)
    result = watcher.poll(runner)
    assert result is not None and result.ok
    assert runner.skill is not skill


def test_an_edit_adding_a_goal_the_robot_cannot_pursue_is_refused_as_on_the_wire(setup) -> None:
    """A CoM goal 0.4 m ahead, refused on the wire, toppled the robot when written into the skill
    file and hot-reloaded: the edit is refused with the warning ``wbosc validate`` gives, at its
    position, and the robot stays up on the running version."""
    path, runner, watcher = setup
    tick(runner, 0.2)
    skill = runner.skill
    write(path, SKILL.replace("to: [0.03, 0.03, 0.67]", "to: [0.4, 0.0, 0.67]"))
    result = watcher.poll(runner)
    assert result is not None and not result.ok, result
    assert "1 goal(s) the robot cannot pursue" in result.message
    assert "still running the previous version" in result.message
    [line] = result.problems
    assert re.match(rf"^{re.escape(str(path))}:14:\d+: warning: state 'shift': CoM goal of 'com' ", line), line
    assert "outside the support polygon" in line
    assert runner.skill is skill
    tick(runner, 1.0)  # asserts the robot stays up
    # the same goal within the support polygon is applied
    write(path, SKILL.replace("to: [0.03, 0.03, 0.67]", "to: [0.02, 0.03, 0.67]"))
    result = watcher.poll(runner)
    assert result is not None and result.ok, result


def test_robot_or_scene_change_needs_a_restart(setup) -> None:
    path, runner, watcher = setup
    write(path, SKILL.replace("states:\n", "scene:\n"
                                          "  - {name: ball, shape: sphere, size: [0.05], position: [1, 0, 0.05]}\n"
                                          "states:\n"))
    result = watcher.poll(runner)
    assert result is not None and not result.ok and "restart" in result.message
    assert runner.skill.scene == ()


def test_an_edit_renaming_the_current_state_enters_the_initial_state(setup) -> None:
    """The state the runner is in may be gone from the edit: the edit's initial state is entered
    (from the contacts the robot has, not from the state the skill no longer has) and runs on."""
    path, runner, watcher = setup
    tick(runner, 0.3)
    write(path, SKILL.replace("shift", "lean"))
    result = watcher.poll(runner)
    assert result is not None and result.ok, result
    assert "continuing in 'lean'" in result.message
    assert runner.current_state == "lean" and runner.log[-1].cause == "skill reloaded"
    tick(runner, 1.5)
    assert runner.current_state == "done"
    assert np.allclose(runner.robot.com(), [0.03, 0.03, 0.67], atol=3e-3)


def test_a_swap_that_raises_leaves_the_running_version_and_is_reported(setup) -> None:
    """Should a validated skill fail while it is swapped in (here a task type no loader would
    accept, standing in for a bug), the watcher reports it and the previous version runs on."""
    path, runner, watcher = setup
    tick(runner, 0.2)
    skill, state, tasks, log = runner.skill, runner.current_state, runner.tasks(), list(runner.log)
    shift = skill.states["shift"]
    first, *rest = shift.levels
    bogus = replace(shift, levels=((replace(first[0], type="no_such_type"), *first[1:]), *rest))
    result = watcher.apply(runner, replace(skill, states={**skill.states, "shift": bogus}))
    assert not result.ok
    assert "reload failed" in result.message and "still running the previous version" in result.message
    assert runner.skill is skill and runner.current_state == state
    assert all(now is before for now, before in zip(runner.tasks(), tasks, strict=True))
    assert runner.log == log
    tick(runner, 1.3)
    assert runner.current_state == "done"


def test_a_swap_that_raises_leaves_the_tasks_it_kept_as_they_were(setup) -> None:
    """The new version takes over copies of the tasks it keeps and changes them (gains, a fresh
    command) before it is done: should it raise after that (here an invalid gain on a later task,
    standing in for a bug), the running tasks are as they were, gains included, and the previous
    version runs on."""
    path, runner, watcher = setup
    tick(runner, 0.2)
    com, pelvis = runner.task("com"), runner.task("pelvis")
    gains = (com.policy.kp.copy(), com.policy.kd.copy(), pelvis.policy.kp.copy())
    goal = com.goal.copy()
    skill = runner.skill
    shift = skill.states["shift"]
    (com_spec,), (pelvis_spec,), *rest = shift.levels  # one task per level, in order
    edited = replace(shift, levels=((replace(com_spec, kp=100.0, kd=20.0),), (replace(pelvis_spec, kp=float("nan")),),
                                    *rest))
    result = watcher.apply(runner, replace(skill, states={**skill.states, "shift": edited}))
    assert not result.ok and "kp must be finite" in result.message, result
    assert runner.task("com") is com
    assert np.array_equal(com.policy.kp, gains[0]) and np.array_equal(com.policy.kd, gains[1])
    assert np.array_equal(pelvis.policy.kp, gains[2]) and np.array_equal(com.goal, goal)
    tick(runner, 1.3)
    assert runner.current_state == "done"



SHIPPED = sorted(path.name for path in (Path(__file__).resolve().parents[1] / "yaml_skills").glob("*.yaml"))


@pytest.mark.parametrize("skill", SHIPPED)
def test_every_shipped_skill_reloads_unchanged_mid_run(skill: str) -> None:
    """Saving a shipped skill unchanged while it runs is applied in the state it is in, whatever
    task types that state has. (Constraints, joint limits and obstacles, have no goal to go on with:
    a reload used to raise TypeError setting theirs, in five of the shipped skills, and that ended
    a live engine's servo loop.)"""
    path = Path(__file__).resolve().parents[1] / "yaml_skills" / skill
    runner = BehaviorRunner(load_skill(path), seed=0)
    for _ in range(100):
        runner.tick()
    state, time = runner.current_state, runner.time_in_state
    result = SkillWatcher(path).apply(runner, load_skill(path))
    assert result.ok and f"continuing in '{state}'" in result.message, result
    assert runner.current_state == state and runner.time_in_state == pytest.approx(time)
    for _ in range(20):
        runner.tick()
    assert runner.trip is None
