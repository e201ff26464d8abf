"""Source positions and the problems (errors, warnings) reported against them, for every file
wbosc reads (skills and robot descriptions).

Every problem names a place in a file as ``file:line:col`` (1-based, like compilers and editors)
so that ``wbosc validate`` output is clickable in editors and CI logs.
"""

from __future__ import annotations

import difflib
from collections.abc import Iterable
from dataclasses import dataclass, field


@dataclass(frozen=True)
class Span:
    """Where a YAML node lives: start and end, 1-based line and column (end is exclusive)."""

    file: str
    line: int
    col: int
    end_line: int = 0
    end_col: int = 0

    def __str__(self) -> str:
        return f"{self.file}:{self.line}:{self.col}"


#: A goal its task cannot pursue from the robot (out of reach, a CoM outside the support polygon, a
#: gaze the joints cannot turn to): a warning before a run, a refusal on a live edit.
GOAL_OUT_OF_REACH = "goal out of reach"


@dataclass(frozen=True)
class Problem:
    """One finding. ``severity`` is ``"error"`` (the skill cannot run) or ``"warning"``; ``kind``
    names a class of findings others act on (:data:`GOAL_OUT_OF_REACH`), "" for the rest."""

    span: Span
    message: str
    severity: str = "error"
    hint: str = ""
    kind: str = ""

    def __str__(self) -> str:
        text = f"{self.span}: {self.severity}: {self.message}"
        return f"{text}; {self.hint}" if self.hint else text


@dataclass
class Problems:
    """Collector used while loading: validation goes on after the first problem."""

    items: list[Problem] = field(default_factory=list)

    def error(self, span: Span, message: str, hint: str = "") -> None:
        self.items.append(Problem(span, message, "error", hint))

    def warning(self, span: Span, message: str, hint: str = "", kind: str = "") -> None:
        self.items.append(Problem(span, message, "warning", hint, kind))

    @property
    def errors(self) -> list[Problem]:
        return [p for p in self.items if p.severity == "error"]

    @property
    def warnings(self) -> list[Problem]:
        return [p for p in self.items if p.severity == "warning"]

    def sorted(self) -> list[Problem]:
        """Problems in file order, duplicates removed (merged states can repeat a finding)."""
        unique = list(dict.fromkeys(self.items))
        return sorted(unique, key=lambda p: (p.span.file, p.span.line, p.span.col))


class RankedNames(tuple):
    """Candidate names in groups, the first group preferred: a suggestion comes from the first
    group that has a close name (a robot's named frames before its URDF links, so that
    ``left_hand_link`` suggests the frame ``left_hand``, not the link ``left_knee_link``)."""

    groups: tuple[tuple[str, ...], ...]

    def __new__(cls, *groups: Iterable[str]) -> RankedNames:
        ranked = tuple(tuple(group) for group in groups)
        names = super().__new__(cls, dict.fromkeys(name for group in ranked for name in group))
        names.groups = ranked
        return names


def did_you_mean(word: str, candidates: Iterable[str]) -> str:
    """``"did you mean 'x'?"`` for the closest candidate (of the first group of :class:`RankedNames`
    that has one), or ``""`` when nothing is close."""
    for group in getattr(candidates, "groups", None) or (candidates,):
        close = difflib.get_close_matches(str(word), sorted(set(group)), n=1, cutoff=0.6)
        if close:
            return f"did you mean '{close[0]}'?"
    return ""


def one_of(candidates: Iterable[str], limit: int = 12) -> str:
    """``"expected one of: a, b, c"`` (truncated for long lists)."""
    names = sorted(set(candidates))
    shown = ", ".join(names[:limit]) + (", ..." if len(names) > limit else "")
    return f"expected one of: {shown}" if names else "none are defined"


def unknown_name_hint(word: str, candidates: Iterable[str]) -> str:
    """did-you-mean when something is close, else the list of valid names."""
    candidates = candidates if isinstance(candidates, RankedNames) else list(candidates)
    return did_you_mean(word, candidates) or one_of(candidates)
