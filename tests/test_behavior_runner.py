"""BehaviorRunner on the real engine and MuJoCo: operator API, task continuity, transitions.

Skills are small real files written to a temporary folder; nothing is mocked. Each test runs at
most a couple of simulated seconds (one tick is ~1 ms of wall time).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from wbosc.behaviors.format.loader import load_skill
from wbosc.behaviors.runtime.runner import BehaviorRunner

HEADER = """\
name: @NAME@
robot: g1
states:
  stance:
    abstract: true
    contacts: [left_foot, right_foot]
    tasks:
      - {name: com, type: com, kp: 400.0}
      - {name: pelvis, type: orientation, frame: pelvis, goal: [0, 0, 0], kp: 400.0}
    posture: {goal: home, kp: 50.0}
"""

OPERATOR = HEADER + """\
  first:
    base: stance
    transitions:
      - {to: second, when: {after: 0.05}, confirm: true}
  second:
    base: stance
    transitions:
      - {to: third, when: {event: go}}
  third:
    base: stance
initial_state: first
terminal: [third]
"""


def make_runner(tmp_path: Path, text: str, name: str = "skill") -> BehaviorRunner:
    path = tmp_path / f"{name}.yaml"
    path.write_text(text.replace("@NAME@", name))
    return BehaviorRunner(load_skill(path))


def run_for(runner: BehaviorRunner, seconds: float, until=None) -> None:
    for _ in range(int(round(seconds / runner.dt))):
        runner.tick()
        assert not runner.plant.fallen(), f"fell at t={runner.time:.3f} in {runner.current_state}"
        if until is not None and until(runner):
            return


def causes(runner: BehaviorRunner) -> list[tuple[str | None, str, str]]:
    return [(r.from_state, r.to_state, r.cause) for r in runner.log]


@pytest.fixture
def operator_runner(tmp_path: Path) -> BehaviorRunner:
    return make_runner(tmp_path, OPERATOR, "operator")


# -- operator API -------------------------------------------------------------------------------
def test_step_by_step_waits_for_confirm(operator_runner: BehaviorRunner) -> None:
    runner = operator_runner
    runner.set_step_by_step(True)
    run_for(runner, 0.3)
    assert runner.current_state == "first"
    assert runner.pending == "second"
    assert runner.snapshot()["pending"] == "second"
    runner.confirm()
    assert runner.current_state == "second" and runner.pending is None
    assert causes(runner)[-1] == ("first", "second", "after 0.05 s (confirmed)")
    with pytest.raises(ValueError):
        runner.confirm()  # nothing waits any more


def test_without_step_by_step_confirm_transitions_fire(operator_runner: BehaviorRunner) -> None:
    run_for(operator_runner, 0.1)
    assert operator_runner.current_state == "second"
    assert operator_runner.pending is None


def test_leaving_step_by_step_takes_the_pending_transition(operator_runner: BehaviorRunner) -> None:
    operator_runner.set_step_by_step(True)
    run_for(operator_runner, 0.1)
    assert operator_runner.pending == "second"
    operator_runner.set_step_by_step(False)
    assert operator_runner.current_state == "second"


def test_force_transition_is_logged(operator_runner: BehaviorRunner) -> None:
    runner = operator_runner
    runner.force_transition("third")
    assert runner.current_state == "third" and runner.completed
    assert causes(runner)[-1] == ("first", "third", "forced by operator")
    with pytest.raises(ValueError, match="unknown state"):
        runner.force_transition("stance")  # abstract: never entered
    with pytest.raises(ValueError, match="unknown state"):
        runner.force_transition("nowhere")


def test_pause_freezes_time_and_robot(operator_runner: BehaviorRunner) -> None:
    runner = operator_runner
    run_for(runner, 0.02)
    runner.pause()
    time, q = runner.time, runner.plant.data.qpos.copy()
    for _ in range(50):
        assert runner.tick() is None
    assert runner.time == time and runner.time_in_state == pytest.approx(0.02, abs=1e-9)
    assert np.array_equal(runner.plant.data.qpos, q)
    assert runner.snapshot()["paused"] is True
    runner.resume()
    runner.tick()
    assert runner.time > time


def test_reset_returns_to_the_initial_state(operator_runner: BehaviorRunner) -> None:
    runner = operator_runner
    run_for(runner, 0.1)
    runner.post_event("go")
    runner.tick()
    assert runner.current_state == "third" and runner.completed
    runner.reset()
    assert runner.current_state == "first" and not runner.completed and runner.failed is None
    assert runner.time == 0.0 and runner.time_in_state == 0.0
    assert causes(runner) == [(None, "first", "start")]


def test_a_seed_perturbs_the_start_reproducibly(tmp_path: Path) -> None:
    """No seed: exactly at home. A seed: the joints that carry no contact (waist, arms) start
    within 0.05 rad of home, the legs at home; same seed, same run (also after reset);
    another seed, another start and another motion."""
    path = tmp_path / "seeded.yaml"
    path.write_text(OPERATOR.replace("@NAME@", "seeded"))
    skill = load_skill(path)
    nominal, first, again, other = (BehaviorRunner(skill, seed=s) for s in (None, 3, 3, 4))
    home = nominal.plant.home_configuration()
    assert np.array_equal(nominal.plant.state()[0], home)
    legs = [i for i, name in enumerate(nominal.robot.joint_names) if "hip" in name or "knee" in name or "ankle" in name]
    offsets = first.plant.state()[0][7:] - home[7:]
    assert len(legs) == 12 and np.all(offsets[legs] == 0.0)
    free = np.setdiff1d(np.arange(nominal.robot.n_actuated), legs)
    assert np.all(np.abs(offsets[free]) <= 0.05) and np.abs(offsets[free]).min() > 0.0
    assert np.array_equal(again.plant.state()[0], first.plant.state()[0])
    assert not np.allclose(other.plant.state()[0], first.plant.state()[0], atol=1e-3)
    for runner in (first, again, other):
        run_for(runner, 0.2)
    assert np.array_equal(again.plant.state()[0], first.plant.state()[0])
    assert np.abs(other.plant.state()[0] - first.plant.state()[0]).max() > 1e-3
    moved = first.plant.state()[0]
    first.reset()
    assert np.array_equal(first.plant.state()[0][7:], home[7:] + offsets)
    run_for(first, 0.2)
    assert np.array_equal(first.plant.state()[0], moved)


def test_post_event_fires_an_event_condition(operator_runner: BehaviorRunner) -> None:
    runner = operator_runner
    run_for(runner, 0.1)
    assert runner.current_state == "second"
    run_for(runner, 0.1)
    assert runner.current_state == "second"  # no event yet: waits
    runner.post_event("other")
    runner.tick()
    assert runner.current_state == "second"
    runner.post_event("go")
    runner.tick()
    assert runner.current_state == "third"
    assert causes(runner)[-1] == ("second", "third", "event 'go'")


@pytest.mark.parametrize("kp, kd", [(-1.0, None), (math.nan, None), (None, -5.0), (None, math.inf),
                                    ([400.0, -1.0, 400.0], None), ([1.0, 2.0], None)])
def test_set_gains_rejects_bad_values(operator_runner: BehaviorRunner, kp, kd) -> None:
    task = operator_runner.task("com")
    before = task.policy.kp.copy(), task.policy.kd.copy()
    with pytest.raises(ValueError):
        operator_runner.set_gains("com", kp=kp, kd=kd)
    assert np.array_equal(task.policy.kp, before[0]) and np.array_equal(task.policy.kd, before[1])


def test_set_gains_applies_and_is_remembered_for_the_state(operator_runner: BehaviorRunner) -> None:
    runner = operator_runner
    runner.set_gains("com", kp=300.0, kd=[30.0, 31.0, 32.0])
    assert np.allclose(runner.task("com").policy.kp, 300.0)
    assert np.allclose(runner.task("com").policy.kd, [30.0, 31.0, 32.0])
    snapshot = {t["name"]: t for t in runner.snapshot()["tasks"]}
    assert snapshot["com"]["gains"] == {"kp": [300.0] * 3, "kd": [30.0, 31.0, 32.0]}
    with pytest.raises(ValueError, match="no task"):
        runner.set_gains("nope", kp=1.0)
    runner.force_transition("second")
    assert np.allclose(runner.task("com").policy.kp, 400.0)  # the other state's own gains
    runner.force_transition("first")
    assert np.allclose(runner.task("com").policy.kp, 300.0)  # the override of this state


# -- tasks across transitions -------------------------------------------------------------------
CONTINUITY = HEADER + """\
  sway:
    base: stance
    tasks:
      - {name: com, goal: {sinusoid: {amplitude: [0.0, 0.01, 0.0], frequency: 1.0, fade_in: 0.3}}}
      - {name: right_hand, type: position, frame: right_hand, goal: {frame: right_hand, offset: [0.02, 0, 0]}}
    transitions:
      - {to: keep, when: {after: 0.4}}
  keep:
    base: stance                     # com, pelvis, posture: same type and config, no goal given
    tasks:
      - {name: right_hand, type: position, frame: right_hand}
    transitions:
      - {to: changed, when: {after: 0.1}}
  changed:
    base: stance
    tasks:
      - {name: com, axes: xy}        # configuration changed: a new task object
