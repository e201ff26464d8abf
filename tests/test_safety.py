"""Falls and faults, headless and live: detected, reported, the safe mode's torques, and reset.

Real MuJoCo physics throughout; the live part runs a real engine process over real zenoh. The
skill topples the robot on purpose (a CoM goal 40 cm in front of the feet, written in the skill
file, which is the author's and not range-checked) or strains two joints at their limits.
"""

from __future__ import annotations

import json
import subprocess

import numpy as np
import pytest
from live_helpers import attach_probe, free_port, new_session, start_engine, wbosc

from wbosc.behaviors.format.loader import load_skill
from wbosc.behaviors.headless.run import EXIT_SAFE_MODE
from wbosc.behaviors.live import protocol
from wbosc.behaviors.runtime.runner import BehaviorRunner
from wbosc.primitives.safe_mode import DAMPING

FALL_SKILL = """\
robot: g1
name: fall_demo
scene:
  - {name: marker, shape: sphere, size: [0.02], position: [1.5, 0.0, 1.0], mobility: mocap, teleop: true}
initial_state: stand
states:
  stand:
    contacts: [left_foot, right_foot]
    tasks:
      - {name: com, type: com, kp: 400}
      - {name: pelvis, type: orientation, frame: pelvis, kp: 400}
    posture: {kp: 50}
    transitions:
      - {to: topple, when: {after: 0.2}}
      - {to: strain, when: {event: strain}}
  waiting:
    base: stand
    transitions:
      - {to: topple, when: {event: topple}}
  topple:
    base: stand
    tasks:
      - {name: com, type: com, kp: 400, goal: [0.40, 0.0, 0.68]}
      - {name: pelvis, type: orientation, frame: pelvis, kp: 400}
    transitions: []
  strain:
    base: stand
    posture: {kp: 3000, goal: {right_elbow_joint: -3.0, left_elbow_joint: -3.0}}
    transitions: []
terminal: []
"""


def write_skill(folder, initial: str = "stand"):
    path = folder / "fall_demo.yaml"
    path.write_text(FALL_SKILL.replace("initial_state: stand", f"initial_state: {initial}"), encoding="utf-8")
    return path


def run_headless(skill, out, *options):
    result = subprocess.run([*wbosc("run"), str(skill), "--headless", "--out", str(out), "--duration", "5",
                             "--no-plots", "--quiet", *options], capture_output=True, text=True, timeout=300)
    return result, json.loads((out / "metrics.json").read_text())


def test_a_headless_fall_stops_the_run_in_safe_mode(tmp_path):
    result, metrics = run_headless(write_skill(tmp_path), tmp_path / "out")
    assert result.returncode == EXIT_SAFE_MODE, result.stderr
    assert metrics["fell"] is True and metrics["completed"] is False
    assert metrics["safety"]["reason"] == "fell" and metrics["safety"]["mode"] == "damping"
    assert 0.3 < metrics["safety"]["time"] < 2.0
    assert metrics["final_state"] == "topple" and metrics["sim_time_s"] == pytest.approx(metrics["safety"]["time"])
    assert (tmp_path / "out" / "log.csv").stat().st_size > 0


def test_sustained_saturation_stops_the_run(tmp_path):
    skill = write_skill(tmp_path, initial="strain")
    result, metrics = run_headless(skill, tmp_path / "out", "--saturation-time", "0.3")
    assert result.returncode == EXIT_SAFE_MODE, result.stderr
    assert metrics["safety"]["reason"] == "saturated" and metrics["fell"] is False
    assert "elbow" in metrics["safety"]["detail"] and metrics["safety"]["time"] == pytest.approx(0.3, abs=0.01)


def test_a_state_without_contacts_falls_into_safe_mode_without_raising(tmp_path):
    """A state with no contacts (the loader warns: nothing supports the robot) is in flight: the
    engine solves it with no contact rows and the robot falls, into safe mode. Sensing its
    (no) contact wrenches used to raise ValueError at the first tick."""
    path = tmp_path / "no_contacts.yaml"
    path.write_text(FALL_SKILL.replace("    contacts: [left_foot, right_foot]\n", "", 1))
    skill = load_skill(path)
    assert skill.states["stand"].contacts == () and any("no contacts" in str(w) for w in skill.warnings)
    runner = BehaviorRunner(skill)
    while not runner.in_safe_mode and runner.time < 2.0:
        runner.tick()
    assert runner.trip is not None and runner.trip.reason == "fell"


