"""The live clients (GUIs, teleop terminals) the engine counts, from their zenoh liveliness tokens.

A token's arrival or departure waits in a ring kept by zenoh outside Python and is counted by a
thread of the engine's own, not by a callback on zenoh's lower-priority runtime threads, which must
never hold the GIL (:mod:`~wbosc.behaviors.live.priority`, :mod:`~wbosc.behaviors.live.queryables`).
At most :data:`MAX_TRACKED_CLIENTS` names are kept, so a client declaring thousands of tokens
cannot grow the engine.
"""

from __future__ import annotations

import threading
from typing import Any

import zenoh

from wbosc.behaviors.live.inbox import DutyCycle, drain

#: Client liveliness tokens tracked.
MAX_TRACKED_CLIENTS = 1000
#: Token changes zenoh keeps while the counting thread is busy (a full ring drops the oldest).
RING_CAPACITY = 256
#: Share of wall time the counting thread may spend, and the burst it may run ahead (s).
COUNT_DUTY, COUNT_BURST = 0.02, 0.005


class LiveClients:
    """The names of the clients whose liveliness tokens under ``key`` are alive."""

    def __init__(self, session: zenoh.Session, key: str) -> None:
        self._names: set[str] = set()
        self._subscriber = session.liveliness().declare_subscriber(key, zenoh.handlers.RingChannel(RING_CAPACITY),
                                                                   history=True)
        self._thread = threading.Thread(target=self._count, name="wbosc-clients", daemon=True)
        self._thread.start()

    def __len__(self) -> int:
        return len(self._names)

    def close(self, timeout: float = 5.0) -> None:
        """Undeclare the subscriber (which ends the thread) and wait for the thread."""
        self._subscriber.undeclare()
        self._thread.join(timeout)

    def _count(self) -> None:
        handler: Any = self._subscriber.handler  # zenoh's ring: recv() raises once undeclared
        drain(handler, lambda sample: self.apply(str(sample.key_expr).rsplit("/", 1)[-1],
                                                 sample.kind == zenoh.SampleKind.PUT),
              DutyCycle(COUNT_DUTY, COUNT_BURST))

    def apply(self, name: str, alive: bool) -> None:
        """A client's token appeared (``alive``) or went away."""
        if not alive:
            self._names.discard(name)
        elif len(self._names) < MAX_TRACKED_CLIENTS:
            self._names.add(name)
