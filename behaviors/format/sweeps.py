"""The ``sweep:`` block: a skill run over many cases (starts, pushes, friction, masses, motion, noise).

A sweep names parameters (:data:`SWEEP_PARAMETERS`) and the values each takes: a ``grid`` (every
combination of the listed values), ``random`` draws (``count`` cases, each parameter drawn from its
distribution by a generator seeded with ``seed``: the same file always gives the same cases) and
values ``set`` for every case. :meth:`SweepSpec.cases` expands it into the list of cases, each a
``{parameter: value}`` mapping, in a fixed order (grid points in file order, for each the draws).

It lives in the skill (``sweep:``) or in a sweep file that names the skill (``skill: PATH``, see
:class:`SweepFile`), which may also replace the skill's expectations for its cases (a question such
as "the largest push it survives" expects no fall, not the nominal tracking). How a case changes a
run is :mod:`wbosc.behaviors.headless.case`.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, field
from typing import TypeGuard

import numpy as np

from wbosc.behaviors.format.expectations import Expectation
from wbosc.controller.problems import Span

SWEEP_KEYS: dict[str, str] = {
    "grid": "{parameter: [values] | {range: [start, stop, step?]} | {linspace: [first, last, count]}}: every "
            "combination.",
    "random": "{count, seed?, draw: {parameter: {uniform: [low, high]} | {normal: [mean, std]} | "
              "{integers: [low, high]} | {choice: [values]}}}: reproducible random cases.",
    "set": "{parameter: value}: the same in every case.",
    "duration": "Simulated seconds a case may run at most (default: the run's, 60).",
    "maps": "[{x: PARAMETER, y: PARAMETER, figure: metrics.path}]: margin maps (PNG) to draw.",
}
SWEEP_FILE_KEYS: dict[str, str] = {
    "skill": "The skill file swept (relative to this file).",
    "name": "The sweep's name (default: the file name).",
    "description": "What question the sweep answers.",
    "sweep": "The sweep: grid, random, set, duration, maps (as a skill's sweep:).",
    "expect": "Expectations of each case, replacing the skill's (same keys as a skill's expect:).",
}
RANDOM_KEYS: dict[str, str] = {
    "count": "Number of random cases.",
    "seed": "Seed of the draws (default 0).",
    "draw": "{parameter: distribution}.",
}
DISTRIBUTIONS: dict[str, str] = {
    "uniform": "[low, high]: uniform in [low, high).",
    "normal": "[mean, std]: Gaussian.",
    "integers": "[low, high]: an integer in [low, high], each as likely.",
    "choice": "[values]: one of the values, each as likely.",
}
GRID_FORMS: dict[str, str] = {
    "range": "[start, stop, step?]: start, start + step, ... below stop (step default 1).",
    "linspace": "[first, last, count]: count values evenly from first to last.",
}
MAP_KEYS: dict[str, str] = {
    "x": "Swept parameter on the horizontal axis.",
    "y": "Swept parameter on the vertical axis.",
    "figure": "A figure of metrics.json (dotted path) drawn beside pass/fail, e.g. tasks.com.err_max.",
}

#: Kinds of parameter values: a finite number, a whole number, a robot link, a scene object, a
#: direction (a name of :data:`DIRECTION_NAMES` or a non-zero 3-vector), a number or a 3-vector.
NUMBER, INTEGER, LINK, OBJECT, DIRECTION, AMPLITUDE = "number", "integer", "link", "object", "direction", "amplitude"
#: Named push directions (world axes; the robot faces +x at home).
DIRECTION_NAMES = ("forward", "backward", "left", "right", "up", "down")

SWEEP_PARAMETERS: dict[str, tuple[str, float | None, str]] = {
    # name: (kind, lowest value allowed (None: any), meaning)
    "seed": (INTEGER, None, "Initial posture perturbation (as `wbosc run --seed`): the joints that carry no "
                            "contact start within 0.05 rad of home."),
    "push.body": (LINK, None, "Robot link pushed (default: the root body, e.g. pelvis)."),
    "push.magnitude": (NUMBER, 0.0, "Push force (N) on the plant, unknown to the controller."),
    "push.direction": (DIRECTION, None, "forward | backward | left | right | up | down, or [x, y, z] (world)."),
    "push.start": (NUMBER, 0.0, "Simulated time the push starts (s, default 1)."),
    "push.duration": (NUMBER, 0.0, "How long the push lasts (s, default 0.1)."),
    "friction": (NUMBER, 0.0, "Sliding friction coefficient of every contact on the plant (the controller keeps "
                              "the robot description's)."),
    "payload.body": (LINK, None, "Robot link carrying the payload (default: the root body)."),
    "payload.mass": (NUMBER, 0.0, "kg added to that link on the plant, unknown to the controller."),
    "mass_error": (NUMBER, -0.99, "Relative error of the controller model's masses against the plant's: 0.1 = "
                                  "the model believes every link 10 % heavier than it is."),
    "support.object": (OBJECT, None, "Scene object whose sinusoidal motion is varied (default: the one with a "
                                     "motion)."),
    "support.amplitude": (AMPLITUDE, 0.0, "Motion amplitude (m) along its direction, or [x, y, z]."),
    "support.frequency": (NUMBER, 0.0, "Motion frequency (Hz)."),
    "noise.joint_position": (NUMBER, 0.0, "Std of white noise on the sensed joint angles (rad)."),
    "noise.joint_velocity": (NUMBER, 0.0, "Std of white noise on the sensed joint velocities (rad/s)."),
    "noise.base_position": (NUMBER, 0.0, "Std of white noise on the sensed base position (m)."),
    "noise.base_orientation": (NUMBER, 0.0, "Std of white noise on the sensed base orientation (rad)."),
    "noise.base_velocity": (NUMBER, 0.0, "Std of white noise on the sensed base velocity (m/s, rad/s)."),
    "noise.force": (NUMBER, 0.0, "Std of white noise on each sensed contact force component (N)."),
    "noise.moment": (NUMBER, 0.0, "Std of white noise on each sensed contact moment component (N m)."),
}


# -- JSON Schema ----------------------------------------------------------------------------------
_PARAMETER_NAME = {"type": "string", "enum": list(SWEEP_PARAMETERS)}
_VALUE = {"anyOf": [{"type": ["number", "string"]}, {"type": "array", "items": {"type": "number"},
                                                     "minItems": 3, "maxItems": 3}]}
_PAIR = {"type": "array", "items": {"type": "number"}, "minItems": 2, "maxItems": 2}
SWEEP_SCHEMA: dict = {
    "type": "object",
    "description": "Run the skill over many cases: wbosc sweep FILE, and pytest (one test per case).",
    "properties": {key: {**schema, "description": SWEEP_KEYS[key]} for key, schema in {  # type: ignore[dict-item]  # each value below is a schema dict
        "grid": {"type": "object", "propertyNames": _PARAMETER_NAME, "minProperties": 1, "additionalProperties": {
            "anyOf": [{"type": "array", "items": _VALUE, "minItems": 1},
                      {"type": "object", "properties": {
                          "range": {"type": "array", "items": {"type": "number"}, "minItems": 2, "maxItems": 3,
                                    "description": GRID_FORMS["range"]},
                          "linspace": {"type": "array", "items": {"type": "number"}, "minItems": 3, "maxItems": 3,
                                       "description": GRID_FORMS["linspace"]}},
                       "minProperties": 1, "maxProperties": 1, "additionalProperties": False}]}},
        "random": {"type": "object", "properties": {
            "count": {"type": "integer", "minimum": 1, "description": RANDOM_KEYS["count"]},
            "seed": {"type": "integer", "description": RANDOM_KEYS["seed"]},
            "draw": {"type": "object", "propertyNames": _PARAMETER_NAME, "minProperties": 1,
                     "description": RANDOM_KEYS["draw"], "additionalProperties": {
                         "type": "object", "minProperties": 1, "maxProperties": 1, "additionalProperties": False,
                         "properties": {"uniform": _PAIR, "normal": _PAIR, "integers": _PAIR,
                                        "choice": {"type": "array", "items": _VALUE, "minItems": 1}}}}},
                   "required": ["count", "draw"], "additionalProperties": False},
        "set": {"type": "object", "propertyNames": _PARAMETER_NAME, "additionalProperties": _VALUE},
        "duration": {"type": "number", "exclusiveMinimum": 0},
        "maps": {"type": "array", "items": {"type": "object", "properties": {
            key: {"type": "string", "description": text} for key, text in MAP_KEYS.items()},
            "required": ["x", "y"], "additionalProperties": False}},
    }.items()},
    "additionalProperties": False,
}


def check_value(parameter: str, value: object) -> str:
    """Why ``value`` cannot be ``parameter``'s (``""`` when it can); names are checked by the loader."""
    kind, lowest, _ = SWEEP_PARAMETERS[parameter]
    if kind in (LINK, OBJECT):
        return "" if isinstance(value, str) and value else "expected a name"
    if kind == DIRECTION:
        if isinstance(value, str):
            return "" if value in DIRECTION_NAMES else f"expected one of {', '.join(DIRECTION_NAMES)} or [x, y, z]"
        return "" if _vector3(value) and any(value) else "expected a direction name or a non-zero [x, y, z]"
    if kind == AMPLITUDE and isinstance(value, list):
        return "" if _vector3(value) else "expected a number or [x, y, z]"
    if not _finite(value):
        return "expected a number"
    if kind == INTEGER and not float(value).is_integer():
        return "expected a whole number"
    if lowest is not None and value < lowest:
        return f"must be >= {lowest:g}"
    return ""


