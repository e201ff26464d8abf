"""A helper process for slow work the engine must not do on its own threads (it would hold the GIL).

:class:`HelperProcess` starts a ``spawn``-ed child on first use (never a fork of a process that runs
zenoh threads), sends it a module-level function and picklable arguments, and waits for the
result. A ValueError in the child is re-raised in the caller; any other failure, including the
child dying, is a RuntimeError, and the next call starts a new child. The child can warm up
(import what it will need) as soon as it starts. It lowers its own scheduling priority
(:mod:`wbosc.behaviors.live.priority`): holding no lock the servo thread needs, its work (a slow
YAML parse) then competes with control only for a core, and yields it.
"""

from __future__ import annotations

import math
import multiprocessing
import os
import time
from collections.abc import Callable
from multiprocessing.connection import Connection
from typing import Any

from wbosc.behaviors.live.priority import lower_this_thread

#: Seconds between two looks at whether a call should be abandoned.
ABANDON_POLL = 0.1
#: A call's budget is CPU time of the child (it runs at a lower priority: on a loaded machine its
#: wall time says little about the work); wall time may reach this many budgets before giving up.
WALL_PER_BUDGET = 20.0


def cpu_seconds(pid: int) -> float | None:
    """User plus system CPU seconds of process ``pid`` (Linux ``/proc``); None where unavailable."""
    try:
        with open(f"/proc/{pid}/stat") as stat:
            fields = stat.read().rsplit(")", 1)[1].split()
        return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")
    except (OSError, ValueError, IndexError):
        return None


class CallAbandoned(RuntimeError):
    """The caller gave up on a call (over its ``budget``, or ``abandon()`` said so); the child
    doing it was stopped. ``superseded``: it was ``abandon()`` (the work is stale), not the budget."""

    def __init__(self, reason: str, superseded: bool) -> None:
        super().__init__(reason)
        self.superseded = superseded


def _spent(pid: int | None, budget: float | None) -> Callable[[], float]:
    """Seconds of a budget spent from now on: the child's CPU time (or wall time over
    :data:`WALL_PER_BUDGET` if more), wall time where CPU time cannot be read; no budget: none."""
    if budget is None:
        return lambda: -math.inf
    wall = time.monotonic()
    cpu = cpu_seconds(pid) if pid is not None else None
    if cpu is None:
        return lambda: time.monotonic() - wall

    def spent() -> float:
        now = cpu_seconds(pid)  # type: ignore[arg-type]  # cpu was read, so pid is set
        return max(now - cpu if now is not None else 0.0, (time.monotonic() - wall) / WALL_PER_BUDGET)
    return spent


def _serve(connection: Connection, warm_up: Callable[[], object] | None) -> None:
    """The helper process: lower its priority, warm up (imports), then call what the engine sends
    until the pipe closes."""
    lower_this_thread()
    if warm_up is not None:
        warm_up()
    while True:
        try:
            function, args = connection.recv()
        except (EOFError, OSError):
            return
        connection.send(("started", None))  # the caller's time budget counts from here, not the warm-up
        try:
            result: tuple[str, Any] = ("ok", function(*args))
        except Exception as exc:  # reported to the engine, which carries on
            result = ("error", exc if isinstance(exc, ValueError) else RuntimeError(f"{type(exc).__name__}: {exc}"))
        connection.send(result)


class HelperProcess:
    """A persistent child process that runs module-level functions on picklable arguments."""

    def __init__(self, warm_up: Callable[[], object] | None = None) -> None:
        self._warm_up = warm_up
        self._process: multiprocessing.process.BaseProcess | None = None
        self._connection: Connection | None = None

    def call(self, function: Callable[..., Any], *args: Any, budget: float | None = None,
             abandon: Callable[[], bool] | None = None) -> Any:
        """``function(*args)`` in the helper; its ValueError is re-raised here, any other failure
        (including the helper dying) as RuntimeError. With a ``budget`` (CPU seconds of the
        child from when it starts the call, or wall seconds where the CPU time cannot be read;
        at most :data:`WALL_PER_BUDGET` budgets of wall time) or an ``abandon`` test (looked at
        every :data:`ABANDON_POLL` s), the call gives up when either says so: the child is stopped
        (the next call starts another) and :class:`CallAbandoned` raised."""
        if self._process is None or not self._process.is_alive():
            self.start()
        connection = self._connection
        assert connection is not None
        pid = self._process.pid if self._process is not None else None
        spent = _spent(pid, None)  # nothing until the child starts the call (it may be warming up)
        try:
            connection.send((function, args))
            while True:
                while (budget is not None or abandon is not None) and not connection.poll(ABANDON_POLL):
                    superseded = abandon is not None and abandon()
                    if superseded or (budget is not None and spent() > budget):
                        self.close()
                        raise CallAbandoned("superseded" if superseded else f"it took more than {budget:g} s",
                                            superseded)
                status, value = connection.recv()
                if status != "started":
                    break
                spent = _spent(pid, budget)
        except (EOFError, OSError) as exc:
            self.close()
            raise RuntimeError(f"the file helper process died ({type(exc).__name__})") from None
        if status == "error":
            raise value
        return value

    def start(self) -> None:
        """Start the child now (it warms up while the caller goes on); :meth:`call` starts it too."""
        self.close()
        context = multiprocessing.get_context("spawn")  # never fork a process that runs zenoh threads
        parent, child = context.Pipe()
        self._process = context.Process(target=_serve, args=(child, self._warm_up),
                                        name="wbosc-file-helper", daemon=True)
        self._process.start()
        child.close()
        self._connection = parent

    def close(self) -> None:
        if self._connection is not None:
            self._connection.close()
            self._connection = None
        if self._process is not None:
            self._process.terminate()
            self._process.join(timeout=5.0)
            self._process = None
