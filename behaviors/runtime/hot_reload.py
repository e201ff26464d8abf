"""Hot reload: notice that a running skill's file changed, validate it, swap it in safely.

Two steps, so the slow one can run off the servo thread: :meth:`SkillWatcher.check` looks at the
file's modification time (at most every ``interval`` seconds of wall time) and, on a change,
validates the new text — any thread, it touches no runner; :meth:`SkillWatcher.apply` hands a
validated skill to ``BehaviorRunner.reload`` between ticks (a safe point). :meth:`SkillWatcher.poll`
does both in line (headless runs). An invalid edit never touches the running behavior: the
problems are returned for display and the run goes on.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from wbosc.behaviors.format.loader import check_skill
from wbosc.behaviors.format.skill import Skill
from wbosc.behaviors.runtime.runner import BehaviorRunner
from wbosc.controller.problems import Problem

Validate = Callable[[Path], tuple["Skill | None", list[Problem]]]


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

    def check(self, validate: Validate = check_skill) -> Skill | ReloadResult | None:
        """None when nothing changed; the validated skill to apply; or why the edit was rejected.

        ``validate`` checks the file (by default :func:`~wbosc.behaviors.format.loader.check_skill` here;
        the live engine runs it in a helper process)."""
        now = time.monotonic()
        if now < self._next_check:
            return None
        self._next_check = now + self.interval
        stamp = self._read_stamp()
        if stamp == self._stamp or stamp is None:
            return None
        self._stamp = stamp
        skill, problems = validate(self.path)
        if skill is None:
            lines = [str(p) for p in problems if p.severity == "error"]
            return ReloadResult(False, f"{self.path.name}: edit rejected ({len(lines)} problem(s)); still running the previous version", lines)
        return skill

    def apply(self, runner: BehaviorRunner, skill: Skill) -> ReloadResult:
        """Swap a skill from :meth:`check` into ``runner`` (between ticks)."""
        try:
            message = runner.reload(skill)
        except ValueError as exc:
            return ReloadResult(False, f"{self.path.name}: {exc}", [])
        except Exception as exc:  # noqa: BLE001 (an edit must not end the servo loop; the running version is untouched)
            return ReloadResult(False, f"{self.path.name}: reload failed (internal error {type(exc).__name__}: {exc}); "
                                       "still running the previous version", [])
        return ReloadResult(True, f"{self.path.name}: {message}", [])

    def poll(self, runner: BehaviorRunner) -> ReloadResult | None:
        """:meth:`check`, then :meth:`apply` a valid edit; None when nothing changed."""
        found = self.check()
        return self.apply(runner, found) if isinstance(found, Skill) else found