@pytest.fixture(scope="module")
def fallen(tmp_path_factory):
    """A runner ticked until it fell, then one second in safe mode."""
    runner = BehaviorRunner(load_skill(write_skill(tmp_path_factory.mktemp("fall"))))
    while not runner.in_safe_mode and runner.time < 3.0:
        runner.tick()
    trip = runner.trip
    torques = []
    for _ in range(1000):
        q, v = runner.plant.state()
        assert runner.tick() is None
        torques.append((runner.last_torques.copy(), v[6:].copy()))
    return runner, trip, torques


def test_safe_mode_damps_every_joint_and_runs_no_behavior(fallen):
    runner, trip, torques = fallen
    assert trip is not None and trip.reason == "fell" and runner.current_state == "topple"
    limits = runner.robot.effort_limits
    for sent, velocity in torques:  # τ = −c τmax q̇ (clipped), from the state the tick started with
        np.testing.assert_allclose(sent, np.clip(-DAMPING * limits * velocity, -limits, limits), atol=1e-9)
    assert max(np.abs(sent).max() for sent, _ in torques[500:]) < 0.1 * limits.max()
    snapshot = runner.snapshot()
    assert snapshot["safety"]["reason"] == "fell" and snapshot["torque_max"] < 0.1 * limits.max()
    assert snapshot["state"] == "topple" and len(runner.log) == 2  # no transition in safe mode


def test_reset_leaves_safe_mode_and_stands_again(fallen):
    runner, _, _ = fallen
    runner.reset()
    assert runner.trip is None and runner.snapshot()["safety"] is None
    for _ in range(100):
        assert runner.tick() is not None
    assert not runner.plant.fallen() and runner.current_state == "stand"


def test_a_non_finite_state_trips_the_safe_mode(tmp_path):
    runner = BehaviorRunner(load_skill(write_skill(tmp_path, initial="waiting")))
    for _ in range(20):
        runner.tick()
    runner.plant.data.qvel[7] = np.nan  # the simulation blew up (induced in the real MuJoCo state)
    runner.tick()
    assert runner.trip is not None and runner.trip.reason == "non-finite state"
    # MuJoCo resets a diverged simulation by itself; the run stays in safe mode until reset
    assert all(runner.tick() is None for _ in range(10))
    runner.reset()
    assert runner.tick() is not None and runner.trip is None


def test_a_live_fall_is_reported_damped_and_reset(tmp_path):
    skill = write_skill(tmp_path, initial="waiting")
    port, session = free_port(), new_session()
    engine = start_engine(skill, port, session)
    probe = attach_probe(engine, port, session)
    try:
        assert probe.answer(probe.link.send_command("event", name="topple"))["kind"] == "ack"
        tripped = probe.wait_telemetry(lambda m: m["safety"] is not None, timeout=20.0)
        assert tripped["safety"]["reason"] == "fell" and tripped["state"] == "topple"
        assert any(e["kind"] == "error" and "safe mode (damping)" in e["message"] for e in probe.events)
        # the engine used to push 139 N m into the floor; damped, the torques die out with the fall's
        # motion (impacts still kick up to ~30 N m in the first second, from whichever tick the event
        # arrived at: measured 1.9-11.2 N m over every tick of the second after that, 5 starts, but
        # 20 N m once on a loaded machine, the event landing at another tick: so 2 s after the trip)
        later = probe.wait_telemetry(lambda m: m["time"] > tripped["time"] + 2.0, timeout=20.0)
        assert later["torque_max"] < 15.0, later["torque_max"]
        assert later["safety"] == tripped["safety"] and engine.alive()
        refused = [probe.link.send_command("set_goal", task="com", value=[0.0, 0.0, 0.7]),
                   probe.link.send_command("set_tension", pair="left_foot-right_foot", value=5.0),
                   probe.link.send_teleop(protocol.teleop_for_key("marker", "I"))]
        for message_id in refused:  # acknowledged they would say "moved" while nothing moves
            answer = probe.answer(message_id)
            assert answer["kind"] == "rejected" and "refused: the run is in safe mode (damping)" in answer["message"]
        assert probe.wait_telemetry(lambda m: True)["objects"]["marker"]["pos"] == pytest.approx([1.5, 0.0, 1.0])
        assert probe.answer(probe.link.send_command("reset"))["kind"] == "ack"
        again = probe.wait_telemetry(lambda m: m["safety"] is None and m["time"] > 0.5, timeout=20.0)
        assert again["state"] == "waiting" and again["rtf"] >= 0.0
        assert all(c["normal_force"] > 50 for c in again["contacts"])  # standing on both feet again
    finally:
        probe.close()
        engine.stop()
