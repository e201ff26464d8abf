"""The engine's queryables (``scene``, ``skill``) answered on threads of its own, at a bounded rate.

zenoh's runtime threads run below the servo thread's priority (:mod:`~wbosc.behaviors.live.priority`),
so they must never run Python: one holding the GIL while the OS does not schedule it keeps the
servo thread waiting. A queryable declared with a Python callback runs Python on them for every
query, and a CI run's 30 s flood of scene queries (each answered with the 1.36 MB scene) froze the
servo loop that way: 208 loop iterations of a second or more, the longest 20.4 s of which the servo
thread spent 4.2 ms on the CPU.

Here each queryable hands its queries to a ring of :data:`RING_CAPACITY` kept by zenoh outside
Python (a full ring drops its oldest query, which zenoh then ends without a reply), and a thread
per queryable answers them, at the servo thread's priority like the inbox's parsers. It sends at
most ``rate`` full answers a second (a token bucket, bursts of as many); every other query gets at
once an error reply (:func:`~wbosc.behaviors.live.protocol.busy_reply`: what is limited and when
to ask again), and the thread spends at most an :data:`ANSWER_DUTY` share of wall time. A flood of
queries therefore costs the engine a bounded share of one core and a bounded bandwidth, and a GUI
connecting during one still gets its answer by asking again
(:meth:`wbosc.gui.engine_link.EngineLink.query`). Answers, busy replies and failed replies are
counted (``queries`` in telemetry).
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from typing import Any

import zenoh

from wbosc.behaviors.live import protocol
from wbosc.behaviors.live.inbox import DutyCycle, drain
from wbosc.behaviors.live.outbox import TokenBucket

#: Queries zenoh keeps per queryable while its thread is busy.
RING_CAPACITY = 64
#: Share of wall time each answering thread may spend, and the burst it may run ahead (s).
ANSWER_DUTY, ANSWER_BURST = 0.05, 0.01


class RateLimitedQueryable:
    """One queryable: ``answer()`` (the current payload) sent to at most ``rate`` queries a second."""

    def __init__(self, session: zenoh.Session, key: str, answer: Callable[[], bytes], rate: float) -> None:
        self.key, self._answer, self.rate = key, answer, rate
        self._bucket = TokenBucket(rate)
        self.answered = 0  # queries sent the full answer
        self.busy = 0  # queries told to ask again (over the rate)
        self.failed = 0  # replies zenoh refused (a query that went away, a closing session)
        self._queryable = session.declare_queryable(key, zenoh.handlers.RingChannel(RING_CAPACITY))
        self._thread = threading.Thread(target=self._serve, name=f"wbosc-query-{key.rsplit('/', 1)[-1]}",
                                        daemon=True)
        self._thread.start()

    def counts(self) -> dict[str, int]:
        return {"answered": self.answered, "busy": self.busy, "failed": self.failed}

    def close(self, timeout: float = 5.0) -> None:
        """Undeclare the queryable (which ends the thread) and wait for the thread."""
        self._queryable.undeclare()
        self._thread.join(timeout)

    def _serve(self) -> None:
        handler: Any = self._queryable.handler  # zenoh's ring: recv() raises once undeclared
        drain(handler, self._reply, DutyCycle(ANSWER_DUTY, ANSWER_BURST))

    def _reply(self, query: zenoh.Query) -> None:
        try:
            if self._bucket.take():
                query.reply(self.key, self._answer())
                self.answered += 1
            else:
                query.reply_err(protocol.busy_reply(self.key, self.rate))
                self.busy += 1
        except Exception:  # zenoh refused the reply: the querier is gone, the session closing
            self.failed += 1
        finally:
            query.drop()  # the final reply now, not when the garbage collector gets to it
