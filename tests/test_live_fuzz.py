"""Fuzzing a real engine process over real zenoh: thousands of generated malformed messages — random
bytes, deep nesting, huge numbers, wrong types, wrong versions, out-of-range values, mutated
messages — sent in floods on both client keys. The engine must keep its rate (the real-time factor
and the worst gap between ticks are printed, compared with the same engine just before) and its
robot (standing, unpaused, no fault, still answering)."""

from __future__ import annotations

import json
import random
import time

import pytest
from live_helpers import attach_probe, free_port, new_session, start_engine, write_demo_skill

from wbosc.behaviors.live import protocol

SEED = 20260815
MESSAGES_PER_KIND = 400
PACED_BURST = 50

FIELDS = ("v", "id", "sent", "op", "task", "kp", "kd", "value", "to", "on", "name", "target", "delta", "yaw")
ODD_VALUES = (None, True, False, 0, -1, 1e308, -1e308, "", "x" * 300, [], {}, [[[]]], {"a": {"b": {}}},
              [1, "2", None], "NaN", 1.5, -0.0)


def big_number(rng: random.Random) -> str:
    digits = "".join(rng.choice("0123456789") for _ in range(rng.choice((309, 400, 1000, 4301, 6000))))
    return rng.choice(("", "-")) + "9" + digits + rng.choice(("", ".5", "e400"))  # never a small number


def random_bytes(rng: random.Random) -> bytes:
    return bytes(rng.getrandbits(8) for _ in range(rng.randrange(0, 2000)))


def deep_nesting(rng: random.Random) -> bytes:
    depth = rng.choice((200, 999, 1001, 3000, 20_000))
    opener, closer = rng.choice((("[", "]"), ('{"a":', "}")))
    tail = closer * rng.choice((0, depth))
    return f'{{"v":1,"id":"deep","op":"set_goal","task":"com","value":{opener * depth}1{tail}}}'.encode()


def huge_numbers(rng: random.Random) -> bytes:
    field = rng.choice(("kp", "kd", "sent", "yaw", "value", "delta", "v"))
    number = big_number(rng)
    value = f"[{number},0,0]" if field in ("value", "delta") else number
    op = rng.choice(('"op":"set_gains","task":"com",', '"op":"set_goal","task":"com",', '"target":"target",'))
    return f'{{"v":1,"id":"big",{op}"{field}":{value}}}'.encode()


#: For each op, a field it needs and values of the wrong type for it: every message is refused.
BROKEN_FIELD = {"set_gains": ("task", (None, True, 0, [], {}, "", "t" * 300)),
                "set_goal": ("value", (None, "up", 1.0, [], [None, 1, 2], [[0.0]] * 3, {"x": 1})),
                "force_transition": ("to", (None, False, 3, [], "")),
                "step_by_step": ("on", (None, 0, 1, "yes", [])),
                "event": ("name", (None, 7, [], "", "e" * 300))}


def wrong_types(rng: random.Random) -> bytes:
    op = rng.choice(protocol.OPS)
    message = {"v": 1, "id": "types", "op": op, "task": "com", "kp": 100.0, "value": [0.02, 0.0, 0.68],
               "to": "stand", "on": True, "name": "go"}
    for field in rng.sample(FIELDS[1:], rng.randrange(0, 3)):  # noise in other fields
        message[field] = rng.choice(ODD_VALUES)
    message["op"] = op
    if op in BROKEN_FIELD:
        field, values = BROKEN_FIELD[op]
        message[field] = rng.choice(values)
    else:  # an op that needs no field: break the op itself
        message["op"] = rng.choice((None, 1, [op], op.upper(), op + " ", ""))
    return json.dumps(message).encode()


def wrong_versions(rng: random.Random) -> bytes:
    version = rng.choice(("0", "2", "true", "1.0", '"1"', "null", "[1]", "-1", "1e0"))
    body = f'"id":"version","op":"{rng.choice(protocol.OPS)}"'
    return (f"{{{body}}}" if rng.random() < 0.1 else f'{{"v":{version},{body}}}').encode()


def out_of_range(rng: random.Random) -> bytes:
    message = rng.choice((
        {"op": "set_gains", "task": "com", "kp": rng.choice((-1.0, 1e6, 1e12))},
        {"op": "set_gains", "task": "com", "kd": rng.choice((-5.0, 5e3))},
        {"op": "set_goal", "task": "com", "value": [rng.uniform(0.5, 90.0), 0.0, 0.68]},
        {"op": "set_goal", "task": "right_hand", "value": [rng.uniform(5.0, 99.0), 0.0, 1.0]},
        {"op": "set_goal", "task": "nope", "value": [0.0, 0.0, 0.0]},
        {"op": "force_transition", "to": "nowhere" + str(rng.random())},
    ))
    return json.dumps({"v": 1, "id": "range", **message}).encode()


