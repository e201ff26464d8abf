"""``wbosc teleop``: keyboard teleoperation from a terminal, over the same zenoh messages as the GUI.

Interactive mode puts the terminal in cbreak mode (termios / tty) and sends one TELEOP step per
key press (:data:`wbosc.behaviors.live.protocol.TELEOP_KEYS`); Tab cycles through the skill's teleoperable
targets; ``q``, Esc or Ctrl-C quits. ``--send KEY...`` sends the given keys without a terminal
(scripts, tests), ``--interval`` seconds of engine time apart (a typing rhythm on the robot's
clock, read from its telemetry), and waits for the engine's answer to each: exit code 0 when all
were applied, 1 when one was rejected or unanswered, 2 when no engine was found.
"""

from __future__ import annotations

import argparse
import os
import select
import sys
import termios
import threading
import tty
from typing import Any

from wbosc.behaviors.cli import non_negative_float
from wbosc.behaviors.live import protocol
from wbosc.behaviors.live.zenoh_session import add_zenoh_args, client_endpoints, security_from_args
from wbosc.gui.engine_link import EngineLink

ANSWER_TIMEOUT = 2.0  # s for the engine's ack of one step
CLOCK_TIMEOUT = 60.0  # s of wall time to wait for the engine's clock to reach the next key's time
QUIT_KEYS = {"q", "\x1b", "\x03"}
MAX_KEPT_ANSWERS = 256


class _Answers:
    """Engine events by message id (filled on zenoh threads)."""

    def __init__(self) -> None:
        self._events: dict[str, dict[str, Any]] = {}
        self._changed = threading.Condition()

    def add(self, message: dict[str, Any]) -> None:
        with self._changed:
            if message.get("id"):
                self._events[message["id"]] = message
                while len(self._events) > MAX_KEPT_ANSWERS:  # answers to other clients' messages
                    del self._events[next(iter(self._events))]
            self._changed.notify_all()

    def wait(self, message_id: str, timeout: float) -> dict[str, Any] | None:
        with self._changed:
            self._changed.wait_for(lambda: message_id in self._events, timeout)
            return self._events.pop(message_id, None)


class _EngineClock:
    """The engine's time (s) from its telemetry (updated on zenoh threads)."""

    def __init__(self) -> None:
        self.now: float | None = None
        self._changed = threading.Condition()

    def update(self, telemetry: dict[str, Any]) -> None:
        with self._changed:
            self.now = float(telemetry["time"])
            self._changed.notify_all()

    def wait_until(self, engine_time: float, timeout: float) -> bool:
        """Block until the engine's clock reads ``engine_time``; False after ``timeout`` wall seconds."""
        with self._changed:
            return self._changed.wait_for(lambda: self.now is not None and self.now >= engine_time, timeout)


def add_teleop_args(parser: argparse.ArgumentParser) -> None:
    add_zenoh_args(parser, client=True)
    parser.add_argument("--target", help="teleop target (default: the skill's first teleoperable target)")
    parser.add_argument("--step", type=float, default=protocol.DEFAULT_TELEOP_STEP,
                        help=f"translation step per key press in m (default {protocol.DEFAULT_TELEOP_STEP})")
    parser.add_argument("--yaw-step", type=float, default=protocol.DEFAULT_TELEOP_YAW_STEP,
                        help=f"yaw step per key press in rad (default {protocol.DEFAULT_TELEOP_YAW_STEP})")
    parser.add_argument("--send", nargs="+", metavar="KEY",
                        help=f"send these keys and exit (no terminal needed); keys: {protocol.TELEOP_KEY_HELP}")
    parser.add_argument("--interval", type=non_negative_float, default=0.0,
                        help="with --send: seconds of engine time from one key to the next, a typing rhythm on the "
                             "robot's clock (default 0: each key as soon as the last is answered)")
    parser.add_argument("--wait", type=float, default=10.0, help="seconds to wait for the engine (default 10)")


