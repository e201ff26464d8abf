"""Publications off the servo thread: telemetry and events encoded and put by a thread of their own.

The servo thread (and the parser and worker threads) only hand over plain messages; the outbox
thread encodes them (:func:`wbosc.behaviors.live.protocol.encode`) and puts them on publishers
declared with drop congestion control. A stalled or stopped subscriber therefore costs the engine
dropped samples, never a blocked tick (zenoh's ``BLOCK`` would wait for it). Telemetry keeps only
the newest snapshot (an older one waiting is replaced); events wait in a bounded queue and the
excess is dropped and counted, as are events beyond :data:`EVENT_RATE` per second of each class:
rejections (a flood of bad inputs is answered at that rate; each is still counted as rejected)
and everything else (acknowledgements, state changes, errors), so that a flood of rejections
never costs an operator the answer to a good command sent just after it.
"""

from __future__ import annotations

import threading
import time
from collections import deque
from collections.abc import Callable
from typing import Any

from wbosc.behaviors.live import protocol

EVENT_CAPACITY = 512
#: Events published per second at most (a burst of as many): answers to a flood are counted, not sent.
EVENT_RATE = 500.0

Put = Callable[[bytes], None]


class TokenBucket:
    """At most ``rate`` takes per second, in bursts of at most ``rate``."""

    def __init__(self, rate: float) -> None:
        self._rate = rate
        self._tokens, self._refilled = rate, time.monotonic()

    def take(self) -> bool:
        """One token if there is one (True), else False."""
        now = time.monotonic()
        self._tokens = min(self._rate, self._tokens + (now - self._refilled) * self._rate)
        self._refilled = now
        if self._tokens < 1.0:
            return False
        self._tokens -= 1.0
        return True


class Outbox:
    """Hands messages from any thread to one publishing thread; never blocks the caller."""

    def __init__(self, put_telemetry: Put, put_event: Put, event_capacity: int = EVENT_CAPACITY) -> None:
        self._put_telemetry, self._put_event = put_telemetry, put_event
        self._telemetry: dict[str, Any] | None = None
        self._events: deque[dict[str, Any]] = deque()
        self._capacity = event_capacity
        self._wake = threading.Event()
        self._stopping = threading.Event()
        self._lock = threading.Lock()
        self._rejections, self._others = TokenBucket(EVENT_RATE), TokenBucket(EVENT_RATE)
        self.dropped = 0  # events dropped because the queue was full
        self.failed = 0  # messages that could not be encoded or put
        self._thread: threading.Thread | None = None

    def telemetry(self, message: dict[str, Any]) -> None:
        """Publish ``message`` as the newest telemetry (replacing one not yet sent)."""
        self._telemetry = message
        self._wake.set()

    def event(self, message: dict[str, Any]) -> None:
        """Queue an EVENT for publication, or drop and count it when the queue is full or its
        class (rejections, the rest) is over its rate."""
        with self._lock:
            bucket = self._rejections if message.get("kind") == "rejected" else self._others
            if len(self._events) >= self._capacity or not bucket.take():
                self.dropped += 1
                return
            self._events.append(message)
        self._wake.set()

    def start(self) -> None:
        self._thread = threading.Thread(target=self._loop, name="wbosc-outbox", daemon=True)
        self._thread.start()

    def stop(self) -> None:
        """Publish what is queued, then stop the thread."""
        if self._thread is not None:
            self._stopping.set()
            self._wake.set()
            self._thread.join(timeout=5.0)
            self._thread = None

    def _loop(self) -> None:
        while True:
            self._wake.wait()
            self._wake.clear()
            self._flush()
            if self._stopping.is_set():
                self._flush()
                return

    def _flush(self) -> None:
        while self._events:
            with self._lock:
                message = self._events.popleft()
            self._send(self._put_event, message)
        telemetry, self._telemetry = self._telemetry, None
        if telemetry is not None:
            self._send(self._put_telemetry, telemetry)

    def _send(self, put: Put, message: dict[str, Any]) -> None:
        try:
            payload = protocol.encode(message)
        except protocol.ProtocolError as exc:  # e.g. a non-finite estimate: say so, keep serving
            self.failed += 1
            payload = protocol.encode(protocol.event("error", None, f"message not sent: {exc}"))
            put = self._put_event
        try:
            put(payload)
        except Exception:  # a closed session at shutdown: nothing left to tell
            self.failed += 1
