"""A hostile but fair client against a real engine process over real zenoh: payloads that used to
kill it, floods, a stalled subscriber, oversized payloads, a huge hot-reload edit. The engine must
answer what it can, count the rest, keep its rate and keep its robot."""

from __future__ import annotations

import os
import signal
import sys
import time

import pytest
from live_helpers import Process, attach_probe, free_port, new_session, start_engine, wait_until, write_demo_skill

from wbosc.behaviors.live import protocol
from wbosc.behaviors.live.zenoh_session import endpoint
from wbosc.behaviors.tools.live_soak import rss_mb


@pytest.fixture(scope="module")
def engine(tmp_path_factory):
    skill = write_demo_skill(tmp_path_factory.mktemp("hostile"))
    port, session = free_port(), new_session()
    process = start_engine(skill, port, session)  # live runs hot-reload by default
    probe = attach_probe(process, port, session)
    yield process, probe, skill, port, session
    probe.close()
    process.stop()


def big_int(digits: int) -> bytes:
    return b"9" * digits


def sim_rate_while(probe, seconds: float) -> tuple[float, float]:
    """(simulated / wall seconds, longest wall gap between telemetry messages) over ``seconds``
    (the gap as this process saw the messages arrive; :func:`worst_tick_gap` is the engine's own).

    The machine is shared, so a rate is compared with the rate measured just before (a ratio in
    one run), never with a fixed number. Before the engine was fixed these ratios were about 0.01
    (a flood), 0 for seconds (a stopped subscriber, a large hot-reload edit)."""
    first = probe.wait_telemetry(lambda m: True)
    start, count = time.monotonic(), len(probe.telemetry)
    arrivals = [start]
    while time.monotonic() - start < seconds:
        if len(probe.telemetry) > count:
            count = len(probe.telemetry)
            arrivals.append(time.monotonic())
        time.sleep(0.005)
    arrivals.append(time.monotonic())
    last = probe.latest
    gap = max(b - a for a, b in zip(arrivals, arrivals[1:]))
    return (last["time"] - first["time"]) / (arrivals[-1] - start), gap


def worst_tick_gap(probe, since: int) -> float:
    """The longest wall-clock gap between two servo ticks (s), as the engine measured it, over the
    telemetry received since message ``since``."""
    return max(m["tick_gap_ms"] for m in probe.telemetry[since:]) * 1e-3


def test_small_messages_that_used_to_kill_the_engine_are_rejected(engine):
    process, probe, _, _, _ = engine
    before = probe.latest["rejected"]
    payloads = [
        ("cmd", None, b"[" * 3000),  # RecursionError in json
        ("teleop", None, b"{\"a\":" * 3000),
        ("cmd", "big-kp", b'{"v":1,"id":"big-kp","op":"set_gains","task":"com","kp":' + big_int(400) + b"}"),
        ("cmd", "big-sent", b'{"v":1,"id":"big-sent","sent":' + big_int(400) + b',"op":"ping"}'),
        ("teleop", "big-yaw", b'{"v":1,"id":"big-yaw","target":"target","delta":[0,0,0],"yaw":' + big_int(400) + b"}"),
        ("cmd", "big-goal",
         b'{"v":1,"id":"big-goal","op":"set_goal","task":"com","value":[0,0,' + big_int(309) + b"]}"),
        ("cmd", None, b'{"v":1,"id":"huge","op":"set_gains","task":"com","kp":' + big_int(5000) + b"}"),
        ("cmd", "deep-value", b'{"v":1,"id":"deep-value","op":"set_goal","task":"com","value":' + b"[" * 900
         + b"]" * 900 + b"}"),
        ("cmd", None, b'{"v":1,"id":"x","pad":"' + b"[" * 70_000 + b'"}'),  # oversized: dropped by zenoh
        ("cmd", "v-true", b'{"v":true,"id":"v-true","op":"pause"}'),
        ("cmd", "v-float", b'{"v":1.0,"id":"v-float","op":"pause"}'),
    ]
    for channel, _, payload in payloads:
        probe.link.send_raw(channel, payload)
    answered = [message_id for _, message_id, _ in payloads if message_id is not None]
    for message_id in answered:
        assert probe.answer(message_id)["kind"] == "rejected"
    assert "protocol version True is not 1" in probe.answer("v-true")["message"]
    assert "out of range" in probe.answer("big-kp")["message"]
    after = probe.wait_telemetry(lambda m: m["rejected"] >= before + len(payloads) - 1)
    assert after["rejected"] == before + len(payloads) - 1  # all but the oversized one, which zenoh dropped
    assert not after["paused"] and after["state"] == "stand" and after["fault"] is None
    later = probe.wait_telemetry(lambda m: m["time"] > after["time"] + 0.3)
    assert process.alive() and later["seq"] > after["seq"]


