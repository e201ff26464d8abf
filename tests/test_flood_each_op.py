"""Bounded memory under a flood of each op (issue 24), against a real engine over real zenoh: every
COMMAND op, the TELEOP channel and both queryables are flooded in turn for FLOOD_SECONDS each, with a
mix of valid messages and messages naming things that do not exist (a unique name each, what a
leak of names would keep), and the engine's resident memory is sampled all along.

Slow (~10 minutes): in the slow tier (``make test-slow``, which CI runs after ``make test``)."""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator
from typing import Any

import pytest
import zenoh
from live_helpers import attach_probe, free_port, new_session, start_engine, wait_until, write_demo_skill

from wbosc.behaviors.live import protocol
from wbosc.behaviors.live.service import SCENE_ANSWERS_PER_SECOND, SKILL_ANSWERS_PER_SECOND
from wbosc.behaviors.live.zenoh_session import endpoint, make_config
from wbosc.behaviors.runtime.commands import COMMANDS
from wbosc.behaviors.tools.live_soak import growth_per_minute, rss_mb

pytestmark = pytest.mark.slow

FLOOD_SECONDS = 30.0
WARM_UP_SECONDS = 45.0
#: Messages per burst, and bursts per second (2,000 messages a second, as ``wbosc soak --hostile``).
BURST, BURSTS_PER_SECOND = 20, 100
#: Resident-memory growth allowed during a flood's steady part (the slope after its first fifth):
#: the leak issue 24 found grew 82.5 MB/min.
GROWTH_BOUND_MB_PER_MIN = 5.0
#: A flood whose growth is over the bound goes on this much longer, and the slope over all of it
#: decides: a leak keeps its slope, the allocator's one-off steps do not. The teleop flood showed
#: steps of 1.1-1.5 MB, minutes apart (586.5 -> 590.6 MB in 160 s after warming up: 1.5 MB/min),
#: and one of them in a 30 s flood's steady part reads as 5-6 MB/min.
EXTENSION_SECONDS = 60.0
#: Bytes the engine may write into its output folder in all the floods: a flood of record on/off
#: once made 4,261 recordings (2.9 GB) in 30 s; now at most MAX_RECORDINGS of ~0.7 MB each.
DISK_BOUND = 150e6
#: A servo-loop iteration this long (ms) is a stall: record off waiting for its file took 400 ms
#: each time before, a kernel loaded mid-run 110-160 ms, a cold one 19 s; measured here 8-40 ms. A
#: flood may show one (a 2-core CI machine showed a single 252 ms iteration in 30 s once, what ran in
#: it not known then), not two; none may reach NEVER_TICK_MS.
STALL_MS, STALLS_ALLOWED, NEVER_TICK_MS = 100, 1, 1000
LONG = "x" * 180  # a name near MAX_NAME_LENGTH: what a leak of names would keep


def _payloads(op: str) -> Iterator[dict[str, Any]]:
    """Endless messages of one op: valid ones and ones naming unique things that do not exist."""
    for n in range(10**12):
        unique = f"{n:012d}{LONG}"
        yield from {
            "set_gains": ({"task": "com", "kp": 400.0}, {"task": unique, "kp": 1.0}),
            "set_goal": ({"task": "pelvis", "value": [0.0, 0.0, 0.0]}, {"task": unique, "value": [0.0]}),
            "set_tension": ({"pair": "left_foot-right_foot", "value": 0.0}, {"pair": f"{unique}-b", "value": 1.0}),
            "set_internal_force_gains": ({"kp": 0.0}, {"ki": 0.0}),
            "force_transition": ({"to": "stand"}, {"to": unique}),
            "step_by_step": ({"on": False}, {"on": True}),
            "event": ({"name": unique},),
            "record": ({"on": True}, {"on": False}),
        }.get(op, ({},))


def _flood(publish: Callable[[dict[str, Any]], None], messages: Iterator[dict[str, Any]], pid: int,
           seconds: float) -> tuple[int, list[tuple[float, float]]]:
    """Send ``messages`` at the flood rate for ``seconds``, sampling the engine's RSS twice a second
    as (``time.monotonic()``, MB): samples of floods run one after another make one series."""
    start = time.monotonic()
    samples: list[tuple[float, float]] = []
    sent, next_sample = 0, start
    while (now := time.monotonic()) < start + seconds:
        if now >= next_sample:
            samples.append((now, rss_mb(pid)))
            next_sample += 0.5
        for _ in range(BURST):
            publish(next(messages))
        sent += BURST
        time.sleep(1.0 / BURSTS_PER_SECOND)
    return sent, samples


@pytest.fixture(scope="module")
def engine(tmp_path_factory):
    folder = tmp_path_factory.mktemp("flood")
    port, session = free_port(), new_session()
    process = start_engine(write_demo_skill(folder), port, session, "--out", str(folder / "out"))
    probe = attach_probe(process, port, session)
    client = zenoh.open(make_config([endpoint(0)], [endpoint(port)]))
    keys = protocol.Keys(session)
    # a first flood fills what is bounded, once: zenoh's and the allocator's buffers (~20 MB), the
    # inbox's memory of recent ids (MAX_RECENT_IDS per channel, ~3 MB each), the transition log
    # (its newest 10,000 entries, ~1.0 MB: one forced transition a tick fills it in 10 s): not a leak
    pings, steps = _command_sender(client, keys, "ping"), _teleop_sender(client, keys)
    transitions = _command_sender(client, keys, "force_transition")
    _flood(lambda fields: (pings({}), steps(fields), transitions({"to": "stand"})), _teleops(), process.popen.pid,
           WARM_UP_SECONDS)
    yield process, probe, client, keys, folder / "out"
    client.close()
    probe.close()
    process.stop()


