"""Hot reload: notice that a running skill's file changed, validate it, swap it in safely.

Two steps, so the slow one can run off the servo thread: :meth:`SkillWatcher.check` looks at the
file's modification time (at most every ``interval`` seconds of wall time) and, on a change,
validates the new text — any thread, it touches no runner; :meth:`SkillWatcher.apply` hands a
validated skill to ``BehaviorRunner.reload`` between ticks (a safe point). :meth:`SkillWatcher.poll`
does both in line (headless runs). An invalid edit never touches the running behavior: the
problems are returned for display and the run goes on.

What is read and what is said about it:

* the skill path must name a regular file; a symbolic link is followed only to a file in the
  skill's own folder (:func:`file_refusal`): a link to ``/etc/passwd`` is refused unread;
* a deleted (or moved away) file is reported once, the run goes on with the version it has;
* a validator may give up (:class:`ValidationAbandoned`): past its time budget the edit is
  refused, and when the file changed again meanwhile the stale validation is dropped and the
  newer version is checked instead;
* the problems reported (:func:`public_problem`) keep positions and our own words but not the
  file's text: a quoted value that is not a short plain name is replaced by ``'…'``;
* goals are checked as on the wire: an edit that adds a goal its task cannot pursue (a CoM goal
  outside the support polygon, a point out of its frame's reach, a gaze the joints cannot turn
  to: the warnings ``wbosc validate`` gives before a run) is refused (:func:`added_goal_problems`);
  the running version's own such warnings (a skill written to show an infeasible reach) are no
  reason to refuse an edit that keeps them.
"""

from __future__ import annotations

import os
import re
import stat
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from wbosc.behaviors.format.loader import check_skill
from wbosc.behaviors.format.skill import Skill
from wbosc.behaviors.runtime.runner import BehaviorRunner
from wbosc.controller.problems import GOAL_OUT_OF_REACH, Problem

Validate = Callable[[Path], tuple["Skill | None", list[Problem]]]


@dataclass
class ReloadResult:
    ok: bool
    message: str  # one line for a notification
    problems: list[str]  # file:line:col lines when the edit was rejected


class ValidationAbandoned(Exception):
    """A validator gave up: ``superseded`` (the file changed again: check the newer version) or
    over its time budget (the edit is refused)."""

    def __init__(self, reason: str, superseded: bool) -> None:
        super().__init__(reason)
        self.superseded = superseded


_QUOTED = re.compile(r"'[^'\n]*'|\"[^\"\n]*\"")
_PLAIN_NAME = re.compile(r"[A-Za-z_$][A-Za-z0-9_.$-]{0,39}")


def added_goal_problems(edited: Skill, running: Skill) -> list[Problem]:
    """The goals ``edited`` has that its tasks cannot pursue and ``running`` has not (compared by
    what they say, not where: an edit moves lines)."""
    known = {p.message for p in running.warnings if p.kind == GOAL_OUT_OF_REACH}
    return [p for p in edited.warnings if p.kind == GOAL_OUT_OF_REACH and p.message not in known]


def public_problem(problem: Problem) -> str:
    """A problem as told to clients: position, severity and our message with every quoted value
    that is not a short plain name (a key, a state, a task type) replaced by ``'…'``, so no text
    of the file travels (a mistaken or hostile file may hold anything)."""
    def redact(match: re.Match[str]) -> str:
        return match.group(0) if _PLAIN_NAME.fullmatch(match.group(0)[1:-1]) else "'…'"

    text = _QUOTED.sub(redact, f"{problem.message}; {problem.hint}" if problem.hint else problem.message)
    return f"{problem.span}: {problem.severity}: {text}"


