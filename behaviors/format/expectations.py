"""The ``expect:`` block: what a run of the skill must achieve, stated in the skill file.

Each leaf of the block is one :class:`Expectation`: a figure of the run's ``metrics.json`` (a key
path such as ``tasks.right_hand.err_final``), a relation and a bound, and the place in the file
where it is written. A headless run checks every one against its metrics
(:mod:`wbosc.behaviors.headless.expectations`), writes the outcomes into ``metrics.json`` and exits
with its own code when one fails; ``pytest`` collects skills with expectations as tests
(:mod:`wbosc.behaviors.headless.pytest_plugin`).

The vocabulary below (:data:`EXPECT_KEYS` and the tables under it) is what the loader checks a
block against (with did-you-mean hints) and what the JSON Schema (:data:`EXPECT_SCHEMA`) offers
editors. Timing figures (``tick_us``, ``rtf``) cannot be expected: they measure the machine, not
the skill.
"""

from __future__ import annotations

from dataclasses import dataclass

from wbosc.controller.problems import Span

#: Relations of an expectation: the figure at most / at least / equal to / not equal to the bound;
#: a state entered (no later than the bound, a time, when it is not None) / never entered.
AT_MOST, AT_LEAST, EQUAL, NOT_EQUAL, ENTERED, NOT_ENTERED = "<=", ">=", "==", "!=", "entered", "not entered"

EXPECT_KEYS: dict[str, str] = {
    "completed": "true: a terminal state is reached without a fall (false: it must not be).",
    "final_state": "The state the run ends in.",
    "states": "{state: true | false | {by?: s, tasks?: {task: bounds}, internal_forces?: {label: bounds}}}: "
              "entered (by a simulated time), never entered (false), error bounds within the state.",
    "fell": "false: the robot never fell (measured on the plant).",
    "safe_mode": "false: the safety monitor never stopped the run (true: it must have).",
    "tasks": "{task: {err_final?, err_max?, err_rms?}}: upper bounds on a task's error norm over the run (m, rad).",
    "contacts": "{contact: {lost_ticks?, slipping_ticks?}}: upper bounds on ticks a contact lost its force or "
                "slipped, sensed on the plant.",
    "internal_forces": "{label: {err_max?, err_rms?}}: upper bounds on sensed-minus-reference internal forces "
                       "(N, N m), e.g. tension:left_hand_flat-right_foot.",
    "saturated_ticks": "Upper bound on the ticks with a joint torque at its effort limit.",
    "joint_limit_hits": "Upper bound on the arrivals of a joint at a position stop (sensed on the plant).",
    "metrics": "{dotted.path: bound}: any figure of metrics.json; bound is {max?, min?} or an exact value "
               "(a list counts its entries).",
}
TASK_BOUND_KEYS: dict[str, str] = {
    "err_final": "Error norm at the last tick (m or rad).",
    "err_max": "Largest error norm.",
    "err_rms": "Root mean square of the error norm.",
}
STATE_EXPECT_KEYS: dict[str, str] = {
    "by": "Entered no later than this simulated time (s).",
    "tasks": "{task: {err_final?, err_max?, err_rms?}}: error bounds over the ticks spent in this state.",
    "internal_forces": "{label: {err_max?, err_rms?}}: internal-force error bounds over the ticks spent in this state.",
}
CONTACT_BOUND_KEYS: dict[str, str] = {
    "lost_ticks": "Ticks with no sensed normal force.",
    "slipping_ticks": "Ticks with the sensed force outside the friction cone.",
}
FORCE_BOUND_KEYS: dict[str, str] = {
    "err_max": "Largest |sensed - reference| (N or N m).",
    "err_rms": "Root mean square of sensed - reference.",
}
METRIC_BOUND_KEYS: dict[str, str] = {"max": "The figure is at most this.", "min": "The figure is at least this."}

#: Top-level keys of ``metrics.json`` (:meth:`wbosc.behaviors.headless.recorder.Recorder.metrics`)
#: that ``metrics:`` paths may start with.
METRIC_FIGURES = ("skill", "sim_time_s", "fell", "completed", "final_state", "failure", "states", "transitions",
                  "tasks", "tasks_in_state", "safety", "faults", "saturated_ticks", "internal_forces",
                  "internal_forces_in_state", "contacts",
                  "internal_force_feasibility", "seed", "joint_limit_hits", "support_governor")