def run_teleop(args: argparse.Namespace) -> int:
    listen, connect = client_endpoints(args)
    answers = _Answers()
    clock = _EngineClock() if args.send and args.interval > 0 else None
    link = EngineLink(listen, connect, args.session, on_event=answers.add,
                      on_telemetry=clock.update if clock is not None else None, security=security_from_args(args))
    try:
        if not link.wait_engine(args.wait):
            print(f"error: no wbosc engine (session '{args.session}') at {', '.join(connect)}", file=sys.stderr)
            return 2
        targets = link.skill_info()["teleop_targets"]
        if not targets:
            print("error: the running skill declares no teleoperable target", file=sys.stderr)
            return 1
        if args.target is not None and args.target not in targets:
            print(f"error: '{args.target}' is not teleoperable; targets: {', '.join(targets)}", file=sys.stderr)
            return 1
        target = args.target or targets[0]
        if args.send:
            return _send_keys(link, answers, clock, target, args)
        return _interactive(link, answers, targets, target, args)
    finally:
        link.close()


def _send_one(link: EngineLink, answers: _Answers, target: str, key: str, args: argparse.Namespace) -> bool:
    try:
        message = protocol.teleop_for_key(target, key, args.step, args.yaw_step)
    except protocol.ProtocolError as exc:
        print(f"{key}: not sent: {exc}", file=sys.stderr)
        return False
    answer = answers.wait(link.send_teleop(message), ANSWER_TIMEOUT)
    if answer is None:
        print(f"{key}: no answer from the engine within {ANSWER_TIMEOUT:g} s", file=sys.stderr)
        return False
    print(f"{key}: {answer['message']}", file=sys.stderr if answer["kind"] != "ack" else sys.stdout)
    return answer["kind"] == "ack"


def _send_keys(link: EngineLink, answers: _Answers, clock: _EngineClock | None, target: str,
               args: argparse.Namespace) -> int:
    """Send ``args.send`` in order; with a clock, ``args.interval`` of engine time after each answer."""
    results = []
    due = 0.0
    for key in args.send:
        if clock is not None and not clock.wait_until(due, CLOCK_TIMEOUT):
            print(f"{key}: not sent: the engine's clock did not reach {due:.3f} s within {CLOCK_TIMEOUT:g} s "
                  "(paused or gone?)", file=sys.stderr)
            return 1
        results.append(_send_one(link, answers, target, key, args))
        if clock is not None and clock.now is not None:
            due = clock.now + args.interval
    return 0 if all(results) else 1


def _interactive(link: EngineLink, answers: _Answers, targets: list[str], target: str,
                 args: argparse.Namespace) -> int:
    if not sys.stdin.isatty():
        print("error: stdin is not a terminal; use --send KEY... for scripts", file=sys.stderr)
        return 2
    print(f"teleop '{target}' · {protocol.TELEOP_KEY_HELP} · Tab: next target · q: quit", flush=True)
    fd = sys.stdin.fileno()
    saved = termios.tcgetattr(fd)
    try:
        tty.setcbreak(fd, termios.TCSANOW)  # keep keys typed while connecting
        while True:
            ready, _, _ = select.select([fd], [], [], 0.5)
            if not ready:
                if not link.engine_alive.is_set():
                    print("\r\nengine disconnected; waiting…", flush=True)
                    link.wait_engine(3600.0)
                continue
            key = os.read(fd, 1).decode(errors="replace")
            if key in QUIT_KEYS:
                return 0
            if key == "\t":
                target = targets[(targets.index(target) + 1) % len(targets)]
                print(f"target: {target}", flush=True)
            elif key.upper() in protocol.TELEOP_KEYS:
                _send_one(link, answers, target, key.upper(), args)
    except KeyboardInterrupt:
        return 0
    finally:
        termios.tcsetattr(fd, termios.TCSADRAIN, saved)
