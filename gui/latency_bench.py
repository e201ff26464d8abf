"""``wbosc bench --latency``: command latency and telemetry rate over real zenoh sessions.

Starts a real engine process (``wbosc run SKILL --no-gui`` on a free loopback port, its own
session name), attaches a client session like the GUI's, and for ``duration`` seconds sends
alternating ``set_gains`` commands and teleop steps at :data:`SEND_HZ`. Each message carries its
send time; the engine's ack carries the wall time at which the servo thread applied it (after
draining its queue at the start of a tick), so

* ``command_ms`` / ``teleop_ms``: send -> applied in the engine (median, p99), same clock;
* ``round_trip_ms``: send -> ack received by the client;
* ``telemetry_hz``: telemetry messages received per second by the client;
* ``rtf``: the engine's real-time factor (median of the telemetry reports).
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import threading
import time
from pathlib import Path
from typing import Any

import numpy as np

from wbosc.behaviors.live import protocol
from wbosc.behaviors.live.zenoh_session import endpoint, free_port
from wbosc.gui.engine_link import EngineLink, wait_for

DEFAULT_SKILL = Path(__file__).resolve().parents[1] / "yaml_skills" / "look_around.yaml"
SEND_HZ = 100.0
ENGINE_START_TIMEOUT = 60.0


class _Probe:
    """Collects acks (by id) and telemetry arrivals; fed on zenoh threads."""

    def __init__(self) -> None:
        self.lock = threading.Lock()
        self.acks: dict[str, tuple[float, dict[str, Any]]] = {}
        self.telemetry_times: list[float] = []
        self.rtf: list[float] = []
        self.latest: dict[str, Any] | None = None

    def on_event(self, message: dict[str, Any]) -> None:
        with self.lock:
            if message.get("id"):
                self.acks[message["id"]] = (time.time(), message)

    def on_telemetry(self, message: dict[str, Any]) -> None:
        with self.lock:
            self.telemetry_times.append(time.monotonic())
            self.rtf.append(float(message["rtf"]))
            self.latest = message


def _stats(values: list[float]) -> dict[str, float]:
    if not values:
        return {"median": float("nan"), "p99": float("nan")}
    array = np.asarray(values) * 1e3
    return {"median": float(np.median(array)), "p99": float(np.percentile(array, 99))}


def measure(skill: Path, duration: float) -> dict[str, Any]:
    """Run the measurement against a fresh engine process; returns the numbers."""
    port = free_port()
    session = f"bench{protocol.new_id()}"
    engine = subprocess.Popen(
        [sys.executable, "-m", "wbosc.gui.cli", "run", str(skill), "--no-gui", "--listen", endpoint(port),
         "--session", session],
        stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
    )
    probe = _Probe()
    link = None
    try:
        link = EngineLink([endpoint(0)], [endpoint(port)], session,
                          on_telemetry=probe.on_telemetry, on_event=probe.on_event)
        if not link.wait_engine(ENGINE_START_TIMEOUT):
            failure = engine.stderr.read().decode() if engine.poll() is not None else "no liveliness token"  # type: ignore[union-attr]  # Popen with stderr=PIPE
            raise RuntimeError(f"the engine did not start: {failure}")
        if not wait_for(lambda: probe.latest is not None, 10.0):
            raise RuntimeError("the engine is alive but sends no telemetry")
        targets = probe.latest["teleop_targets"]  # type: ignore[index]  # waited for above: telemetry arrived
        sent: dict[str, tuple[str, float]] = {}
        with probe.lock:
            probe.telemetry_times.clear()
            probe.rtf.clear()
        start = time.monotonic()
        count = 0
        while time.monotonic() - start < duration:
            if targets and count % 2:
                message = protocol.teleop_for_key(targets[0], "IK"[(count // 2) % 2], 0.001)
                sent[link.send_teleop(message)] = ("teleop", message["sent"])
            else:
                task = probe.latest["tasks"][0]["name"]  # type: ignore[index]  # waited for above: telemetry arrived
                before = time.time()
                message_id = link.send_command("set_gains", task=task, kp=400.0 + (count % 4))
                sent[message_id] = ("command", before)
            count += 1
            time.sleep(max(0.0, start + count / SEND_HZ - time.monotonic()))
        window = time.monotonic() - start
        wait_for(lambda: all(i in probe.acks for i in sent), 2.0)
        with probe.lock:
            arrivals = [t for t in probe.telemetry_times if t <= start + window]
            rtf = list(probe.rtf)
            acks = dict(probe.acks)
    finally:
        if link is not None:
            link.close()
        engine.terminate()
        try:
            engine.wait(timeout=10)
        except subprocess.TimeoutExpired:
            engine.kill()
    applied: dict[str, list[float]] = {"command": [], "teleop": []}
    round_trip, rejected = [], 0
    for message_id, (kind, sent_at) in sent.items():
        if message_id not in acks:
            continue
        received, event = acks[message_id]
        if event["kind"] != "ack":
            rejected += 1
            continue
        applied[kind].append(event["applied"] - sent_at)
        round_trip.append(received - sent_at)
    answered = sum(1 for i in sent if i in acks)
    return {
        "messages": len(sent),
        "lost": len(sent) - answered,
        "rejected": rejected,
        "command_ms": _stats(applied["command"]),
        "teleop_ms": _stats(applied["teleop"]),
        "round_trip_ms": _stats(round_trip),
        "telemetry_hz": len(arrivals) / window,
        "rtf": float(np.median(rtf)) if rtf else float("nan"),
    }


def main(args: argparse.Namespace) -> int:
    """Entry point for ``wbosc bench --latency`` (uses ``args.duration`` s, ``args.json``)."""
    skill = Path(getattr(args, "skill", None) or DEFAULT_SKILL)
    duration = float(getattr(args, "duration", 10.0))
    result = measure(skill, duration)
    if getattr(args, "json", False):
        print(json.dumps(result))
    else:
        for key, value in result.items():
            if isinstance(value, dict):
                print(f"{key:>15}: median {value['median']:.3f}  p99 {value['p99']:.3f}")
            else:
                print(f"{key:>15}: {value:.3f}" if isinstance(value, float) else f"{key:>15}: {value}")
    return 0 if result["lost"] == 0 and result["rejected"] == 0 else 1
