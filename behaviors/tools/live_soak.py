"""``wbosc soak SKILL --live [--hostile] --minutes N``: a live engine watched from outside.

The engine runs in a child process exactly as ``wbosc run --no-gui`` serves it
(:class:`~wbosc.behaviors.live.service.LiveService`, its own zenoh peer on a free loopback port);
this process is a client that reads its telemetry and, with ``--hostile``, sends what a hostile or
careless client would (:func:`hostile_payloads`: unique event names, keys given twice, replayed
ids, goals out of range, gains of the wrong length, garbage, deep nesting, teleop steps) at a
steady rate. Printed as one JSON object when done (also ``soak.json`` in ``--out`` when given):

* ``worst_tick_ms``, ``deadline_misses``, ``late_with``: the engine's deadline monitor
  (:mod:`wbosc.behaviors.live.deadlines`) at the end of the run;
* ``rss_first_mb``, ``rss_last_mb`` and ``rss_growth_mb_per_min``: the engine process's resident
  memory, the growth the least-squares slope of one sample per second after the first fifth of
  the run (start-up allocations excluded);
* ``sent``, ``rejected``, ``dropped``, ``rtf``, ``safety``, ``engine_alive``.

The exit code is 0 when the engine is alive, not in safe mode, at the end.
"""

from __future__ import annotations

import argparse
import json
import multiprocessing
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import zenoh

from wbosc.behaviors.live import protocol
from wbosc.behaviors.live.zenoh_session import endpoint, free_port, make_config

#: Hostile messages sent per second (spread over the second in bursts of :data:`BURST`).
HOSTILE_RATE = 2000
BURST = 20
#: Seconds of telemetry before the engine counts as up.
START_TIMEOUT = 120.0


def serve(skill: str, port: int, session: str) -> None:
    """The child process: the live engine on ``port`` (as ``wbosc run --no-gui`` runs it)."""
    from wbosc.behaviors.live.service import LiveService  # noqa: PLC0415 (only in the child)

    service = LiveService(skill, listen=[endpoint(port)], session=session, watch=False)
    service.open()
    try:
        service.run()
    finally:
        service.close()


def hostile_payloads(target: str | None) -> Iterator[tuple[str, bytes]]:
    """An endless mix of (channel, payload) a hostile client sends; ``target``: a teleop target."""
    replayed = protocol.encode({"id": "soak-replayed", "op": "ping"})
    for n in range(10**12):
        unique = f"soak{n}"
        yield "cmd", protocol.encode({"id": unique, "op": "event", "name": f"{n:012d}" + "x" * 180})
        yield "cmd", b'{"v":1,"id":"%s-dup","op":"ping","op":"pause"}' % unique.encode()
        yield "cmd", replayed
        yield "cmd", protocol.encode({"id": f"{unique}-g", "op": "set_goal", "task": "pelvis", "value": [100, 0, 0]})
        yield "cmd", protocol.encode({"id": f"{unique}-c", "op": "set_goal", "task": "com", "value": [0.12, 0, 0.68]})
        yield "cmd", protocol.encode({"id": f"{unique}-k", "op": "set_gains", "task": "com", "kp": [1.0, 2.0]})
        yield "cmd", b"[" * 3000
        yield "teleop", b'{"v":1,"id":"%s-t","target":"nope","delta":[0,0,0]}' % unique.encode()
        if target is not None:
            yield "teleop", protocol.encode({"id": f"{unique}-s", "target": target, "delta": [0.0, 0.0, 0.0]})


def rss_mb(pid: int) -> float:
    """Resident memory of process ``pid`` (MB, Linux ``/proc``)."""
    with open(f"/proc/{pid}/status") as status:
        for line in status:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024.0
    return float("nan")


