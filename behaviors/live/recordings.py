"""The live engine's recordings (``--record``, the ``record`` command): starting one into the
output folder, finishing it without waiting on the servo thread, answering when it is written.

A recording's file is finished by its writer thread (the last block, the index, the summary and,
for a recording stopped right after it started, the scene meshes still being encoded): the
servo thread hands it over and goes on (measured: a 400 ms servo iteration per toggle when it
waited for the file), and the ``record`` off command is acknowledged once the file is complete.
Until then a new recording is refused, so a flood of ``record`` on/off keeps at most one writer
thread finishing; starts are at least :data:`START_INTERVAL` apart and at most
:data:`MAX_RECORDINGS` a run, so such a flood cannot fill the disk either. The scene geometry a
recording starts with is encoded once, when the engine starts: encoded in the writer thread, its
one long call held the GIL and the servo loop waited ~20 ms at each start.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from pathlib import Path

from wbosc.behaviors.recording.mcap_writer import RECORDING_NAME
from wbosc.behaviors.recording.recorder import RunRecorder, scene_bytes
from wbosc.behaviors.runtime.runner import BehaviorRunner

#: Seconds after a recording starts before another may (a flood of record on/off made 4,261 files,
#: 2.9 GB, in 30 s), and recordings one engine run makes at most: the disk stays bounded.
START_INTERVAL = 2.0
MAX_RECORDINGS = 100


class LiveRecordings:
    """The recording in progress (if any) and those still being written (servo thread only).

    ``answer(message_id, text)`` acknowledges a ``record`` off command once its file is written."""

    def __init__(self, runner: BehaviorRunner, out: Path | None, every: int,
                 answer: Callable[[str, str], None]) -> None:
        self.runner, self.out, self.every = runner, out, every
        self.active: RunRecorder | None = None
        self._answer = answer
        #: the recording stopped and still being written (at most one: ``start`` waits for it) and the
        #: id of the command to answer when it is
        self._finishing: tuple[RunRecorder, str | None] | None = None
        self._started = 0
        self._last_start = -math.inf
        self._scene = scene_bytes(runner)  # encoded once here: in a writer thread it would stall the servo loop

    @property
    def path(self) -> Path | None:
        """The file being recorded into, or None."""
        return self.active.path if self.active is not None else None

    def start(self) -> Path:
        """Record from the next tick on into a new file of the output folder; returns its path.
        Refused (ValueError) while the recording stopped before is still being written."""
        if self.active is not None:
            return self.active.path
        self.answer_finished()
        if self._finishing is not None:
            raise ValueError(f"the last recording ({self._finishing[0].path.name}) is still being written; "
                             "try again in a moment")
        if self._started >= MAX_RECORDINGS:
            raise ValueError(f"this run has made {MAX_RECORDINGS} recordings, the most one run makes: restart the "
                             "engine to record more")
        since = time.monotonic() - self._last_start
        if since < START_INTERVAL:
            raise ValueError(f"a recording started {since:.1f} s ago: wait {START_INTERVAL:g} s between starts")
        runner = self.runner
        folder = self.out or Path("runs") / f"{runner.skill.name}-live-{time.strftime('%Y%m%d-%H%M%S')}"
        folder.mkdir(parents=True, exist_ok=True)
        self._started += 1
        self._last_start = time.monotonic()
        name = RECORDING_NAME if self._started == 1 else f"recording-{self._started}.mcap"
        self.active = RunRecorder(runner, folder / name, every=self.every, skill_text=runner.skill.source,
                                  info={"mode": "live"}, blocking=False, scene=self._scene)
        return self.active.path

    def stop(self, answer: str | None = None) -> Path | None:
        """Hand the recording (if any) to its writer thread to finish; returns its path. The
        command with id ``answer`` is acknowledged once the file is written."""
        recording, self.active = self.active, None
        if recording is None:
            return None
        recording.close(wait=False)
        self._finishing = (recording, answer)  # none was: this one was started only once it was written
        return recording.path

    def answer_finished(self) -> None:
        """Acknowledge the stop whose file is now written, if any (cheap: called every servo
        iteration while a file is being finished)."""
        if self._finishing is None or not self._finishing[0].writer.finished():
            return
        (recording, message_id), self._finishing = self._finishing, None
        if message_id is not None:
            self._answer(message_id, f"recording finished: {recording.path}")

    @property
    def finishing(self) -> bool:
        return self._finishing is not None

    def close(self) -> None:
        """Stop and wait for the file to be written (the engine is closing)."""
        self.stop()
        if self._finishing is not None:
            self._finishing[0].writer.join()
        self.answer_finished()

    def event(self, kind: str, **fields: object) -> None:
        """An operator or engine event into the recording in progress (if any)."""
        if self.active is not None:
            self.active.event(kind, **fields)