def teleop_garbage(rng: random.Random) -> bytes:
    delta = rng.choice(([0.0, 0.0, 5.0], [1e9, 0, 0], [0.0, 0.0], "up", None, [0.0, 0.0, 0.0, 0.0]))  # all refused
    return json.dumps({"v": 1, "id": "tele", "target": rng.choice(("target", "nope", 5, None)), "delta": delta,
                       "yaw": rng.choice((0.0, 9.0, "left"))}).encode()


def mutated(rng: random.Random) -> bytes:
    """A ping with random bytes flipped, dropped or repeated: whatever still parses is a ping."""
    data = bytearray(protocol.encode({"id": "mut", "sent": 1.0, "op": "ping"}))
    for _ in range(rng.randrange(1, 6)):
        i = rng.randrange(len(data))
        action = rng.randrange(3)
        if action == 0:
            data[i] = rng.getrandbits(8)
        elif action == 1:
            del data[i]
        else:
            data[i:i] = data[i:i + rng.randrange(1, 8)] * rng.randrange(1, 50)
    return bytes(data)


GENERATORS = (random_bytes, deep_nesting, huge_numbers, wrong_types, wrong_versions, out_of_range, mutated)


def corpus() -> list[tuple[str, bytes]]:
    rng = random.Random(SEED)
    messages = [("cmd", generate(rng)) for generate in GENERATORS for _ in range(MESSAGES_PER_KIND)]
    messages += [("teleop", generate(rng)) for generate in (teleop_garbage, random_bytes, huge_numbers, deep_nesting)
                 for _ in range(MESSAGES_PER_KIND // 2)]
    rng.shuffle(messages)
    return messages


@pytest.fixture(scope="module")
def engine(tmp_path_factory):
    port, session = free_port(), new_session()
    process = start_engine(write_demo_skill(tmp_path_factory.mktemp("fuzz")), port, session)
    probe = attach_probe(process, port, session)
    yield process, probe
    probe.close()
    process.stop()


def window(probe, start: int) -> tuple[float, float]:
    """(simulated / wall seconds, worst gap between ticks in ms) over the telemetry since ``start``."""
    messages = probe.telemetry[start:]
    rate = (messages[-1]["time"] - messages[0]["time"]) / (messages[-1]["wall"] - messages[0]["wall"])
    return rate, max(m["tick_gap_ms"] for m in messages[1:])


def test_the_engine_keeps_its_rate_and_its_robot_under_fuzzing(engine):
    process, probe = engine
    messages = corpus()
    time.sleep(2.0)  # past the engine's start-up
    start = len(probe.telemetry)
    time.sleep(2.0)
    baseline_rate, baseline_gap = window(probe, start)
    before = probe.latest
    fuzz_start = len(probe.telemetry)
    began = time.monotonic()
    for i in range(0, len(messages), PACED_BURST):  # paced: bursts of 50, about 2500 messages per second
        for channel, payload in messages[i:i + PACED_BURST]:
            probe.link.send_raw(channel, payload)
        time.sleep(0.02)
    time.sleep(0.5)
    paced = probe.latest
    for channel, payload in messages:  # then a flood: everything as fast as one client can publish
        probe.link.send_raw(channel, payload)
    sent_for = time.monotonic() - began
    time.sleep(1.0)
    rate, gap = window(probe, fuzz_start)
    after = probe.latest
    seen_paced = paced["rejected"] - before["rejected"] + paced["dropped"] - before["dropped"]
    print(f"fuzz: {2 * len(messages)} malformed messages in {sent_for:.1f} s (half paced, half a flood); "
          f"rtf {rate:.2f} "
          f"(before {baseline_rate:.2f}); worst gap between ticks {gap:.1f} ms (before {baseline_gap:.1f} ms); "
          f"answered or counted: {seen_paced} of the {len(messages)} paced, "
          f"{after['rejected'] - paced['rejected'] + after['dropped'] - paced['dropped']} of the flood")
    assert process.alive()
    assert rate > 0.25 * baseline_rate, f"rtf {rate:.2f} during the fuzzing, {baseline_rate:.2f} before"
    assert gap < 10.0 * baseline_gap + 100.0, f"a {gap:.0f} ms gap between ticks ({baseline_gap:.0f} ms before)"
    # the engine did look at them: its parsers take a fixed share of wall time (PARSE_DUTY), so how
    # many depends on the machine (693 of 3600 with the suite's other worker busy, against 0.2 x
    # asked before); what the parsers could not reach was shed in zenoh's ring
    assert seen_paced > 0.1 * len(messages)
    # ... and kept its robot: standing on both feet, same state, nothing applied
    assert after["safety"] is None and after["fault"] is None and not after["paused"]
    assert after["state"] == before["state"] == "stand"
    assert all(contact["normal_force"] > 50.0 for contact in after["contacts"])
    assert after["goals"]["com"] == pytest.approx(before["goals"]["com"], abs=1e-6)
    assert [t["gains"] for t in after["tasks"]] == [t["gains"] for t in before["tasks"]]
    assert probe.answer(probe.link.send_command("ping"), timeout=5.0)["kind"] == "ack"