def test_rejections_echo_only_a_short_prefix(engine):
    _, probe, _, _, _ = engine
    name = "n" * 60_000
    probe.link.send_raw("cmd", protocol.encode({"id": "long-name", "op": "force_transition", "to": name}))
    probe.link.send_raw("cmd", protocol.encode({"id": "long-goal", "op": "set_goal", "task": "com",
                                                "value": [1e9] * 60}))
    for message_id in ("long-name", "long-goal"):
        answer = probe.answer(message_id)
        assert answer["kind"] == "rejected" and len(answer["message"]) <= protocol.MAX_EVENT_TEXT, answer
    assert "nnnn..." in probe.answer("long-name")["message"]


def test_oversized_payloads_are_dropped_before_they_cost_memory(engine):
    process, probe, _, _, _ = engine
    before = rss_mb(process.popen.pid)
    payload = b'{"v":1,"id":"big","op":"ping","pad":"' + b"x" * 10_000_000 + b'"}'
    for _ in range(20):
        probe.link.send_raw("cmd", payload)
    assert probe.answer(probe.link.send_command("ping"))["kind"] == "ack"
    grown = rss_mb(process.popen.pid) - before
    assert grown < 40.0, f"engine RSS grew {grown:.0f} MB for 20 x 10 MB payloads"
    assert not any(e.get("id") == "big" for e in probe.events)


FLOOD = """
import sys, time, zenoh
from wbosc.behaviors.live.zenoh_session import make_config, endpoint
from wbosc.behaviors.live import protocol
session = zenoh.open(make_config([endpoint(0)], [endpoint({port})]))
keys = protocol.Keys("{session}")
cmd, teleop = session.declare_publisher(keys.cmd), session.declare_publisher(keys.teleop)
ping = protocol.encode({{"id": "flood", "op": "ping"}})
time.sleep(1.0)
print("flooding", flush=True)
sent, end = 0, time.monotonic() + {seconds}
while time.monotonic() < end:
    for _ in range(100):
        cmd.put(ping); teleop.put(b"{{"); cmd.put(b"[" * 50)
    sent += 300
print("sent", sent, flush=True)
session.close()
"""


# It measures the servo loop's rate: the slow tier runs it alone, on cores the suite's other worker does
# not share. Beside it, control fell to 0.15-0.20x (2 of 4 clean-clone runs on 2026-12-25, once before).
@pytest.mark.slow
def test_a_flood_neither_starves_control_nor_delays_telemetry(engine):
    process, probe, _, port, session = engine
    baseline, _ = sim_rate_while(probe, 2.0)
    before = probe.latest
    flood = Process([sys.executable, "-c", FLOOD.format(port=port, session=session, seconds=3.0)])
    try:
        flood.wait_line("flooding", 30.0)
        rate, gap = sim_rate_while(probe, 3.0)
        sent = int(flood.wait_line("sent", 30.0).split()[1])
    finally:
        flood.stop()
    after = probe.wait_telemetry(lambda m: True, timeout=1.0)
    print(f"flood: {sent / 3.0:.0f} msg/s; simulated/wall {rate:.2f} (before: {baseline:.2f}); longest telemetry "
          f"gap {gap * 1e3:.0f} ms; dropped {after['dropped'] - before['dropped']}, rejected "
          f"{after['rejected'] - before['rejected']}")
    assert sent > 10_000
    assert rate > 0.25 * baseline, f"control starved: {rate:.2f} simulated s per wall s (before: {baseline:.2f})"
    assert gap < 1.0
    assert after["rejected"] + after["dropped"] > before["rejected"] + before["dropped"] + 1000
    assert process.alive() and after["fault"] is None


STALLED = """
import time
from wbosc.gui.engine_link import EngineLink
from wbosc.behaviors.live.zenoh_session import endpoint
link = EngineLink([endpoint(0)], [endpoint({port})], "{session}", on_telemetry=lambda m: None, on_event=lambda m: None)
print("attached", flush=True)
time.sleep(120)
"""


def test_a_stopped_subscriber_does_not_block_control(engine):
    process, probe, _, port, session = engine
    stalled = Process([sys.executable, "-c", STALLED.format(port=port, session=session)])
    try:
        stalled.wait_line("attached", 30.0)
        probe.wait_telemetry(lambda m: m["clients"] >= 2)
        baseline, _ = sim_rate_while(probe, 2.0)
        os.kill(stalled.popen.pid, signal.SIGSTOP)
        bad = protocol.encode({"id": "pad", "op": "set_gains", "task": "x" * 150, "kp": "k" * 60_000})
        for _ in range(200):  # rejections of 60 KB values: 12 MB of events if each echoed its value
            probe.link.send_raw("cmd", bad)
        rate, gap = sim_rate_while(probe, 3.0)
    finally:
        os.kill(stalled.popen.pid, signal.SIGCONT)
        stalled.kill()
    assert rate > 0.25 * baseline and gap < 1.0, f"simulated/wall {rate:.2f} (before {baseline:.2f}), gap {gap:.2f} s"
    assert process.alive()


