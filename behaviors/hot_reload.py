"""Hot reload: notice that a running skill's file changed, validate it, swap it in safely.

``SkillWatcher.poll(runner)`` is called between ticks (a safe point). It checks the file's
modification time at most every ``interval`` seconds of wall time; on a change it validates the
new text and, only if it is valid, hands it to ``BehaviorRunner.reload``. An invalid edit never
touches the running behavior: the problems are returned for display and the run goes on.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

from wbosc.behaviors.loader import check_skill
from wbosc.behaviors.runner import BehaviorRunner


@dataclass
class ReloadResult:
    ok: bool
    message: str  # one line for a notification
    problems: list[str]  # file:line:col lines when the edit was rejected


class SkillWatcher:
    def __init__(self, path: str | Path, interval: float = 0.5) -> None:
        self.path = Path(path)
        self.interval = interval
        self._stamp = self._read_stamp()
        self._next_check = 0.0

    def _read_stamp(self) -> tuple[int, int] | None:
        try:
            stat = self.path.stat()
        except OSError:
            return None
        return stat.st_mtime_ns, stat.st_size

    def poll(self, runner: BehaviorRunner) -> ReloadResult | None:
        """None when nothing changed; otherwise what the reload did."""
        now = time.monotonic()
        if now < self._next_check:
            return None
        self._next_check = now + self.interval
        stamp = self._read_stamp()
        if stamp == self._stamp or stamp is None:
            return None
        self._stamp = stamp
        skill, problems = check_skill(self.path)
        if skill is None:
            lines = [str(p) for p in problems if p.severity == "error"]
            return ReloadResult(False, f"{self.path.name}: edit rejected ({len(lines)} problem(s)); still running the previous version", lines)
        try:
            message = runner.reload(skill)
        except ValueError as exc:
            return ReloadResult(False, f"{self.path.name}: {exc}", [])
        return ReloadResult(True, f"{self.path.name}: {message}", [])
