"""What an experiment reports: its measured figures, the targets they are checked against, and
the seed's own result next to them."""

from __future__ import annotations

import math
import operator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

_OPERATORS = {"<": operator.lt, "<=": operator.le, ">": operator.gt, ">=": operator.ge, "==": operator.eq}


@dataclass(frozen=True)
class Target:
    """One pass/fail check of a figure: ``figures[figure] <op> bound``.

    ``bound`` is a number, a bool, or the name of another figure (``"safety_distance_m"``). A
    figure that is missing, None or NaN never meets its target."""

    figure: str
    op: str
    bound: float | bool | str

    def __post_init__(self) -> None:
        if self.op not in _OPERATORS:
            raise ValueError(f"unknown comparison {self.op!r}")

    def bound_value(self, figures: dict[str, Any]) -> Any:
        return lookup(figures, self.bound) if isinstance(self.bound, str) else self.bound

    def holds(self, figures: dict[str, Any]) -> bool:
        value, bound = lookup(figures, self.figure), self.bound_value(figures)
        if value is None or bound is None or _is_nan(value) or _is_nan(bound):
            return False
        return bool(_OPERATORS[self.op](value, bound))

    def describe(self) -> str:
        bound = self.bound if isinstance(self.bound, str) else format_value(self.bound)
        return f"{self.figure} {self.op} {bound}"


def lookup(figures: dict[str, Any], key: str) -> Any:
    """A figure by name; ``"a.b"`` reads the nested figure ``b`` of group ``a``."""
    value: Any = figures
    for part in key.split("."):
        if not isinstance(value, dict) or part not in value:
            return None
        value = value[part]
    return value


def _is_nan(value: Any) -> bool:
    return isinstance(value, float) and math.isnan(value)


def format_value(value: Any) -> str:
    if isinstance(value, bool) or value is None:
        return str(value).lower() if isinstance(value, bool) else "n/a"
    if isinstance(value, float):
        return f"{value:.4g}"
    return str(value)


@dataclass
class ExperimentResult:
    """The outcome of one experiment.

    ``figures`` are measured on the plant (MuJoCo) unless their name says otherwise; ``summary``
    is the one-line result shown in the report's table; ``plots`` are files under ``out``.
    ``available`` False: the experiment could not run here (``reason`` says why); it never passes.
    ``error``: the run broke (an internal error); it never passes either.
    """

    name: str
    figures: dict[str, Any]
    targets: list[Target]
    summary: str
    out: Path
    plots: list[Path] = field(default_factory=list)
    available: bool = True
    reason: str = ""
    error: str = ""

    @property
    def failed_targets(self) -> list[Target]:
        return [t for t in self.targets if not t.holds(self.figures)]

    @property
    def passed(self) -> bool:
        return self.available and not self.error and not self.failed_targets

    def as_json(self) -> dict[str, Any]:
        """``passed`` plus the figures (``available``/``reason`` when it could not run)."""
        data: dict[str, Any] = {"passed": self.passed}
        if not self.available:
            data.update(available=False, reason=self.reason)
        if self.error:
            data["error"] = self.error
        data.update(self.figures)
        data["targets"] = {t.describe(): t.holds(self.figures) for t in self.targets}
        return data