initial_state: sway
terminal: [changed]
"""


def test_kept_task_keeps_identity_goal_and_gets_no_stale_feedforward(tmp_path: Path) -> None:
    runner = make_runner(tmp_path, CONTINUITY, "continuity")
    while runner.time_in_state + 1.5 * runner.dt < 0.4:  # stop one tick before the transition
        runner.tick()
    assert runner.current_state == "sway"
    com, hand, pelvis = runner.task("com"), runner.task("right_hand"), runner.task("pelvis")
    assert np.linalg.norm(com.goal_velocity) > 1e-3  # the sinusoid is moving
    runner.tick()
    assert runner.current_state == "keep"
    assert runner.task("com") is com and runner.task("right_hand") is hand
    goal = com.goal.copy()
    hand_goal = hand.goal.copy()
    run_for(runner, 0.05)
    assert np.array_equal(com.goal, goal), "the CoM goal must stay where the sinusoid left it"
    assert np.array_equal(hand.goal, hand_goal)
    assert np.all(com.goal_velocity == 0.0) and np.all(com.goal_acceleration == 0.0), \
        "a kept task without a new goal holds still: no feedforward left over from the sinusoid"
    run_for(runner, 0.1, until=lambda r: r.current_state == "changed")
    assert runner.current_state == "changed"
    assert runner.task("com") is not com and runner.task("com").axes == "xy"
    assert runner.task("pelvis") is pelvis  # unchanged configuration: still the same task


# -- transitions on measurements ----------------------------------------------------------------
CONTACT = HEADER + """\
  shift:
    base: stance
    tasks:
      - {name: com, goal: {ramp: {to: {frame: left_foot, offset: [0.0, -0.015, 0.68]}, duration: 1.0}}}
    transitions:
      - {to: unloaded, when: {contact_force: {contact: right_foot, below: 80.0}}}
    timeout: 2.0
  unloaded:
    base: stance
