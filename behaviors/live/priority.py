"""Scheduling priority of the engine's threads: the servo thread first.

On Linux a nice value belongs to a thread, and threads inherit it from the thread that creates
them. The servo thread keeps the process's priority; every thread that serves clients — zenoh's
own runtime threads (network, RX/TX), the parser threads, the outbox, the file worker — runs
:data:`SERVICE_NICENESS` lower. On a busy machine a flood of client
messages then slows zenoh's receiving (and backs the sender up over TCP) before it slows control.
No privilege is needed: a thread may always lower its own priority.
"""

from __future__ import annotations

import os
import threading
from collections.abc import Callable
from typing import TypeVar

SERVICE_NICENESS = 5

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
        except BaseException as exc:  # noqa: BLE001 (re-raised in the caller)
            failure.append(exc)

    thread = threading.Thread(target=run, name="wbosc-lower-priority")
    thread.start()
    thread.join()
    if failure:
        raise failure[0]
    return result[0]
