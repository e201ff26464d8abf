"""Shared helpers for the live GUI / teleop tests: a demo skill, real processes, a telemetry probe.

Everything is real: engines and GUIs are separate processes (``wbosc run --no-gui``,
``wbosc gui``), talking over zenoh sessions on free loopback ports. No mocks.
"""

from __future__ import annotations

import ctypes
import os
import signal
import subprocess
import sys
import threading
from pathlib import Path
from typing import Any

from wbosc.behaviors.live import protocol
from wbosc.behaviors.live.zenoh_session import endpoint, free_port
from wbosc.gui.engine_link import EngineLink, wait_for

PR_SET_PDEATHSIG = 1  # linux/prctl.h
DEMO_SKILL = """\
# Demo skill for the live GUI tests.
robot: g1
name: gui_demo
scene:
  - name: target
    shape: sphere
    size: [0.03]
    position: [0.35, -0.2, 0.95]
    mobility: mocap
    rgba: [0.9, 0.2, 0.2, 1.0]
    teleop: true
initial_state: stand
states:
  stand:
    contacts: [left_foot, right_foot]
    tasks:
      - name: com
        type: com
        kp: 400   # CoM stiffness
      - name: pelvis
        type: orientation
        frame: pelvis
        kp: 400
      - name: right_hand
        type: position
        frame: right_hand
    posture:
      kp: 50
    internal_forces: {kp: 0.0, ki: 0.0}   # the feedback on the sensed internal forces, off
    transitions:
      - to: reach
        when: {event: go}
        confirm: true
  reach:
    base: stand
    tasks:
      - name: right_hand
        type: position
        frame: right_hand
        kp: 200
        goal: {object: target, follow: true}
      - {name: squeeze, type: dual_hand_tension, goal: 0.0, max_force: 1.0}   # a force task (ki, no kd), kept harmless
    transitions:
      - to: stand
        when: {event: back}
terminal: []
"""


def wbosc(subcommand: str) -> list[str]:
    """Command line prefix for ``wbosc SUBCOMMAND`` (the console script's module)."""
    return [sys.executable, "-m", "wbosc.gui.cli", subcommand]


def write_demo_skill(folder: Path) -> Path:
    path = folder / "gui_demo.yaml"
    path.write_text(DEMO_SKILL, encoding="utf-8")
    return path


def _own_group_and_die_with_parent() -> None:
    """In the child: a process group of its own, and SIGKILL when the test process dies."""
    os.setsid()
    ctypes.CDLL(None, use_errno=True).prctl(PR_SET_PDEATHSIG, signal.SIGKILL)


class Process:
    """A child process whose output is collected line by line; it never outlives the tests."""

    def __init__(self, argv: list[str]) -> None:
        env = {**os.environ, "PYTHONUNBUFFERED": "1"}
        self.popen = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=env,
                                      preexec_fn=_own_group_and_die_with_parent)
        self.lines: list[str] = []
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()

    def _read(self) -> None:
        assert self.popen.stdout is not None
        for line in self.popen.stdout:
            self.lines.append(line.rstrip("\n"))

    def output(self) -> str:
        return "\n".join(self.lines)

    def wait_line(self, fragment: str, timeout: float) -> str:
        found = wait_for(lambda: any(fragment in line for line in self.lines) or self.popen.poll() is not None,
                         timeout, 0.05)
        if self.popen.poll() is not None:  # exited: its last lines may still be in the pipe, not yet read
            self._reader.join(timeout=5.0)
        for line in self.lines:
            if fragment in line:
                return line
        raise AssertionError(f"no line with {fragment!r} within {timeout} s (exit {self.popen.poll()}, "
                             f"found={found}):\n{self.output()}")

    def alive(self) -> bool:
        return self.popen.poll() is None

    def kill(self) -> None:
        """SIGKILL: the process dies without any cleanup (its zenoh tokens vanish)."""
        if self.alive():
            os.killpg(self.popen.pid, signal.SIGKILL)
        self.popen.wait(timeout=10)

    def stop(self) -> int:
        if self.alive():
            os.killpg(self.popen.pid, signal.SIGTERM)
            try:
                self.popen.wait(timeout=10)
            except subprocess.TimeoutExpired:
                os.killpg(self.popen.pid, signal.SIGKILL)
        return int(self.popen.wait(timeout=10))


def start_engine(skill: Path, port: int, session: str, *options: str) -> Process:
    """``wbosc run SKILL --no-gui [options]`` on ``port``; returns once it announced itself."""
    engine = Process([sys.executable, "-m", "wbosc.gui.cli", "run", str(skill), "--no-gui",
                      "--listen", endpoint(port), "--session", session, *options])
    try:
        engine.wait_line("engine:", 60.0)
    except AssertionError:
        engine.stop()
        raise
    return engine


def attach_probe(engine: Process, port: int, session: str) -> Probe:
    """A probe on a started engine, once telemetry flows (the engine is stopped if it never does)."""
    probe = Probe(port, session)
    try:
        assert probe.link.wait_engine(20.0), engine.output()
        probe.wait_telemetry(lambda m: True, 20.0)
    except AssertionError:
        probe.close()
        engine.stop()
        raise
    return probe


class Probe:
    """A client session (like a GUI's) that records telemetry and events."""

    def __init__(self, port: int, session: str) -> None:
        self.telemetry: list[dict[str, Any]] = []
        self.events: list[dict[str, Any]] = []
        self.link = EngineLink([endpoint(0)], [endpoint(port)], session,
                               on_telemetry=self.telemetry.append, on_event=self.events.append)

    @property
    def latest(self) -> dict[str, Any]:
        return self.telemetry[-1]

    def wait_telemetry(self, predicate: Any, timeout: float = 10.0) -> dict[str, Any]:
        """The first telemetry message received from now on that satisfies ``predicate``."""
        start = len(self.telemetry)
        ok = wait_for(lambda: any(predicate(m) for m in self.telemetry[start:]), timeout)
        if not ok:  # what the engine says now and what it last answered, to tell a lost input from a slow one
            latest = self.telemetry[-1] if self.telemetry else {}
            summary = {k: latest.get(k) for k in ("seq", "time", "state", "rtf", "rejected", "dropped", "tensions")}
            summary["gains"] = {t["name"]: t.get("gains") for t in latest.get("tasks", [])}
            summary["internal_gains"] = (latest.get("internal_forces") or {}).get("gains")
            raise AssertionError(f"no matching telemetry within {timeout} s; latest: {summary}; "
                                 f"last events: {self.events[-6:]}")
        return next(m for m in self.telemetry[start:] if predicate(m))

    def answer(self, message_id: str, timeout: float = 5.0) -> dict[str, Any]:
        assert wait_for(lambda: any(e.get("id") == message_id for e in self.events), timeout), \
            f"no answer to {message_id}; events: {self.events[-5:]}"
        return next(e for e in self.events if e.get("id") == message_id)

    def close(self) -> None:
        self.link.close()


def task(telemetry: dict[str, Any], name: str) -> dict[str, Any]:
    return next(t for t in telemetry["tasks"] if t["name"] == name)


def new_session() -> str:
    return f"t{protocol.new_id()}"


def wait_until(predicate: Any, timeout: float) -> bool:
    return wait_for(predicate, timeout, 0.05)


__all__ = ["DEMO_SKILL", "Probe", "attach_probe", "Process", "free_port", "new_session", "start_engine", "task",
           "wait_until", "wbosc", "write_demo_skill"]
