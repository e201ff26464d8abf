"""A run's expectations checked against its metrics: what was measured, whether it passed, by how much.

:func:`evaluate` takes the :class:`~wbosc.behaviors.format.expectations.Expectation` s of a skill
(its ``expect:`` block) and the metrics of a finished run (what ``metrics.json`` holds) and gives
one :class:`Outcome` per expectation. ``metrics.json`` gets them as ``expectations``
(:meth:`Outcome.as_dict`), the run's summary line names the failed ones (:func:`failure_summary`),
and the exit code says a run met its figures but not its expectations
(:data:`~wbosc.behaviors.headless.run.EXIT_EXPECTATION_FAILED`). Pure functions of the metrics: a
sweep or a test checks a finished run's metrics the same way.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from typing import TypeGuard, cast

from wbosc.behaviors.format.expectations import (
    AT_LEAST,
    AT_MOST,
    ENTERED,
    EQUAL,
    NOT_ENTERED,
    NOT_EQUAL,
    Expectation,
)

#: What :func:`measure` gives for a figure that ``metrics.json`` does not have (e.g. a contact never
#: active in the run).
MISSING = None


@dataclass(frozen=True)
class Outcome:
    """One expectation checked: the value ``measured`` in the run and whether it ``passed``."""

    expectation: Expectation
    measured: object
    passed: bool

    def as_dict(self) -> dict[str, object]:
        """The entry of ``metrics.json``'s ``expectations`` list."""
        e = self.expectation
        return {"expectation": str(e), "key": e.key, "figure": ".".join(map(str, e.figure)), "relation": e.relation,
                "bound": e.bound, "measured": self.measured, "passed": self.passed, "verdict": self.verdict(),
                "location": e.location}

    def describe(self) -> str:
        """``tasks.com.err_max = 0.0031, over 0.002 by 0.0011 (55 %) (stand.yaml:80)``, or for a pass
        the expectation and its value."""
        return f"{self.expectation} {self.verdict()} ({self.expectation.location})"

    def verdict(self) -> str:
        """What was measured against the bound, and by how much it missed."""
        e, measured = self.expectation, self.measured
        if e.relation in (ENTERED, NOT_ENTERED):
            if measured is None:
                return "never entered" if e.relation == ENTERED else "(never entered)"
            late = f", {measured - e.bound:.3g} s late" if e.bound is not None and measured > e.bound else ""  # type: ignore[operator]  # entry times, bound in s
            return f"entered at {measured:.3f} s{late}"
        if measured is MISSING and e.relation in (AT_MOST, AT_LEAST):
            return "not measured: the run has no such figure (never active?)"
        if e.relation in (AT_MOST, AT_LEAST) and not self.passed:
            excess = abs(measured - e.bound)  # type: ignore[operator]  # numbers for at_most / at_least
            share = f" ({100 * excess / abs(e.bound):.0f} %)" if e.bound else ""  # type: ignore[arg-type]  # a number
            return f"measured {_text(measured)}, {'over' if e.relation == AT_MOST else 'under'} by {excess:.3g}{share}"
        return f"measured {_text(measured)}"


def measure(metrics: Mapping[str, object], expectation: Expectation) -> object:
    """The figure ``expectation`` checks, from ``metrics``: the value at its path (a list counts
    its entries), or for a state the time it was first entered (None: never); :data:`MISSING`
    when the path is not there."""
    if expectation.relation in (ENTERED, NOT_ENTERED):
        name = expectation.figure[-1]
        times = [s["t_enter"] for s in cast("list[dict]", metrics.get("states", [])) if s["name"] == name]
        return min(times) if times else None
    value: object = metrics
    for part in expectation.figure:
        if isinstance(value, Mapping) and part in value:
            value = value[part]
        elif isinstance(value, list) and isinstance(part, int) and -len(value) <= part < len(value):
            value = value[part]
        elif value is None:  # e.g. safety.reason when the monitor never tripped
            return None
        else:
            return MISSING
    if isinstance(value, (list, tuple)) and expectation.relation in (AT_MOST, AT_LEAST, EQUAL, NOT_EQUAL) \
            and isinstance(expectation.bound, (int, float)) and not isinstance(expectation.bound, bool):
        return len(value)
    return value


def check(expectation: Expectation, measured: object) -> bool:
    """Whether ``measured`` meets ``expectation``."""
    relation, bound = expectation.relation, expectation.bound
    if relation == ENTERED:
        return measured is not None and (bound is None or measured <= bound)  # type: ignore[operator]  # entry times, bound in s
    if relation == NOT_ENTERED:
        return measured is None
    if relation in (AT_MOST, AT_LEAST):
        if not _is_number(measured):
            return False
        return measured <= bound if relation == AT_MOST else measured >= bound  # type: ignore[operator]  # the loader gives these a number
    same = _equal(measured, bound)
    return same if relation == EQUAL else not same


def evaluate(expectations: Iterable[Expectation], metrics: Mapping[str, object]) -> list[Outcome]:
    """Every expectation checked against a run's ``metrics``, in the order given."""
    outcomes = []
    for expectation in expectations:
        measured = measure(metrics, expectation)
        outcomes.append(Outcome(expectation, measured, check(expectation, measured)))
    return outcomes


def failure_summary(outcomes: Iterable[Outcome]) -> str:
    """``"2 of 14 expectations failed: A; B"``, ``"14 expectations met"``, or ``""`` for none."""
    outcomes = list(outcomes)
    if not outcomes:
        return ""
    failed = [o for o in outcomes if not o.passed]
    if not failed:
        return f"{len(outcomes)} expectation{'s' if len(outcomes) != 1 else ''} met"
    return f"{len(failed)} of {len(outcomes)} expectations failed: " + "; ".join(o.describe() for o in failed)


def _is_number(value: object) -> TypeGuard[float]:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def _equal(measured: object, bound: object) -> bool:
    if _is_number(measured) and _is_number(bound):
        return float(measured) == float(bound)
    return type(measured) is type(bound) and measured == bound or (measured is None and bound is None)


def _text(value: object) -> str:
    if isinstance(value, float):
        return f"{value:.4g}"
    if value is None:
        return "null"
    if isinstance(value, bool):
        return str(value).lower()
    return repr(value) if isinstance(value, str) else str(value)
