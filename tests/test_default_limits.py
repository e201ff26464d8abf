"""``joint_limits:`` at the top of a skill: every state holds the joint limits (a ``joint_limits``
task at its top, over the joints that carry none of its contacts), a state's own task is used
instead, margins per joint; checked like a task; and on MuJoCo a joint driven past its stop is
held off it, the task that drives it reported blocked by that joint."""

from __future__ import annotations

import numpy as np
import pytest

from wbosc.behaviors.format.loader import SkillError, load_skill
from wbosc.behaviors.headless.run import HeadlessOptions, run_skill
from wbosc.behaviors.runtime.save_gains import TunedGains, render
from wbosc.primitives.tasks.joint_limits_task import JointLimitsTask

LEGS = ("hip", "knee", "ankle")

ELBOW_PAST_ITS_STOP = """\
name: elbow_past_its_stop
robot: g1
HEADERstates:
  stand:
    contacts: [left_foot, right_foot]
    tasks:
      - {name: com, type: com, kp: 400.0}
      - {name: pelvis, type: orientation, frame: pelvis, goal: [0, 0, 0], kp: 400.0}
      - {name: elbow, type: posture, joints: [right_elbow_joint], goal: {right_elbow_joint: 2.6}, kp: 30.0}
    posture: {goal: home, kp: 50.0}
    transitions:
      - {to: own, when: {after: 2.0}}
  own:                           # its own limits: the arm only, wider margins
    contacts: [left_foot, right_foot]
    tasks:
      - {name: arm_limits, type: joint_limits, joints: ["right_*"], margin: 0.1}
      - {name: com, type: com, kp: 400.0}
      - {name: pelvis, type: orientation, frame: pelvis, goal: [0, 0, 0], kp: 400.0}
    posture: {goal: home, kp: 50.0}
initial_state: stand
terminal: [own]
"""


def skill_text(header: str = "") -> str:
    return ELBOW_PAST_ITS_STOP.replace("HEADER", header)


def test_every_state_gets_the_limits_but_on_the_joints_carrying_its_contacts(tmp_path) -> None:
    skill = load_skill(tmp_path / "s.yaml", text=skill_text("joint_limits: true\n"))
    stand = skill.states["stand"]
    first = stand.levels[0]
    assert [spec.name for spec in first] == ["joint_limits"] and first[0].priority == 0
    joints = first[0].config["joints"]
    assert "right_elbow_joint" in joints and "waist_pitch_joint" in joints
    assert not [j for j in joints if any(part in j for part in LEGS)]  # both feet on the ground
    assert [spec.priority for level in stand.levels for spec in level] == [0, 1, 2, 3]
    assert stand.posture is not None and stand.posture.priority == 4
    own = skill.states["own"]
    assert [spec.name for level in own.levels for spec in level] == ["arm_limits", "com", "pelvis"]  # its own
    assert [spec.name for spec in load_skill(tmp_path / "s.yaml", text=skill_text()).states["stand"].levels[0]] \
        == ["com"]  # off without the key


def test_the_entry_takes_a_joint_limit_tasks_keys_with_margins_per_joint(tmp_path) -> None:
    header = 'joint_limits: {margin: 0.08, margins: {"waist_*": 0.1, waist_yaw_joint: 0.2}, ramp: 0.02}\n'
    skill = load_skill(tmp_path / "s.yaml", text=skill_text(header))
    spec = skill.states["stand"].levels[0][0]
    task = JointLimitsTask.from_config(spec.name, spec.full_config(), skill.loaded_robot.robot_model())
    margins = dict(zip(task.joints, task.margins))
    assert margins["right_elbow_joint"] == 0.08 and margins["waist_pitch_joint"] == 0.1
    assert margins["waist_yaw_joint"] == 0.2 and task.ramp == 0.02  # a later entry wins


@pytest.mark.parametrize(("header", "message"), [
    ('joint_limits: {margins: {"neck_*": 0.1}}\n', r"s\.yaml:3:\d+: .*margins: no guarded joint matches 'neck_\*'"),
    ("joint_limits: {name: mine}\n", r"s\.yaml:3:\d+: error: joint_limits: 'name' is implied"),
    ("joint_limits: {margin: -1}\n", r"s\.yaml:3:\d+: .*margin"),
    ("joint_limits: {hysterisis: 0.1}\n", r"s\.yaml:3:\d+: .*hysterisis.*did you mean 'hysteresis'"),
])
def test_a_bad_entry_is_reported_at_its_line(tmp_path, header: str, message: str) -> None:
    with pytest.raises(SkillError, match=message):
        load_skill(tmp_path / "s.yaml", text=skill_text(header))


def run(tmp_path, header: str) -> tuple[dict, float]:
    """The run's metrics and the right elbow's clearance from its upper stop at the least while in
    ``stand`` (rad, as sensed on the plant)."""
    tmp_path.mkdir()
    path = tmp_path / "skill.yaml"
    path.write_text(skill_text(header))
    options = HeadlessOptions(path, duration=2.5, out=tmp_path / "out", quiet=True, record=False, plots=False)
    clearances: list[float] = []

    def elbow(runner) -> None:
        if runner.current_state == "stand":
            robot, joint = runner.robot, runner.robot.joint_index("right_elbow_joint")
            clearances.append(float(robot.upper_limits[joint] - robot.joint_positions[joint]))
    return run_skill(load_skill(path), options, probe=elbow).metrics, min(clearances)


def test_a_joint_driven_past_its_stop_is_held_off_it_and_its_task_reported_blocked(tmp_path) -> None:
    """The elbow asked for 2.6 rad (its stop is at 2.09): without the limits it sits at the stop;
    with them it is locked about 0.05 rad before it and the posture task driving it is blocked by it."""
    free, free_clearance = run(tmp_path / "free", "")
    held, held_clearance = run(tmp_path / "held", "joint_limits: true\n")
    assert any(hit["joint"] == "right_elbow_joint" for hit in free["joint_limit_hits"])
    assert not held["joint_limit_hits"] and held["completed"] and not held["fell"]
    blocked = [episode for episode in held["blocked"] if episode["task"] == "elbow"]
    assert blocked and blocked[0]["joints"] == ["right_elbow_joint"]
    print(f"right elbow from its stop at the least: {free_clearance:.4f} rad free, {held_clearance:.4f} held")
    # measured -0.013 (the stop is soft) and 0.062 (locked just ahead of its 0.05 rad zone)
    assert free_clearance < 0.01 and 0.04 < held_clearance < 0.08
    assert "joint_limits" in held["tasks_in_state"]["stand"]  # reported as any other task


def test_saving_gains_skips_the_skill_wide_limits_and_keeps_the_others(tmp_path) -> None:
    """Save gains cannot write the skill-wide task into a state (it has no entry there): it says
    so and still writes the other tuned gains."""
    path = tmp_path / "s.yaml"
    path.write_text(skill_text("joint_limits: {kp: 300.0}\n"))
    tuned = {("stand", "joint_limits"): TunedGains(kp=np.array([250.0]), kd=np.array([30.0])),
             ("stand", "com"): TunedGains(kp=np.full(3, 350.0), kd=np.full(3, 2 * np.sqrt(350.0)))}
    text, changes = render(path, tuned)
    assert changes[0] == "stand/com: kp = 350.0 (line 8)"
    assert changes[-1].startswith("skipped stand/joint_limits: the skill-wide joint limits")
    assert "joint_limits: {kp: 300.0}" in text and "{name: com, type: com, kp: 350.0}" in text
