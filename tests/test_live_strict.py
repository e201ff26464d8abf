"""Strict messages, bounded memory and safe-mode refusals against a real engine over real zenoh:
an ambiguous message (a key twice) is refused, a replayed id is refused, a bad field is refused
with our own text naming the field and its range, a flood of unique event names stays bounded,
and in safe mode goal and teleop commands are refused with the reason."""

from __future__ import annotations

import sys
import time

import numpy as np
import pytest
from live_helpers import Process, attach_probe, free_port, new_session, start_engine, wait_until, write_demo_skill

from wbosc.behaviors.live import protocol
from wbosc.behaviors.live.inbox import Inbox, Incoming, RecentIds, Verdict
from wbosc.behaviors.live.service import LiveService
from wbosc.behaviors.live.zenoh_session import endpoint
from wbosc.behaviors.runtime.commands import COMMANDS
from wbosc.behaviors.runtime.runner import MAX_PENDING_EVENTS
from wbosc.behaviors.tools.live_soak import rss_mb

FLOOD_SECONDS = 8.0


@pytest.fixture(scope="module")
def engine(tmp_path_factory):
    skill = write_demo_skill(tmp_path_factory.mktemp("strict"))
    port, session = free_port(), new_session()
    process = start_engine(skill, port, session)
    probe = attach_probe(process, port, session)
    yield process, probe, port, session
    probe.close()
    process.stop()


def test_a_key_given_twice_is_refused_not_read_last_wins(engine):
    _, probe, _, _ = engine
    probe.link.send_raw("cmd", b'{"v":1,"id":"dup-op","op":"ping","op":"pause"}')
    probe.link.send_raw("cmd", b'{"v":1,"id":"dup-nested","op":"set_goal","task":"com","value":[0,0,0.7],'
                               b'"x":{"a":1,"a":2}}')
    for message_id, key in (("dup-op", "'op'"), ("dup-nested", "'a'")):
        answer = probe.answer(message_id)
        assert answer["kind"] == "rejected" and f"duplicate key {key}" in answer["message"], answer
    later = probe.wait_telemetry(lambda m: m["time"] > 0.3)
    assert not later["paused"]


def test_a_replayed_command_id_is_refused(engine):
    _, probe, _, _ = engine
    payload = protocol.encode({"id": "once", "op": "event", "name": "replayed"})
    for _ in range(3):
        probe.link.send_raw("cmd", payload)
    assert wait_until(lambda: sum(e.get("id") == "once" for e in probe.events) == 3, 10.0), probe.events[-5:]
    answers = [e for e in probe.events if e.get("id") == "once"]  # rejections may overtake the ack
    assert sorted(a["kind"] for a in answers) == ["ack", "rejected", "rejected"], answers
    assert all("a replay" in a["message"] for a in answers if a["kind"] == "rejected")
    teleop = protocol.encode({"id": "step-once", "target": "target", "delta": [0.0, 0.0, 0.0]})
    probe.link.send_raw("teleop", teleop)
    probe.link.send_raw("teleop", teleop)
    assert wait_until(lambda: sum(e.get("id") == "step-once" for e in probe.events) == 2, 10.0)
    assert sorted(e["kind"] for e in probe.events if e.get("id") == "step-once") == ["ack", "rejected"]


@pytest.mark.parametrize(("fields", "expected"), [
    ({"op": "set_gains", "task": "com", "kp": [100.0, 100.0]}, "kp must be one number or 3"),
    ({"op": "set_gains", "task": "com", "kd": [1.0] * 7}, "kd must be one number or 3"),
    ({"op": "set_gains", "task": "com", "kp": -1.0}, "'kp' = -1 is out of range [0, 100000]"),
    ({"op": "set_goal", "task": "com", "value": [0.0, 0.0, 0.7, 0.0]}, "takes 3 values, got 4"),
    ({"op": "set_goal", "task": "com", "value": [0.0, 1e3, 0.7]}, "'value' = 1000 is out of range [-100, 100]"),
    ({"op": "set_tension", "pair": "left_foot-right_foot", "value": 1e4}, "'value' = 10000 is out of range"),
    ({"op": "set_internal_force_gains", "kp": 50.0}, "'kp' = 50 is out of range [0, 10]"),
    ({"op": "set_goal", "task": "pelvis", "value": [100.0, 0.0, 0.0]}, "roll = 100 rad is outside [-0.3, 0.3]"),
    # it toppled the robot
    ({"op": "set_goal", "task": "com", "value": [0.12, 0.0, 0.68]}, "inside the support polygon"),
])
def test_a_bad_field_is_refused_in_our_own_words(engine, fields, expected):
    _, probe, _, _ = engine
    answer = probe.answer(_send(probe, fields))
    assert answer["kind"] == "rejected" and expected in answer["message"], answer
    assert "broadcast" not in answer["message"] and "shape" not in answer["message"]


