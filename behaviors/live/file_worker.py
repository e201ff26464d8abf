"""The engine's file work: hot-reload checks and saving gains, never on the servo thread.

Validating an edited skill can take many seconds (PyYAML composes a 1 MiB file in about 40 s) and
saving gains re-loads the skill and writes a file. On the servo thread either would stall control;
on another thread of the engine process the pure-Python parsing would still compete with it for
the GIL. So a thread of the engine (:class:`FileWorker`) only watches the file's stamp and queues
jobs, and the work itself runs in a helper process
(:class:`~wbosc.behaviors.live.helper_process.HelperProcess`, started with the engine, restarted if
it dies). The helper is another process: the OS runs it beside the servo thread, on another core
when there is one; it does not hold the engine's GIL. A validated skill comes back pickled and waits in a one-slot mailbox (a
newer edit replaces it) until the servo thread swaps it in between ticks
(:meth:`FileWorker.take_skill`).
"""  # noqa: E501 (docstring: rewrapping would change its text)

from __future__ import annotations

import queue
import threading
from collections.abc import Callable
from pathlib import Path

from wbosc.behaviors.format.loader import check_skill
from wbosc.behaviors.format.skill import Skill
from wbosc.behaviors.live.helper_process import CallAbandoned, HelperProcess
from wbosc.behaviors.runtime.hot_reload import ReloadResult, SkillWatcher, ValidationAbandoned
from wbosc.behaviors.runtime.save_gains import warm_up_helper
from wbosc.controller.problems import Problem

JOB_CAPACITY = 8
POLL_PERIOD = 0.25  # s between hot-reload checks (the watcher has its own interval too)


#: CPU seconds a hot-reload validation may take (measured: a small skill 0.02 s, 0.8 s the first
#: time in a helper; a 200 KB file 5.6 s; the largest the loader reads, 1 MiB, took 10.6 s of wall
#: time): beyond, the edit is refused and the helper stopped.
VALIDATION_BUDGET = 5.0


def validate_in(helper: HelperProcess, watcher: SkillWatcher,
                budget: float = VALIDATION_BUDGET) -> Callable[[Path], tuple[Skill | None, list[Problem]]]:
    """A :meth:`SkillWatcher.check` validator that runs :func:`check_skill` in ``helper``, within
    ``budget`` seconds, and gives up as soon as the file changes again (a newer version replaces a
    stale validation)."""
    def validate(path: Path) -> tuple[Skill | None, list[Problem]]:
        try:
            return helper.call(check_skill, path, budget=budget, abandon=watcher.changed)
        except CallAbandoned as exc:
            raise ValidationAbandoned(str(exc), exc.superseded) from None
    return validate


class FileWorker:
    """A thread for file work: jobs (callables) and, with a watcher, hot-reload checks."""

    def __init__(self, watcher: SkillWatcher | None, on_rejected_edit: Callable[[ReloadResult], None],
                 on_error: Callable[[str], None], validation_budget: float = VALIDATION_BUDGET) -> None:
        self.watcher = watcher
        self.helper = HelperProcess(warm_up_helper)
        self._validate = validate_in(self.helper, watcher, validation_budget) if watcher is not None else None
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
        """Start the helper process (it imports what it needs while the engine starts) and the thread."""
        self.helper.start()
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
            except Exception as exc:  # a failure in file work must not end hot reload or saving
                if not self._stopping.is_set():
                    self._on_error(f"file work failed: {exc}")

    def _check(self) -> None:
        found = self.watcher.check(self._validate)  # type: ignore[union-attr,arg-type]  # a watcher and its validate are set together (the loop checks)
        if isinstance(found, Skill):
            self._skill = found
        elif found is not None:
            self._on_rejected_edit(found)