def test_teleop_steps_accumulate_on_the_target(engine):
    _, probe, _, _, _ = engine
    start = probe.wait_telemetry(lambda m: True)["objects"]["target"]["pos"]
    ids = [probe.link.send_teleop(protocol.teleop_for_key("target", "I", step=0.01)) for _ in range(10)]
    assert all(probe.answer(message_id)["kind"] == "ack" for message_id in ids)
    moved = probe.wait_telemetry(lambda m: True)["objects"]["target"]["pos"]
    assert moved[0] - start[0] == pytest.approx(0.10, abs=1e-6)
    assert moved[1:] == pytest.approx(start[1:], abs=1e-9)


def test_rtf_is_never_negative_after_a_reset(engine):
    _, probe, _, _, _ = engine
    wait_until(lambda: probe.latest["time"] > 1.5, 10.0)
    count = len(probe.telemetry)
    assert probe.answer(probe.link.send_command("reset"))["kind"] == "ack"
    probe.wait_telemetry(lambda m: m["time"] > 1.2, timeout=10.0)
    after_reset = probe.telemetry[count:]
    assert min(m["rtf"] for m in after_reset) >= 0.0
    assert any(m["time"] < 0.2 for m in after_reset)


def test_a_huge_hot_reload_edit_does_not_stall_control(engine):
    _, probe, skill, _, _ = engine
    original = skill.read_text()
    padding = "".join(f"  entry_{i}: {{a: 1, b: [1, 2, 3]}}\n" for i in range(6_000))  # ~200 KB
    since = len(probe.telemetry)
    baseline, _ = sim_rate_while(probe, 2.0)
    baseline_tick_gap = worst_tick_gap(probe, since)
    try:
        count, since = len(probe.events), len(probe.telemetry)
        skill.write_text(original + "padding:\n" + padding)
        rate, gap = sim_rate_while(probe, 4.0)
        tick_gap = worst_tick_gap(probe, since)
        assert wait_until(lambda: any(e["kind"] == "error" and "edit rejected" in e["message"]
                                      for e in probe.events[count:]), 60.0)
    finally:
        skill.write_text(original)
    print(f"huge reload: simulated/wall {rate:.2f} (before {baseline:.2f}), longest telemetry gap {gap * 1e3:.0f} ms, "
          f"longest gap between ticks {tick_gap * 1e3:.0f} ms (before {baseline_tick_gap * 1e3:.0f} ms)")
    # Control, measured by the engine: the rate, and the longest gap between two ticks (the gap this
    # process sees between telemetry messages also counts its own scheduling: 1.26 s seen with the
    # suite's other worker busy, while the engine's rate held at 0.55 against 0.61 before)
    assert rate > 0.25 * baseline, f"simulated/wall {rate:.2f} (before {baseline:.2f})"
    assert tick_gap < 10.0 * baseline_tick_gap + 0.1, \
        f"{tick_gap:.2f} s between two ticks ({baseline_tick_gap:.3f} s before)"
    assert gap < 3.0, f"no telemetry for {gap:.2f} s"


def test_a_taken_explicit_port_is_reported_clearly(tmp_path):
    skill = write_demo_skill(tmp_path)
    port = free_port()
    first = start_engine(skill, port, new_session())
    try:
        second = Process([sys.executable, "-m", "wbosc.gui.cli", "run", str(skill), "--no-gui",
                          "--listen", endpoint(port)])
        assert second.popen.wait(timeout=60) == 1
        text = second.output()
        assert f"tcp/127.0.0.1:{port}" in text and "in use" in text and "internal error" not in text, text
    finally:
        first.stop()


def test_goals_and_gains_out_of_the_robots_range_are_rejected_with_a_reason(engine):
    _, probe, _, _, _ = engine
    before = probe.wait_telemetry(lambda m: True)
    cases = {
        probe.link.send_command("set_goal", task="com", value=[1.0, 0.0, 0.68]): "outside the support polygon",
        probe.link.send_command("set_goal", task="com", value=[0.02, 0.0, 1.2]): "outside [0.4, 0.8] m",
        probe.link.send_command("set_goal", task="right_hand", value=[100.0, 0.0, 1.0]): "outside the workspace",
        probe.link.send_command("set_gains", task="com", kd=900.0): "the most a 1000 Hz servo keeps stable",
        probe.link.send_command("set_gains", task="posture", kp=[50.0] * 28 + [2e4]): "",
    }
    probe.link.send_raw("cmd", protocol.encode({"id": "kp-high", "op": "set_gains", "task": "com", "kp": 1e5 + 1}))
    cases["kp-high"] = "out of range"  # the protocol's own bound, below the servo's (1e5 at 1 kHz)
    for message_id, reason in cases.items():
        answer = probe.answer(message_id)
        assert answer["kind"] == ("rejected" if reason else "ack") and reason in answer["message"], answer
    later = probe.wait_telemetry(lambda m: m["time"] > before["time"] + 0.5)
    assert later["goals"]["com"] == pytest.approx(before["goals"]["com"], abs=1e-4) and later["safety"] is None
