"""The live engine process over real zenoh sessions: telemetry, gains, goals, FSM operations,
validation of every input, saving gains, and surviving the death of its clients."""

from __future__ import annotations

import re
import sys

import pytest
from live_helpers import Process, attach_probe, free_port, new_session, start_engine, task, wait_until, write_demo_skill

from wbosc.behaviors.live.zenoh_session import endpoint

TELEMETRY_WINDOW_S = 3.0


@pytest.fixture(scope="module")
def engine(tmp_path_factory):
    skill = write_demo_skill(tmp_path_factory.mktemp("engine"))
    port, session = free_port(), new_session()
    process = start_engine(skill, port, session)
    probe = attach_probe(process, port, session)
    yield process, probe, skill, port, session
    probe.close()
    process.stop()


def test_telemetry_is_streamed_in_real_time(engine):
    """Counted over a 3 s window and checked against the messages' own clocks, not against how
    fast a loaded 2-core machine happens to run: every message arrives in order, the stream keeps
    its rate, simulated time never runs ahead of wall time (the loop is paced) and the reported
    real-time factor is what the messages' clocks say."""
    _, probe, _, _, _ = engine
    probe.wait_telemetry(lambda m: True)
    count = len(probe.telemetry)
    wait_until(lambda: False, TELEMETRY_WINDOW_S)
    window = probe.telemetry[count:]
    last = window[-1]
    # telemetry is published at 50 Hz of wall time whenever a tick ends: at least 30 Hz of it
    # reaches the client (measured 50-51 Hz; 39.7 Hz once at a load average of 12 on 2 cores)
    assert len(window) >= 30 * TELEMETRY_WINDOW_S, len(window)
    assert all(b["seq"] > a["seq"] and b["time"] > a["time"] and b["wall"] > a["wall"]
               for a, b in zip(window, window[1:]))
    simulated, wall = last["time"] - window[0]["time"], last["wall"] - window[0]["wall"]
    assert simulated <= 1.02 * wall + 0.01  # paced to real time, never ahead
    recent = [m for m in window if m["wall"] >= last["wall"] - 1.0]  # the engine's rtf window
    measured_rtf = (last["time"] - recent[0]["time"]) / (last["wall"] - recent[0]["wall"])
    assert last["rtf"] == pytest.approx(measured_rtf, rel=0.01)  # measured within 1e-3 (3 decimals sent)
    assert [t["name"] for t in sorted(last["tasks"], key=lambda t: t["priority"])] == [
        "com", "pelvis", "right_hand", "posture"]
    assert {c["name"] for c in last["contacts"]} == {"left_foot", "right_foot"}
    assert all(c["normal_force"] > 50 and len(c["force"]) == 3 for c in last["contacts"])
    assert len(last["bodies"]["pos"]) == len(last["bodies"]["quat"]) > 25
    assert set(last["goals"]) >= {"com", "right_hand"}


def test_gains_are_applied_and_bad_values_never_reach_the_controller(engine):
    _, probe, _, _, _ = engine
    answer = probe.answer(probe.link.send_command("set_gains", task="com", kp=432.0))
    assert answer["kind"] == "ack"
    assert (task(probe.wait_telemetry(lambda m: task(m, "com")["gains"]["kp"][0] == 432.0), "com")["gains"]["kd"][0]
            == pytest.approx(40.0))
    rejected = probe.latest["rejected"]
    bad = [
        b'{"v":1,"id":"nan1","op":"set_gains","task":"com","kp":NaN}',
        b'{"v":1,"id":"neg1","op":"set_gains","task":"com","kp":-5}',
        b'{"v":1,"id":"big1","op":"set_gains","task":"com","kp":1e12}',
        b'{"v":1,"id":"unk1","op":"set_gains","task":"nope","kp":10}',
        b'{"v":1,"id":"dim1","op":"set_gains","task":"com","kp":[1,2]}',
        b'{"v":1,"id":"goal1","op":"set_goal","task":"right_hand","value":[0,0]}',
        b'{"v":1,"id":"state1","op":"force_transition","to":"nowhere"}',
        b'\xff\xfe',
    ]
    for payload in bad:
        probe.link.send_raw("cmd", payload)
    probe.link.send_raw("teleop", b'{"v":1,"id":"tele1","target":"target","delta":[0,0,Infinity],"yaw":0}')
    probe.link.send_raw("teleop", b'{"v":1,"id":"tele2","target":"nope","delta":[0,0,0.01],"yaw":0}')
    for message_id in ("nan1", "neg1", "big1", "unk1", "dim1", "goal1", "state1", "tele1", "tele2"):
        assert probe.answer(message_id)["kind"] == "rejected"
    after = probe.wait_telemetry(lambda m: m["rejected"] >= rejected + len(bad) + 2)
    assert after["rejected"] == rejected + len(bad) + 2
    assert task(after, "com")["gains"]["kp"] == [432.0] * 3
    assert after["fault"] is None and after["state"] == "stand"


