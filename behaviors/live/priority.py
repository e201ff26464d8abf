"""Scheduling priority of the engine's threads: zenoh's runtime below the servo thread.

On Linux a nice value belongs to a thread, and threads inherit it from the thread that creates
them. zenoh's own runtime threads (network, RX/TX: native code that never takes the GIL, since
client samples, queries and liveliness changes wait in ring channels for the engine's own threads:
:mod:`~wbosc.behaviors.live.inbox`, :mod:`~wbosc.behaviors.live.queryables`,
:mod:`~wbosc.behaviors.live.clients`) run :data:`SERVICE_NICENESS` lower than the servo thread, so
on a busy machine a flood of client messages slows zenoh's receiving (and backs the sender up over
TCP) before it slows control (the hostile-flood test on 2 cores, simulated/wall time during the
flood: 0.27-0.55 at nice +5, 0.58-0.61 at +19, 0.69-0.92 at +10, all with a shared 5 % parse
budget tried then; 0.61-0.77 at +10 with the per-channel 10 % budget kept; runs at different
times, the machine's load moved between them). +10, not +19: zenoh's runtime also carries
telemetry and the session's keep-alives, which a loaded machine might starve at +19. (+19 was
suspected when a GUI command never reached the engine in a CI run; that was later traced to the
GUI, which sent a stale value: ``wbosc.gui.edit_guard``. Starvation at +19 was never measured.) No
privilege is needed: a thread may always lower its own priority.

The engine's Python threads (parsers, outbox, file worker) keep the servo thread's priority on
purpose: they hold the GIL the servo thread needs, and a low-priority holder that the OS does not
schedule keeps the servo thread waiting (a priority inversion; measured under a fuzzing flood with
a competing process on 2 cores: worst gaps between ticks of 58-96 ms with them lowered, 14-34 ms
without). Their share of CPU is bounded by their own duty cycles and rates instead. The file
helper is another process (no GIL in common) and lowers itself.
"""

from __future__ import annotations

import os
import threading
from collections.abc import Callable
from typing import TypeVar

SERVICE_NICENESS = 10

T = TypeVar("T")


def lower_this_thread() -> None:
    """Lower the calling thread's priority by :data:`SERVICE_NICENESS` (threads it starts inherit it)."""
    os.nice(SERVICE_NICENESS)


def call_at_lower_priority(function: Callable[[], T]) -> T:
    """``function()`` on a short-lived thread of lower priority, so the threads it creates (e.g.
    zenoh's runtime, created by the first ``zenoh.open``) keep that priority."""
    result: list[T] = []
    failure: list[BaseException] = []

    def run() -> None:
        lower_this_thread()
        try:
            result.append(function())
        except BaseException as exc:  # re-raised in the caller
            failure.append(exc)

    thread = threading.Thread(target=run, name="wbosc-lower-priority")
    thread.start()
    thread.join()
    if failure:
        raise failure[0]
    return result[0]