def file_refusal(path: Path) -> str | None:
    """Why ``path`` may not be read as the skill (None: it may): it must be a regular file, and a
    symbolic link must resolve to one inside the folder the link is in."""
    try:
        if path.is_symlink():
            target = Path(os.path.realpath(path))
            folder = Path(os.path.realpath(path.parent))
            if target.parent != folder and folder not in target.parents:
                return "is a symbolic link out of the skill's folder (it is not read)"
        mode = path.stat().st_mode
    except OSError as exc:
        return f"cannot be read ({exc.strerror or type(exc).__name__})"
    return None if stat.S_ISREG(mode) else "is not a regular file (it is not read)"


class SkillWatcher:
    def __init__(self, path: str | Path, interval: float = 0.5) -> None:
        self.path = Path(path)
        self.interval = interval
        self._stamp = self._read_stamp()
        self._next_check = 0.0

    def _read_stamp(self) -> tuple[int, ...] | None:
        """What identifies a version of the file: the link itself (a swapped symlink is a change)
        and what it names; None when there is no file."""
        try:
            link, target = self.path.lstat(), self.path.stat()
        except OSError:
            return None
        return link.st_ino, link.st_mtime_ns, target.st_ino, target.st_mtime_ns, target.st_size

    def changed(self) -> bool:
        """Whether the file is no longer the version last looked at (a validator's reason to give up)."""
        return self._read_stamp() != self._stamp

    def check(self, validate: Validate = check_skill) -> Skill | ReloadResult | None:
        """None when nothing changed; the validated skill to apply; or why the edit was rejected
        (a deleted file, a file that may not be read, problems, a validation over its budget).

        ``validate`` checks the file (by default :func:`~wbosc.behaviors.format.loader.check_skill` here;
        the live engine runs it in a helper process, within a time budget)."""
        now = time.monotonic()
        if now < self._next_check:
            return None
        self._next_check = now + self.interval
        stamp = self._read_stamp()
        if stamp == self._stamp:
            return None
        self._stamp = stamp
        name = self.path.name
        if stamp is None:
            return ReloadResult(False, f"{name}: the skill file is gone (deleted or moved); still running the "
                                       "previous version (write the file again to reload)", [])
        refusal = file_refusal(self.path)
        if refusal is not None:
            return ReloadResult(False, f"{name} {refusal}; still running the previous version", [])
        try:
            skill, problems = validate(self.path)
        except ValidationAbandoned as exc:
            if exc.superseded:  # a newer version: checked at the next call, not after this stale one
                self._next_check = 0.0
                return None
            return ReloadResult(False, f"{name}: edit rejected ({exc}); still running the previous version", [])
        if skill is None:
            lines = [public_problem(p) for p in problems if p.severity == "error"]
            return ReloadResult(False, f"{name}: edit rejected ({len(lines)} problem(s)); "
                                       "still running the previous version", lines)
        return skill

    def apply(self, runner: BehaviorRunner, skill: Skill) -> ReloadResult:
        """Swap a skill from :meth:`check` into ``runner`` (between ticks), unless it adds goals
        the robot cannot pursue (:func:`added_goal_problems`)."""
        added = added_goal_problems(skill, runner.skill)
        if added:
            return ReloadResult(False, f"{self.path.name}: edit rejected ({len(added)} goal(s) the robot cannot "
                                       "pursue, refused as a live goal would be); still running the previous version",
                                [public_problem(p) for p in added])
        try:
            message = runner.reload(skill)
        except ValueError as exc:
            return ReloadResult(False, f"{self.path.name}: {exc}", [])
        except Exception as exc:  # an edit must not end the servo loop; the running version is untouched
            return ReloadResult(False, f"{self.path.name}: reload failed (internal error {type(exc).__name__}: {exc}); "
                                       "still running the previous version", [])
        return ReloadResult(True, f"{self.path.name}: {message}", [])

    def poll(self, runner: BehaviorRunner) -> ReloadResult | None:
        """:meth:`check`, then :meth:`apply` a valid edit; None when nothing changed."""
        found = self.check()
        return self.apply(runner, found) if isinstance(found, Skill) else found