def growth_per_minute(samples: list[tuple[float, float]]) -> float:
    """MB per minute: the least-squares slope of (seconds, MB) after the first fifth of the run."""
    kept = samples[len(samples) // 5:]
    if len(kept) < 2:
        return 0.0
    seconds, megabytes = np.array(kept).T
    return float(np.polyfit(seconds, megabytes, 1)[0] * 60.0)


def run_live_soak(args: argparse.Namespace) -> int:
    """The ``wbosc soak --live`` command (arguments: :func:`wbosc.behaviors.cli.add_soak_arguments`)."""
    port, session = free_port(), f"soak{protocol.new_id()}"
    keys = protocol.Keys(session)
    # not a daemon: it has a helper child
    engine = multiprocessing.get_context("spawn").Process(target=serve, args=(str(args.skill), port, session),
                                                          name="wbosc-soak-engine")
    engine.start()
    latest: dict[str, Any] = {}
    z = zenoh.open(make_config([endpoint(0)], [endpoint(port)]))
    try:
        def on_telemetry(sample: zenoh.Sample) -> None:
            try:
                latest.update(protocol.decode_large(sample.payload.to_bytes()))
            except protocol.ProtocolError:
                pass

        subscriber = z.declare_subscriber(keys.telemetry, on_telemetry)
        publishers = {"cmd": z.declare_publisher(keys.cmd), "teleop": z.declare_publisher(keys.teleop)}
        deadline = time.monotonic() + START_TIMEOUT
        while "seq" not in latest and engine.is_alive() and time.monotonic() < deadline:
            time.sleep(0.1)
        if "seq" not in latest:
            print(json.dumps({"error": "the engine did not start", "engine_alive": engine.is_alive()}))
            return 1
        report = _watch(args, engine.pid, latest, publishers)  # type: ignore[arg-type]  # the engine process was started: it has a pid
        report["engine_alive"] = engine.is_alive()
        subscriber.undeclare()
    finally:
        z.close()
        engine.terminate()
        engine.join(timeout=10.0)
    if args.out:
        Path(args.out).mkdir(parents=True, exist_ok=True)
        (Path(args.out) / "soak.json").write_text(json.dumps(report, indent=2) + "\n")
    print(json.dumps(report))
    return 0 if report["engine_alive"] and report["safety"] is None else 1


def _watch(args: argparse.Namespace, pid: int, latest: dict[str, Any], publishers: dict[str, Any]) -> dict[str, Any]:
    """Send (with ``--hostile``) and sample for ``--minutes`` of wall time; the report."""
    targets = latest.get("teleop_targets") or []
    payloads = hostile_payloads(targets[0] if targets else None) if args.hostile else None
    start = time.monotonic()
    end, next_sample, sent = start + args.minutes * 60.0, start, 0
    samples: list[tuple[float, float]] = []
    first = dict(latest)
    while (now := time.monotonic()) < end:
        if now >= next_sample:
            samples.append((now - start, rss_mb(pid)))
            next_sample += 1.0
        if payloads is not None:
            for _ in range(BURST):
                channel, payload = next(payloads)
                publishers[channel].put(payload)
            sent += BURST
        time.sleep(BURST / HOSTILE_RATE)
    time.sleep(0.5)  # the last telemetry
    last = dict(latest)
    return {
        "skill": str(args.skill), "minutes": args.minutes, "hostile": bool(args.hostile), "sent": sent,
        "worst_tick_ms": last.get("worst_tick_ms"), "deadline_misses": last.get("deadline_misses"),
        "late_with": last.get("late_with"), "late": last.get("late"),
        "rss_first_mb": round(samples[0][1], 1), "rss_last_mb": round(samples[-1][1], 1),
        "rss_growth_mb_per_min": round(growth_per_minute(samples), 2),
        "rejected": last.get("rejected", 0) - first.get("rejected", 0),
        "dropped": last.get("dropped", 0) - first.get("dropped", 0),
        "events_pending": last.get("events_pending"), "rtf": last.get("rtf"), "safety": last.get("safety"),
        "sim_time_s": last.get("time"),
    }