def _send(probe, fields) -> str:
    message_id = protocol.new_id()
    probe.link.send_raw("cmd", protocol.encode({"id": message_id, **fields}))
    return message_id


def test_remembered_ids_are_bounded_in_number_and_time():
    recent = RecentIds(window=10.0, capacity=100)
    for i in range(1000):
        recent.add(f"id{i}", now=0.0)
    assert len(recent) == 100 and recent.seen("id999", 0.0) and not recent.seen("id0", 0.0)
    assert not recent.seen("id999", 10.5) and len(recent) == 0


def test_a_check_that_raises_lets_the_message_through_and_is_counted():
    """The inbox's check (the reach precheck) is ours: if it fails, the message is judged by the
    servo thread as ever, and the failure counted (telemetry ``goal_check_failures``)."""
    refused: list[str] = []

    def broken(incoming: Incoming) -> Verdict | None:
        raise RuntimeError("a model that fails")

    inbox = Inbox(lambda channel, message_id, reason: refused.append(reason), check=broken)
    inbox.parse_one("cmd", b'{"v":1,"id":"a","op":"set_goal","task":"right_hand","value":[0.3,-0.2,0.9]}')
    assert [incoming.message.id for incoming in inbox.take()] == ["a"] and inbox.check_failures == 1 and not refused
    picky = Inbox(lambda channel, message_id, reason: refused.append(reason), check=lambda incoming: Verdict("too far"))
    picky.parse_one("cmd", b'{"v":1,"id":"b","op":"set_goal","task":"right_hand","value":[0.3,-0.2,0.9]}')
    assert picky.take() == [] and refused == ["too far"] and picky.rejected == 1


def test_a_goal_judged_in_a_state_the_engine_has_left_is_refused_not_applied(tmp_path):
    """A command racing a transition: the parser thread judged the hand goal against the reach
    of ``reach``, the engine went back to ``stand`` before the servo thread came to apply it. It
    is refused with the reason; sent again, it is judged in ``stand`` and applied. The real
    service, inbox, precheck and runner, in-process (no race left to chance)."""
    service = LiveService(write_demo_skill(tmp_path), listen=[endpoint(free_port())])
    runner = service.runner

    def judged(message_id: str) -> Incoming:
        service.inbox.parse_one("cmd", protocol.encode({"id": message_id, "op": "set_goal", "task": "right_hand",
                                                        "value": near}))
        (incoming,) = service.inbox.take()
        return incoming

    def hand_goal_after_ticks() -> np.ndarray:
        for _ in range(600):  # the ramp to a goal 2 cm away is over
            runner.tick()
        return runner.task("right_hand").goal_vector()

    COMMANDS["force_transition"].apply(runner, {"to": "reach"})
    near = (runner.task("right_hand").goal_vector() + [-0.02, 0.0, 0.0]).tolist()
    raced = judged("raced")
    assert raced.judged_in == "reach"
    COMMANDS["force_transition"].apply(runner, {"to": "stand"})
    service._handle(raced)
    assert service.rejected == 1
    assert hand_goal_after_ticks() != pytest.approx(near, abs=1e-3)
    again = judged("again")
    assert again.judged_in == "stand"
    service._handle(again)
    assert service.rejected == 1 and hand_goal_after_ticks() == pytest.approx(near, abs=1e-4)


def test_one_command_entering_a_state_per_servo_tick():
    """Entering a state builds its tasks (~3 ms; a flood of them stretched a tick to 23 ms): the
    inbox hands out at most one force_transition, confirm or reset a tick; the next, and what came
    after it, wait for the next tick, in order."""
    inbox = Inbox(lambda channel, message_id, reason: None)
    for message_id, op, fields in (("a", "force_transition", {"to": "reach"}), ("b", "ping", {}),
                                   ("c", "reset", {}), ("d", "ping", {}), ("e", "confirm", {})):
        inbox.parse_one("cmd", protocol.encode({"id": message_id, "op": op, **fields}))
    ticks = [[incoming.message.id for incoming in inbox.take()] for _ in range(4)]
    assert ticks == [["a", "b"], ["c", "d"], ["e"], []]