def _command_sender(client: zenoh.Session, keys: protocol.Keys, op: str) -> Callable[[dict[str, Any]], None]:
    publisher = client.declare_publisher(keys.cmd)
    counter = iter(range(10**12))

    def publish(fields: dict[str, Any]) -> None:
        publisher.put(protocol.encode({"id": f"flood-{op}-{next(counter)}", "op": op, **fields}))
    return publish


def _teleop_sender(client: zenoh.Session, keys: protocol.Keys) -> Callable[[dict[str, Any]], None]:
    publisher = client.declare_publisher(keys.teleop)
    counter = iter(range(10**12))

    def publish(fields: dict[str, Any]) -> None:
        publisher.put(protocol.encode({"id": f"flood-teleop-{next(counter)}", **fields}))
    return publish


def _teleops() -> Iterator[dict[str, Any]]:
    for n in range(10**12):
        yield {"target": "target", "delta": [0.0, 0.0, 0.0]}
        yield {"target": f"{n:012d}{LONG}", "delta": [0.0, 0.0, 0.001]}


def _query_sender(client: zenoh.Session, key: str) -> Callable[[dict[str, Any]], None]:
    def publish(_: dict[str, Any]) -> None:
        client.get(key, lambda reply: None)
    return publish


def _back_to_normal(probe) -> None:
    """Undo what a flood of pause, step-by-step or transitions left, and wait for the engine to run."""
    for op, fields in (("resume", {}), ("step_by_step", {"on": False}), ("record", {"on": False}),
                       ("force_transition", {"to": "stand"})):
        probe.link.send_command(op, **fields)
    running = probe.wait_telemetry(lambda m: not m["paused"], 30.0)
    probe.wait_telemetry(lambda m: m["time"] > running["time"] + 0.2, 30.0)


CHANNELS = [*COMMANDS, "teleop", "scene query", "skill query"]


@pytest.mark.parametrize("channel", CHANNELS)
def test_a_flood_of_each_op_keeps_memory_bounded(engine, channel: str) -> None:
    process, probe, client, keys, out = engine
    if channel == "teleop":
        publish, messages = _teleop_sender(client, keys), _teleops()
    elif channel.endswith("query"):
        key = keys.scene if channel.startswith("scene") else keys.skill
        publish, messages = _query_sender(client, key), iter(lambda: {}, None)
    else:
        publish, messages = _command_sender(client, keys, channel), _payloads(channel)
    before = probe.wait_telemetry(lambda m: True)
    long_before = before["long_ticks"]
    flood_began = time.monotonic()
    sent, samples = _flood(publish, messages, process.popen.pid, FLOOD_SECONDS)
    growth = growth_per_minute(samples)
    if growth >= GROWTH_BOUND_MB_PER_MIN:
        print(f"{channel}: RSS grew {growth:.2f} MB/min in {FLOOD_SECONDS:g} s: flooding {EXTENSION_SECONDS:g} s more")
        more, later = _flood(publish, messages, process.popen.pid, EXTENSION_SECONDS)
        sent, samples = sent + more, samples + later
        growth = growth_per_minute(samples)
    flooded_for = time.monotonic() - flood_began
    assert wait_until(process.alive, 1.0), process.output()
    after = probe.wait_telemetry(lambda m: True, 30.0)  # telemetry still flows
    print(f"{channel}: {sent} messages in {flooded_for:.0f} s, RSS {samples[0][1]:.1f} -> {samples[-1][1]:.1f} MB, "
          f"steady growth {growth:.2f} MB/min, rejected {after['rejected'] - before['rejected']}, "
          f"dropped {after['dropped'] - before['dropped']}, worst tick {after['worst_tick_ms']} ms, "
          f"worst late {after['worst_late']}, longest collection by generation {after['gc_worst_ms']} ms")
    assert after["safety"] is None, after["safety"]
    # the servo loop kept its pace: no stall repeated in the flood, and none ever a second long
    stalls, never = (after["long_ticks"][str(ms)] - long_before[str(ms)] for ms in (STALL_MS, NEVER_TICK_MS))
    assert stalls <= STALLS_ALLOWED and never == 0, (channel, stalls, never, after["worst_late"], after["gc_worst_ms"])
    if channel.endswith("query"):  # full answers at most at the queryable's rate, the rest told to ask again
        name = channel.split()[0]
        rate = SCENE_ANSWERS_PER_SECOND if name == "scene" else SKILL_ANSWERS_PER_SECOND
        counts = {kind: after["queries"][name][kind] - before["queries"][name][kind] for kind in ("answered", "busy")}
        print(f"{channel}: {counts} in {flooded_for:.1f} s")
        assert counts["answered"] <= rate * (flooded_for + 2.0), (counts, flooded_for)
        assert counts["busy"] > 0, counts
    written = sum(path.stat().st_size for path in out.rglob("*") if path.is_file())
    assert written < DISK_BOUND, f"{channel}: the engine wrote {written / 1e6:.0f} MB into its output folder"
    assert growth < GROWTH_BOUND_MB_PER_MIN, f"{channel}: RSS grew {growth:.2f} MB/min in the flood's steady part"
    _back_to_normal(probe)