def _finite(value: object) -> TypeGuard[float]:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


def _vector3(value: object) -> TypeGuard[list[float]]:
    return isinstance(value, list) and len(value) == 3 and all(_finite(v) for v in value)


@dataclass(frozen=True)
class Distribution:
    """How a random parameter is drawn: ``kind`` a key of :data:`DISTRIBUTIONS`, ``arguments`` its list."""

    kind: str
    arguments: tuple

    def draw(self, rng: np.random.Generator) -> object:
        if self.kind == "uniform":
            return float(rng.uniform(*self.arguments))
        if self.kind == "normal":
            return float(rng.normal(*self.arguments))
        if self.kind == "integers":
            return int(rng.integers(self.arguments[0], self.arguments[1], endpoint=True))
        return self.arguments[int(rng.integers(len(self.arguments)))]


@dataclass(frozen=True)
class MarginMap:
    """A margin map to draw: pass/fail and ``figure`` over parameters ``x`` and ``y``."""

    x: str
    y: str
    figure: str | None
    span: Span


@dataclass(frozen=True)
class SweepSpec:
    """A sweep: ``grid`` ((parameter, values) in file order), ``draws`` ((parameter, distribution)),
    ``count`` random cases drawn with ``seed``, ``fixed`` values, a per-case ``duration`` cap (s),
    the ``maps`` to draw."""

    grid: tuple[tuple[str, tuple], ...] = ()
    draws: tuple[tuple[str, Distribution], ...] = ()
    count: int = 0
    seed: int = 0
    fixed: tuple[tuple[str, object], ...] = ()
    duration: float | None = None
    maps: tuple[MarginMap, ...] = ()
    span: Span | None = None

    @property
    def parameters(self) -> list[str]:
        """The parameters that vary from case to case (grid first, then the random ones)."""
        return [name for name, _ in self.grid] + [name for name, _ in self.draws]

    def cases(self) -> list[dict[str, object]]:
        """Every case, ``{parameter: value}`` (fixed values included), in order: the grid's
        combinations (the last parameter fastest), and for each the same ``count`` draws."""
        rng = np.random.default_rng(self.seed)
        draws = [{name: distribution.draw(rng) for name, distribution in self.draws} for _ in range(self.count)]
        names = [name for name, _ in self.grid]
        grid = itertools.product(*(values for _, values in self.grid))
        points = [dict(zip(names, values, strict=True)) for values in grid]
        return [{**dict(self.fixed), **point, **draw} for point in points for draw in (draws or [{}])]


def case_label(case: dict[str, object], varying: list[str]) -> str:
    """``push.magnitude=40,push.direction=forward``: a case by the parameters that vary."""
    return ",".join(f"{name}={_value_text(case[name])}" for name in varying if name in case)


def _value_text(value: object) -> str:
    if isinstance(value, float):
        return f"{value:.6g}"
    if isinstance(value, (list, tuple)):
        return "[" + " ".join(_value_text(v) for v in value) + "]"
    return str(value)


@dataclass(frozen=True)
class SweepFile:
    """A sweep file: the ``sweep`` of the skill at ``skill_path`` (absolute), and the
    ``expectations`` of its cases (None: the skill's own)."""

    name: str
    path: str
    skill_path: str
    sweep: SweepSpec
    expectations: tuple[Expectation, ...] | None = None
    description: str = ""
    span: Span | None = field(default=None, compare=False)