def test_goal_and_state_machine_operations(engine):
    _, probe, _, _, _ = engine
    hand = probe.latest["goals"]["right_hand"]
    goal = [hand[0] + 0.05, hand[1], hand[2]]
    assert probe.answer(probe.link.send_command("set_goal", task="right_hand", value=goal))["kind"] == "ack"
    probe.wait_telemetry(lambda m: m["goals"]["right_hand"] == pytest.approx(goal, abs=1e-4))

    probe.answer(probe.link.send_command("step_by_step", on=True))
    probe.answer(probe.link.send_command("event", name="go"))
    pending = probe.wait_telemetry(lambda m: m["pending"] == "reach")
    assert pending["state"] == "stand" and pending["step_by_step"]
    probe.answer(probe.link.send_command("confirm"))
    probe.wait_telemetry(lambda m: m["state"] == "reach" and m["pending"] is None)
    probe.answer(probe.link.send_command("force_transition", to="stand"))
    probe.wait_telemetry(lambda m: m["state"] == "stand")
    probe.answer(probe.link.send_command("step_by_step", on=False))

    probe.answer(probe.link.send_command("pause"))
    paused = probe.wait_telemetry(lambda m: m["paused"])
    frozen = probe.wait_telemetry(lambda m: m["seq"] > paused["seq"] + 5)
    assert frozen["time"] == paused["time"]
    probe.answer(probe.link.send_command("resume"))
    probe.wait_telemetry(lambda m: not m["paused"] and m["time"] > paused["time"])


def test_a_point_goal_beyond_the_reach_is_refused_before_it_reaches_the_servo_thread(engine):
    """The goal of the issue on new users' skills (validate warned; the robot fell 0.7 s into the
    reach): refused by the inbox's parser with the distance it misses by (its reach model's IK,
    ~15 ms, off the servo thread); the hand's goal stays; a goal within reach is taken."""
    _, probe, _, _, _ = engine
    hand = probe.latest["goals"]["right_hand"]
    answer = probe.answer(probe.link.send_command("set_goal", task="right_hand", value=[0.90, 0.16, 0.10]), 15.0)
    assert answer["kind"] == "rejected"
    assert re.search(r"rejected cmd: state 'stand': goal of 'right_hand' \[0\.9, 0\.16, 0\.1\] is out of reach of "
                     r"'right_hand' by 0\.[2-4]\d m: the nearest it gets is ", answer["message"]), answer["message"]
    seq = probe.latest["seq"]
    later = probe.wait_telemetry(lambda m: m["seq"] > seq + 5)
    assert later["goals"]["right_hand"] == pytest.approx(hand, abs=1e-3) and later["goal_check_failures"] == 0
    near = [hand[0] + 0.02, hand[1], hand[2]]
    assert probe.answer(probe.link.send_command("set_goal", task="right_hand", value=near))["kind"] == "ack"


def test_save_gains_writes_the_skill_file(engine):
    _, probe, skill, _, _ = engine
    probe.answer(probe.link.send_command("set_gains", task="pelvis", kp=350.0))
    answer = probe.answer(probe.link.send_command("save_gains"), timeout=20.0)  # written by the file helper process
    assert answer["kind"] == "ack" and "saved gains" in answer["message"], answer
    text = skill.read_text()
    assert "        kp: 432   # CoM stiffness" in text and "        kp: 350" in text


def test_internal_force_gains_are_applied_live_range_checked_and_saved(engine):
    _, probe, skill, _, _ = engine
    answer = probe.answer(probe.link.send_command("set_internal_force_gains", kp=0.25, ki=12.0))
    assert answer["kind"] == "ack" and answer["message"] == "internal-force gains: kp 0.25, ki 12, limit 20", answer
    probe.wait_telemetry(lambda m: m["internal_forces"]["gains"] == {"kp": 0.25, "ki": 12.0, "limit": 20.0})
    probe.link.send_raw("cmd", b'{"v":1,"id":"ifg1","op":"set_internal_force_gains","ki":5000}')
    refused = probe.answer("ifg1")
    assert refused["kind"] == "rejected" and "'ki' = 5000 is out of range [0, 1000]" in refused["message"]
    seq = probe.latest["seq"]
    after = probe.wait_telemetry(lambda m: m["seq"] > seq + 2)
    assert after["internal_forces"]["gains"]["ki"] == 12.0 and after["fault"] is None
    state = after["state"]
    answer = probe.answer(probe.link.send_command("save_gains"), timeout=20.0)
    assert answer["kind"] == "ack" and f"{state}/internal_forces: kp = 0.25" in answer["message"], answer
    assert "    internal_forces: {kp: 0.25, ki: 12.0}   # the feedback" in skill.read_text()


def test_engine_survives_killed_clients(engine):
    process, probe, _, port, session = engine
    client = Process([sys.executable, "-c", (
        "import time; from gui.engine_link import EngineLink; "
        f"l = EngineLink(['{endpoint(0)}'], ['{endpoint(port)}'], '{session}'); print('attached', flush=True); "
        "time.sleep(60)")])
    client.wait_line("attached", 30.0)
    with_client = probe.wait_telemetry(lambda m: m["clients"] >= 2)
    client.kill()
    after = probe.wait_telemetry(lambda m: m["clients"] == with_client["clients"] - 1)
    later = probe.wait_telemetry(lambda m: m["time"] > after["time"] + 0.2)
    assert process.alive() and later["seq"] > after["seq"]