#: Figures of ``metrics.json`` that measure the machine: never expectations.
TIMING_FIGURES = ("tick_us", "rtf")
#: ``metrics.json``'s keys for the per-state statistics that ``states: {S: {tasks: ...}}`` and
#: ``states: {S: {internal_forces: ...}}`` read.
TASKS_IN_STATE, FORCES_IN_STATE = "tasks_in_state", "internal_forces_in_state"


@dataclass(frozen=True)
class Expectation:
    """One expected outcome of a run, checked against its ``metrics.json``.

    ``figure``: the key path of the measured value in ``metrics.json`` (for :data:`ENTERED` /
    :data:`NOT_ENTERED`, ``("states", NAME)``: the first time state NAME was entered);
    ``relation``: one of :data:`AT_MOST`, :data:`AT_LEAST`, :data:`EQUAL`, :data:`NOT_EQUAL`,
    :data:`ENTERED`, :data:`NOT_ENTERED`; ``bound``: what the figure is compared with (for
    :data:`ENTERED`, the latest entry time or None); ``key``: the expectation as written in the
    block (``tasks.com.err_max``); ``span``: where its value is in the file."""

    key: str
    figure: tuple[str | int, ...]
    relation: str
    bound: object
    span: Span

    def __str__(self) -> str:
        if self.relation == ENTERED:
            return f"state {self.figure[-1]} entered" + (f" by {self.bound:g} s" if self.bound is not None else "")
        if self.relation == NOT_ENTERED:
            return f"state {self.figure[-1]} never entered"
        if self.key == "safe_mode":
            return "never in safe mode" if self.relation == EQUAL else "stopped in safe mode"
        return f"{self.key} {self.relation} {_text(self.bound)}"

    @property
    def location(self) -> str:
        """``file:line`` of the expectation (what test reports and ``metrics.json`` give)."""
        return f"{self.span.file}:{self.span.line}"


def _text(value: object) -> str:
    if value is None:
        return "null"
    if isinstance(value, bool):
        return str(value).lower()
    if isinstance(value, float):
        return f"{value:g}"
    return str(value)


# -- JSON Schema ----------------------------------------------------------------------------------
_NUMBER = {"type": "number"}
_COUNT = {"type": "integer", "minimum": 0}
_BOUND = {"type": "number", "minimum": 0}


def _bounds(table: dict[str, str], schema: dict) -> dict:
    return {"type": "object", "properties": {key: {**schema, "description": text} for key, text in table.items()},
            "minProperties": 1, "additionalProperties": False}


_TASK_BOUNDS = _bounds(TASK_BOUND_KEYS, _BOUND)
_FORCE_BOUNDS = _bounds(FORCE_BOUND_KEYS, _BOUND)
EXPECT_SCHEMA: dict = {
    "type": "object",
    "description": "What a run of this skill must achieve (checked by headless runs, collected by pytest).",
    "properties": {key: {**schema, "description": EXPECT_KEYS[key]} for key, schema in {  # type: ignore[dict-item]  # each value below is a schema dict
        "completed": {"type": "boolean"},
        "final_state": {"type": "string", "minLength": 1},
        "states": {"type": "object", "additionalProperties": {"anyOf": [
            {"type": "boolean"},
            {"type": "object", "properties": {
                "by": {**_BOUND, "description": STATE_EXPECT_KEYS["by"]},
                "tasks": {"type": "object", "additionalProperties": _TASK_BOUNDS,
                          "description": STATE_EXPECT_KEYS["tasks"]},
                "internal_forces": {"type": "object", "additionalProperties": _FORCE_BOUNDS,
                                    "description": STATE_EXPECT_KEYS["internal_forces"]}},
             "additionalProperties": False}]}},
        "fell": {"type": "boolean"},
        "safe_mode": {"type": "boolean"},
        "tasks": {"type": "object", "additionalProperties": _TASK_BOUNDS},
        "contacts": {"type": "object", "additionalProperties": _bounds(CONTACT_BOUND_KEYS, _COUNT)},
        "internal_forces": {"type": "object", "additionalProperties": _FORCE_BOUNDS},
        "saturated_ticks": _COUNT,
        "joint_limit_hits": _COUNT,
        "metrics": {"type": "object", "propertyNames": {"pattern": r"^[^.\s]+(\.[^.\s]+)*$"},
                    "additionalProperties": {"anyOf": [
                        {"type": ["number", "string", "boolean", "null"]},
                        {**_bounds(METRIC_BOUND_KEYS, _NUMBER)}]}},
    }.items()},
    "minProperties": 1,
    "additionalProperties": False,
}