initial_state: shift
terminal: [unloaded]
"""


def test_contact_force_transition(tmp_path: Path) -> None:
    runner = make_runner(tmp_path, CONTACT, "contact")
    run_for(runner, 0.05)  # the contacts settle
    forces = runner.measured_contact_forces()
    weight = runner.robot.total_mass * 9.81
    assert forces["left_foot"] + forces["right_foot"] == pytest.approx(weight, rel=0.005)  # measured 0.0016
    assert forces["right_foot"] > 120.0
    run_for(runner, 1.5, until=lambda r: r.current_state == "unloaded")
    assert causes(runner)[-1] == ("shift", "unloaded", "right_foot force < 80 N")
    forces = runner.measured_contact_forces()
    assert forces["right_foot"] < 85.0 and forces["left_foot"] > weight - 100.0
    assert runner.time < 1.2


INFEASIBLE = HEADER + """\
  conflict:
    base: stance
    tasks:
      - level:                       # two tasks of one level want the same hand coordinates:
          - {name: right_hand, type: position, frame: right_hand}    # the level's Jacobian
          - {name: hand_again, type: position, frame: right_hand}    # has rank 3 of 6
    transitions:
      - {to: relieved, when: {infeasible: {task: right_hand, condition: 1000.0, for: 0.05}}}
    timeout: 1.0
  relieved:
    base: stance
initial_state: conflict
terminal: [relieved]
"""


def test_infeasible_transition_on_a_rank_deficient_level(tmp_path: Path) -> None:
    runner = make_runner(tmp_path, INFEASIBLE, "infeasible")
    runner.tick()
    assert runner.condition_numbers["right_hand"] == math.inf
    snapshot = {t["name"]: t for t in runner.snapshot()["tasks"]}
    assert snapshot["right_hand"]["infeasible"] is True and snapshot["right_hand"]["condition_number"] is None
    run_for(runner, 0.2, until=lambda r: r.current_state == "relieved")
    assert runner.current_state == "relieved"
    record = runner.log[-1]
    assert record.cause == "right_hand infeasible (κ > 1000 for 0.05 s)"
    assert record.time == pytest.approx(0.05, abs=2 * runner.dt)


OUT_OF_REACH = HEADER + """\
  reach:
    base: stance
    tasks:
      - {name: right_hand, type: position, frame: right_hand, kp: 100.0, max_velocity: 0.3,
         goal: {ramp: {to: [0.6, -0.25, 0.9], duration: 3.0}}}      # ~0.5 m from the shoulder
    transitions:
      - {to: give_up, when: {infeasible: {task: right_hand, condition: 100.0, for: 0.2}}}
    timeout: 4.0
    on_timeout: give_up
  give_up:
    base: stance
