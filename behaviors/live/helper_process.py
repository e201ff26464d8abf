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

import multiprocessing
from collections.abc import Callable
from multiprocessing.connection import Connection
from typing import Any

from wbosc.behaviors.live.priority import lower_this_thread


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
        try:
            result: tuple[str, Any] = ("ok", function(*args))
        except Exception as exc:  # noqa: BLE001 (reported to the engine, which carries on)
            result = ("error", exc if isinstance(exc, ValueError) else RuntimeError(f"{type(exc).__name__}: {exc}"))
        connection.send(result)


class HelperProcess:
    """A persistent child process that runs module-level functions on picklable arguments."""

    def __init__(self, warm_up: Callable[[], object] | None = None) -> None:
        self._warm_up = warm_up
        self._process: multiprocessing.process.BaseProcess | None = None
        self._connection: Connection | None = None

    def call(self, function: Callable[..., Any], *args: Any) -> Any:
        """``function(*args)`` in the helper; its ValueError is re-raised here, any other failure
        (including the helper dying) as RuntimeError."""
        if self._process is None or not self._process.is_alive():
            self.start()
        assert self._connection is not None
        try:
            self._connection.send((function, args))
            status, value = self._connection.recv()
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