def test_a_live_goal_change_reaches_the_task_as_a_ramp(engine):
    _, probe, _, _ = engine
    start = probe.wait_telemetry(lambda m: True)["goals"]["com"]
    goal = [start[0] + 0.03, start[1], start[2]]
    count = len(probe.telemetry)
    assert probe.answer(_send(probe, {"op": "set_goal", "task": "com", "value": goal}))["kind"] == "ack"
    assert wait_until(lambda: probe.latest["goals"]["com"] == pytest.approx(goal, abs=1e-5), 30.0), \
        (goal, probe.latest["goals"])
    xs = [m["goals"]["com"][0] for m in probe.telemetry[count:]]
    between = {round(x, 5) for x in xs if start[0] + 1e-4 < x < goal[0] - 1e-4}
    assert len(between) >= 3, f"the goal jumped: {xs}"  # a 0.54 s ramp: ~27 telemetry messages at 50 Hz
    assert all(b >= a - 1e-9 for a, b in zip(xs, xs[1:]))  # monotonic, no overshoot
    reached = probe.latest["time"]
    later = probe.wait_telemetry(lambda m: m["time"] > reached + 0.5)
    assert later["safety"] is None


EVENT_FLOOD = """
import time, zenoh
from wbosc.behaviors.live.zenoh_session import make_config, endpoint
from wbosc.behaviors.live import protocol
session = zenoh.open(make_config([endpoint(0)], [endpoint({port})]))
cmd = session.declare_publisher(protocol.Keys("{session}").cmd)
time.sleep(1.0)
print("flooding", flush=True)
sent, end = 0, time.monotonic() + {seconds}
while time.monotonic() < end:
    for _ in range(50):
        cmd.put(protocol.encode({{"id": f"{tag}{{sent}}", "op": "event", "name": f"{tag}{{sent:08d}}" + "x" * 184}}))
        sent += 1
    time.sleep(0.001)
print("sent", sent, flush=True)
session.close()
"""


def _flood(port: int, session: str, tag: str) -> int:
    """Flood the engine with unique event names for FLOOD_SECONDS; the number sent."""
    flood = Process([sys.executable, "-c",
                     EVENT_FLOOD.format(port=port, session=session, seconds=FLOOD_SECONDS, tag=tag)])
    try:
        flood.wait_line("flooding", 30.0)
        return int(flood.wait_line("sent", 30.0 + FLOOD_SECONDS).split()[1])
    finally:
        flood.stop()


def _settled(probe) -> bool:
    """No message rejected or dropped for half a second (the engine has read its backlog)."""
    first = probe.wait_telemetry(lambda m: True)
    counts = (first["rejected"], first["dropped"])
    time.sleep(0.5)
    later = probe.wait_telemetry(lambda m: m["seq"] > first["seq"])
    return (later["rejected"], later["dropped"]) == counts


def test_a_flood_of_unique_event_names_is_bounded(engine):
    process, probe, port, session = engine
    # a first flood warms the engine's buffers up (zenoh's, the allocator's): measured here, the
    # engine's RSS grows ~20-25 MB in the first flood that it reads at full speed, then < 5 MB a flood
    _flood(port, session, "w")
    # once the engine has read what the flood left queued (the inbox may drop a command sent while
    # it is full: dropped and counted), a good command is answered: the flood's rejections are
    # answered at their own rate, they do not use up the answers of good commands
    assert wait_until(lambda: _settled(probe), 30.0), "the engine still reads the warm-up flood"
    assert probe.answer(_send(probe, {"op": "force_transition", "to": "stand"}))["kind"] == "ack"
    before, rss_before = probe.wait_telemetry(lambda m: m["events_pending"] == 0), rss_mb(process.popen.pid)
    sent = _flood(port, session, "e")
    after = probe.wait_telemetry(lambda m: True)
    grown = rss_mb(process.popen.pid) - rss_before
    acks = sum(e["kind"] == "ack" and e.get("id", "").startswith("e") and e["id"][1:].isdigit() for e in probe.events)
    print(f"event flood: {sent} unique names in {FLOOD_SECONDS:g} s; held {after['events_pending']}; "
          f"rejected {after['rejected'] - before['rejected']}, dropped {after['dropped'] - before['dropped']}; "
          f"RSS grew {grown:.1f} MB")
    assert sent > 5 * MAX_PENDING_EVENTS and acks == MAX_PENDING_EVENTS
    assert after["events_pending"] == MAX_PENDING_EVENTS  # the rest were refused, not held
    assert after["rejected"] - before["rejected"] > MAX_PENDING_EVENTS
    refusal = next(e for e in probe.events if e["kind"] == "rejected" and "distinct events" in e["message"])
    assert f"already holds {MAX_PENDING_EVENTS} distinct events" in refusal["message"]
    # a loose guard against a leak per message (the count above is the exact check): a fast core reads
    # ~60,000 names in a flood, which a leak of 200 bytes each would grow by 12 MB
    assert grown < 10.0, f"engine RSS grew {grown:.1f} MB during the flood"
    assert process.alive() and after["safety"] is None