initial_state: reach
terminal: [give_up]
"""


def test_out_of_reach_target_stalls_without_a_kappa_blow_up(tmp_path: Path) -> None:
    """Finding (documents the engine as it is): the floating base, legs and waist give the hand
    enough directions that κ of its level stays small (about 19 measured; asserted < 100) when the
    target is out of the arm's
    reach; the error just stalls. Out-of-reach targets are caught by `timeout`/`converged`, not
    by `infeasible`."""
    runner = make_runner(tmp_path, OUT_OF_REACH, "out_of_reach")
    kappa_max, errors = 1.0, []
    for _ in range(int(round(4.2 / runner.dt))):
        runner.tick()
        assert not runner.plant.fallen()
        if runner.current_state != "reach":
            break
        kappa_max = max(kappa_max, runner.condition_numbers["right_hand"])
        errors.append(runner.task("right_hand").error_norm)
    # the stretch ends at joint stops, and the timeout says which and when (issue 8)
    origin, target, cause = causes(runner)[-1]
    assert (origin, target) == ("reach", "give_up")
    assert cause.startswith("timeout after 4 s; joint limits hit in this state: waist_roll_joint (upper) at ")
    assert [(h.joint, h.side) for h in runner.limit_hits] == [
        ("waist_roll_joint", "upper"), ("waist_pitch_joint", "lower"), ("left_knee_joint", "lower")]
    assert all(h.state == "reach" and 2.0 < h.time < 4.0 for h in runner.limit_hits)
    assert kappa_max < 100.0
    assert min(errors[-500:]) > 0.005  # still 1-2 cm short after the ramp ended


TIMEOUTS = HEADER + """\
  wait:
    base: stance
    transitions:
      - {to: done, when: {event: never}}
    timeout: 0.1
    on_timeout: fallback
  fallback:
    base: stance
    timeout: 0.1                     # no on_timeout: the skill fails
  done:
    base: stance
initial_state: wait
terminal: [done]
"""


def test_timeouts_fall_back_then_fail(tmp_path: Path) -> None:
    runner = make_runner(tmp_path, TIMEOUTS, "timeouts")
    run_for(runner, 0.1 + runner.dt / 2)
    assert runner.current_state == "fallback"
    assert causes(runner)[-1] == ("wait", "fallback", "timeout after 0.1 s")
    assert runner.failed is None
    run_for(runner, 0.1 + runner.dt)
    assert runner.failed == "state 'fallback' timed out after 0.1 s"
    assert runner.current_state == "fallback" and not runner.completed


def test_snapshot_contacts_carry_the_sensed_force_normal_and_friction_margin(operator_runner: BehaviorRunner) -> None:
    run_for(operator_runner, 0.3)
    contacts = {c["name"]: c for c in operator_runner.snapshot()["contacts"]}
    assert set(contacts) == {"left_foot", "right_foot"}
    for contact in contacts.values():
        assert contact["sensed_force"][2] > 150.0  # each foot carries about half of the 327 N
        # standing: MuJoCo = Eq 6 (9e-6 N apart, telemetry rounds both to 1 mN)
        np.testing.assert_allclose(contact["sensed_force"], contact["force"], atol=2e-3)
        np.testing.assert_allclose(contact["normal"], [0.0, 0.0, 1.0], atol=1e-3)  # flat floor
        assert contact["friction"] == 0.8 and 0.75 < contact["friction_margin"] <= 0.8  # almost no shear


def test_an_operator_tension_is_applied_and_sensed_in_mujoco(operator_runner: BehaviorRunner) -> None:
    runner = operator_runner
    run_for(runner, 0.1)
    (before,) = runner.snapshot()["tensions"]
    assert before["pair"] == "left_foot-right_foot" and abs(before["sensed"]) < 1e-3
    runner.set_tension("right_foot-left_foot", 20.0)  # either order names the pair
    run_for(runner, 0.1)
    (after,) = runner.snapshot()["tensions"]
    assert after["reference"] == 20.0 and after["estimate"] == pytest.approx(20.0, abs=1e-6)
    assert after["sensed"] == pytest.approx(20.0, abs=0.01)  # the feet squeezed together in MuJoCo
    for bad, message in (("left_foot-left_hand", "not a pair of the state's contacts"),
                         ("left_foot", "not a pair"), ("left_foot-left_foot", "not a pair")):
        with pytest.raises(ValueError, match=message):
            runner.set_tension(bad, 1.0)
    with pytest.raises(ValueError, match="finite"):
        runner.set_tension("left_foot-right_foot", float("nan"))
    assert runner.tension_references() == {"right_foot-left_foot": 20.0}  # one reference for the pair
