"""Client messages on their way to the servo thread: bounded at every step, parsed off it.

1. *zenoh*: a payload larger than :data:`~wbosc.behaviors.live.protocol.MAX_MESSAGE_BYTES` is
   dropped at the transport (:func:`wbosc.behaviors.live.zenoh_session.limit_ingress`); the rest
   wait in a ring of :data:`RING_CAPACITY` samples per channel, kept by zenoh outside Python: no
   Python code runs per arriving sample, so a flood costs the engine no GIL time, and when the
   ring is full zenoh overwrites its oldest samples (those are not counted: Python never sees them).
2. *a parser thread per channel* takes samples from its ring, decodes and validates them
   (:func:`~wbosc.behaviors.live.protocol.parse_command` / ``parse_teleop``), and spends at most a
   :data:`PARSE_DUTY` share of wall time doing so (it sleeps off any excess, leaving a flood to the
   ring). Whatever a payload makes the parser raise (a malformed message, ``RecursionError``,
   ``OverflowError``, anything) is a rejection: counted and answered with a ``rejected`` event
   carrying at most a short preview of the bad value. A valid message whose ``id`` the channel
   accepted in the last :data:`REPLAY_WINDOW` seconds is refused as a replay (:class:`RecentIds`:
   at most :data:`MAX_RECENT_IDS` ids per channel). A valid message goes to the bounded *ready*
   queue, or is dropped and counted when that is full (then its id is not remembered: the client
   may send it again). A ``check`` given to the inbox runs there too, after those: a message it
   refuses is rejected with its reason (the live engine's: point goals beyond the robot's reach,
   :mod:`~wbosc.behaviors.live.goal_precheck`, whose IK no tick may spend); one it judged carries
   the state it was judged in (:class:`Verdict`), so the servo thread can refuse it if the state
   changed before it was applied.
3. *the servo thread*: :meth:`Inbox.take` hands out at most ``budget`` validated messages per tick,
   and at most one that enters a state; the rest wait for the next ticks, so no burst of clients
   can stretch a tick.

Nothing here blocks a zenoh thread or the servo thread.
"""

from __future__ import annotations

import threading
import time
from collections import OrderedDict, deque
from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import Any, Protocol

from wbosc.behaviors.live import protocol
from wbosc.behaviors.runtime.commands import COMMANDS

#: Samples zenoh keeps per channel for the parser.
RING_CAPACITY = 256
#: Validated messages waiting for the servo thread.
READY_CAPACITY = 256
#: Validated messages the servo thread applies per tick (at 1 kHz: 8000 per second).
TICK_BUDGET = 8
#: Share of wall time each parser thread may spend parsing, and the burst it may run ahead.
PARSE_DUTY = 0.1
PARSE_BURST = 0.005  # s
#: Seconds an accepted message id is remembered: the same id again within them is a replay.
REPLAY_WINDOW = 60.0
#: Ids remembered per channel. A flood of more distinct ids within the window forgets the oldest
#: early (memory stays bounded; the parse duty caps a channel at a few thousand messages a second).
MAX_RECENT_IDS = 20_000

Reject = Callable[[str, "str | None", str], None]  # (channel, message id, reason)


class Samples(Protocol):
    """What a zenoh subscriber with a channel handler offers (``recv`` raises once undeclared)."""

    def recv(self) -> object: ...


@dataclass(frozen=True)
class Incoming:
    """A validated client message: a COMMAND (``channel == "cmd"``) or a TELEOP step;
    ``judged_in``: the state the inbox's ``check`` judged it in (None: not judged)."""

    channel: str
    message: protocol.Command | protocol.Teleop
    judged_in: str | None = None


@dataclass(frozen=True)
class Verdict:
    """What an inbox ``check`` says of a valid message: why it is refused (None: it is not), and
    the state of the engine it was judged in (None: it was not judged), which the servo thread
    compares with the state it applies the message in."""

    refusal: str | None = None
    judged_in: str | None = None


def parse(channel: str, payload: bytes) -> Incoming:
    """Decode and validate one payload; raises :class:`~wbosc.behaviors.live.protocol.ProtocolError`."""
    message = protocol.decode(payload)
    parsed = protocol.parse_teleop(message) if channel == "teleop" else protocol.parse_command(message)
    return Incoming(channel, parsed)


class RecentIds:
    """The message ids accepted in the last ``window`` seconds, at most ``capacity`` of them
    (oldest forgotten first), to refuse a replayed message."""

    def __init__(self, window: float = REPLAY_WINDOW, capacity: int = MAX_RECENT_IDS) -> None:
        self.window, self.capacity = window, capacity
        self._seen: OrderedDict[str, float] = OrderedDict()

    def __len__(self) -> int:
        return len(self._seen)

    def seen(self, message_id: str, now: float) -> bool:
        """Whether ``message_id`` was accepted within the window before ``now``."""
        self._forget(now)
        return message_id in self._seen

    def add(self, message_id: str, now: float) -> None:
        self._seen[message_id] = now
        self._seen.move_to_end(message_id)
        self._forget(now)

    def _forget(self, now: float) -> None:
        seen = self._seen
        while seen and (len(seen) > self.capacity or next(iter(seen.values())) < now - self.window):
            seen.popitem(last=False)


