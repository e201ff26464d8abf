"""The engine's file work: hot-reload checks and saving gains, never on the servo thread.

Validating an edited skill can take many seconds (PyYAML composes a 1 MiB file in about 40 s) and
saving gains re-loads the skill and writes a file. On the servo thread either would stall control;
on another thread of the engine process the pure-Python parsing would still compete with it for
the GIL. So a thread of the engine (:class:`FileWorker`) only watches the file's stamp and queues
jobs, and the work itself runs in a helper process (:class:`HelperProcess`, started on first use,
restarted if it dies). A validated skill comes back pickled and waits in a one-slot mailbox (a
newer edit replaces it) until the servo thread swaps it in between ticks
(:meth:`FileWorker.take_skill`).
"""

from __future__ import annotations

import multiprocessing
import os
import queue
import threading
from collections.abc import Callable
from multiprocessing.connection import Connection
from pathlib import Path
from typing import Any

from wbosc.behaviors.hot_reload import ReloadResult, SkillWatcher
from wbosc.behaviors.loader import check_skill
from wbosc.behaviors.problems import Problem
from wbosc.behaviors.skill import Skill

JOB_CAPACITY = 8
POLL_PERIOD = 0.25  # s between hot-reload checks (the watcher has its own interval too)
HELPER_NICENESS = 10


def _serve(connection: Connection) -> None:
    """The helper process: call what the engine sends until the pipe closes. It runs at a lower
    scheduling priority, so on a busy machine the engine's servo thread keeps its CPU share."""
    os.nice(HELPER_NICENESS)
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

    def __init__(self) -> None:
        self._process: multiprocessing.process.BaseProcess | None = None
        self._connection: Connection | None = None

    def call(self, function: Callable[..., Any], *args: Any) -> Any:
        """``function(*args)`` in the helper; its ValueError is re-raised here, any other failure
        (including the helper dying) as RuntimeError."""
        if self._process is None or not self._process.is_alive():
            self._start()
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

    def _start(self) -> None:
        context = multiprocessing.get_context("spawn")  # never fork a process that runs zenoh threads
        parent, child = context.Pipe()
        self._process = context.Process(target=_serve, args=(child,), name="wbosc-file-helper", daemon=True)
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


def validate_in(helper: HelperProcess) -> Callable[[Path], tuple[Skill | None, list[Problem]]]:
    """A :meth:`SkillWatcher.check` validator that runs :func:`check_skill` in ``helper``."""
    return lambda path: helper.call(check_skill, path)


class FileWorker:
    """A thread for file work: jobs (callables) and, with a watcher, hot-reload checks."""

    def __init__(self, watcher: SkillWatcher | None, on_rejected_edit: Callable[[ReloadResult], None],
                 on_error: Callable[[str], None]) -> None:
        self.watcher = watcher
        self.helper = HelperProcess()
        self._validate = validate_in(self.helper)
        self._on_rejected_edit = on_rejected_edit
        self._on_error = on_error
        self._jobs: queue.Queue[Callable[[], None] | None] = queue.Queue(JOB_CAPACITY)
        self._skill: Skill | None = None
        self._stopping = threading.Event()
        self._thread: threading.Thread | None = None

    def submit(self, job: Callable[[], None]) -> bool:
        """Queue ``job`` (it runs on the worker thread; use :attr:`helper` for heavy work);
        False (not queued) when too many are waiting."""
        try:
            self._jobs.put_nowait(job)
        except queue.Full:
            return False
        return True

    def take_skill(self) -> Skill | None:
        """The validated edit waiting to be swapped in, if any (the servo thread, between ticks)."""
        skill, self._skill = self._skill, None
        return skill

    def start(self) -> None:
        self._thread = threading.Thread(target=self._loop, name="wbosc-file-worker", daemon=True)
        self._thread.start()

    def stop(self) -> None:
        if self._thread is not None:
            self._stopping.set()
            self.helper.close()  # ends a long validation now
            try:
                self._jobs.put_nowait(None)
            except queue.Full:
                pass
            self._thread.join(timeout=10.0)
            self._thread = None

    def _loop(self) -> None:
        while not self._stopping.is_set():
            try:
                job = self._jobs.get(timeout=POLL_PERIOD)
            except queue.Empty:
                job = None
            try:
                if job is not None:
                    job()
                if self.watcher is not None and not self._stopping.is_set():
                    self._check()
            except Exception as exc:  # noqa: BLE001 (a failure in file work must not end hot reload or saving)
                if not self._stopping.is_set():
                    self._on_error(f"file work failed: {exc}")

    def _check(self) -> None:
        found = self.watcher.check(self._validate)  # type: ignore[union-attr]
        if isinstance(found, Skill):
            self._skill = found
        elif found is not None:
            self._on_rejected_edit(found)