class DutyCycle:
    """A budget of busy time refilled at ``share`` seconds per second, at most ``burst`` ahead."""

    def __init__(self, share: float, burst: float) -> None:
        self.share, self.burst = share, burst
        self._credit = burst
        self._last = time.perf_counter()

    def spend(self, seconds: float) -> None:
        """Charge ``seconds`` of work; sleep when the budget is overdrawn."""
        now = time.perf_counter()
        self._credit = min(self.burst, self._credit + (now - self._last) * self.share) - seconds
        self._last = now
        if self._credit < 0.0:
            time.sleep(-self._credit / self.share)


def drain(samples: Samples, handle: Callable[[Any], None], duty: DutyCycle) -> None:
    """Hand each item of a zenoh ring channel to ``handle`` on the calling thread, within ``duty``,
    until ``recv`` raises (its subscriber or queryable was undeclared: the engine is closing)."""
    while True:
        try:
            item = samples.recv()
        except Exception:  # undeclared: the engine is closing
            return
        start = time.perf_counter()
        handle(item)
        duty.spend(time.perf_counter() - start)


class Inbox:
    """The bounded path of client payloads to the servo thread (see the module docstring)."""

    def __init__(self, reject: Reject, ready_capacity: int = READY_CAPACITY,
                 check: Callable[[Incoming], Verdict | None] | None = None) -> None:
        self._reject = reject
        self._check = check
        self._ready: deque[Incoming] = deque()
        self._ready_capacity = ready_capacity
        self._lock = threading.Lock()
        self.dropped = 0  # validated messages refused because the ready queue was full
        self.rejected = 0  # payloads the parsers refused
        self.check_failures = 0  # messages ``check`` raised on (let through: the servo thread checks them too)
        self._recent: dict[str, RecentIds] = {}  # per channel
        self._threads: list[threading.Thread] = []

    # -- the parser threads -------------------------------------------------------------------
    def attach(self, channel: str, samples: Samples) -> None:
        """Parse what ``samples`` (a subscriber on ``channel``) receives, on a thread of its own;
        the thread ends when the subscriber is undeclared."""
        thread = threading.Thread(target=self._parse_loop, args=(channel, samples),
                                  name=f"wbosc-inbox-{channel}", daemon=True)
        thread.start()
        self._threads.append(thread)

    def join(self, timeout: float = 5.0) -> None:
        """Wait for the parser threads (after their subscribers were undeclared)."""
        for thread in self._threads:
            thread.join(timeout)
        self._threads = []

    def _parse_loop(self, channel: str, samples: Samples) -> None:
        drain(samples, lambda sample: self.parse_one(channel, sample.payload.to_bytes()),
              DutyCycle(PARSE_DUTY, PARSE_BURST))

    def parse_one(self, channel: str, payload: bytes) -> None:
        """Parse one payload into the ready queue, or reject it (a parser thread's step)."""
        recent = self._recent.setdefault(channel, RecentIds())
        now = time.monotonic()
        try:
            incoming = parse(channel, payload)
            if recent.seen(incoming.message.id, now):
                raise protocol.ProtocolError(f"id {protocol.preview(incoming.message.id)} was already received in the "
                                             f"last {REPLAY_WINDOW:g} s: a replay (send each message with a new id)")
            verdict = self._checked(incoming)
            if verdict is not None and verdict.refusal is not None:
                raise protocol.ProtocolError(verdict.refusal)
            if verdict is not None and verdict.judged_in is not None:
                incoming = replace(incoming, judged_in=verdict.judged_in)
        except Exception as exc:  # a client's payload may raise anything: each is a rejection
            with self._lock:
                self.rejected += 1
            reason = str(exc) if isinstance(exc, protocol.ProtocolError) else f"unreadable ({type(exc).__name__})"
            self._reject(channel, protocol.message_id_of(payload), reason)
            return
        with self._lock:
            if len(self._ready) >= self._ready_capacity:
                self.dropped += 1
                return
            self._ready.append(incoming)
        recent.add(incoming.message.id, now)

    def _checked(self, incoming: Incoming) -> Verdict | None:
        """``check``'s verdict on a valid message (None: none); a check that raises lets the
        message through, counted in ``check_failures`` (the servo thread checks it as ever)."""
        if self._check is None:
            return None
        try:
            return self._check(incoming)
        except Exception:  # a goal ``check`` cannot judge (a bug, a model that fails): not the client's fault
            with self._lock:
                self.check_failures += 1
            return None

    # -- the servo thread ---------------------------------------------------------------------
    def take(self, budget: int = TICK_BUDGET) -> list[Incoming]:
        """At most ``budget`` validated messages, oldest first, of which at most one command that
        enters a state (``OperatorCommand.enters_state``: a few ms each, so a burst of them would
        stretch the tick; the next one waits for the next tick, and so do those after it, in
        order). An empty list costs no exception."""
        ready = self._ready
        taken: list[Incoming] = []
        entering = False
        while ready and len(taken) < budget:
            message = ready[0].message
            if isinstance(message, protocol.Command) and COMMANDS[message.op].enters_state:
                if entering:
                    break
                entering = True
            taken.append(ready.popleft())
        return taken
