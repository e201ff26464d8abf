"""Plain Python values checked against JSON Schema (draft-07) with the ``jsonschema`` package,
each violation worded for a skill author.

Used for the type-specific keys of task types (``CONFIG_SCHEMA`` fragments of
``wbosc.primitives.registry``), goal shapes and ``physics:``; the tests check the generated skill
schema with it too. :func:`validate` returns ``(path, message)`` pairs, ``path`` a tuple of keys /
indices into the value, which the loader maps onto YAML nodes (file:line:col). The messages are
ours (``expected a list of 3 values, got 2``, ``unknown key 'goall'``...), not jsonschema's; two
rules differ from plain draft-07: a ``number`` must be finite, and an ``integer`` may be written
``2.0``.
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping
from typing import Any

from jsonschema import Draft7Validator, ValidationError, validators

Path = tuple[Any, ...]


def _is_number(_checker: object, value: object) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


def _is_integer(_checker: object, value: object) -> bool:
    return (isinstance(value, int) and not isinstance(value, bool)) or (isinstance(value, float) and value.is_integer())


_Validator = validators.extend(
    Draft7Validator,
    type_checker=Draft7Validator.TYPE_CHECKER.redefine_many({"number": _is_number, "integer": _is_integer}),
)

_TYPE_WORDS = {
    "object": "a mapping",
    "array": "a list",
    "string": "a string",
    "boolean": "true or false",
    "null": "null",
    "integer": "an integer",
    "number": "a number",
}


def describe_type(schema: dict) -> str:
    types = schema.get("type")
    if isinstance(types, str):
        types = [types]
    if types:
        return " or ".join(_TYPE_WORDS.get(t, t) for t in types)
    if "enum" in schema:
        return "one of " + ", ".join(repr(v) for v in schema["enum"])
    return "a valid value"


def validate(schema: Mapping | bool, value: object, root: Mapping | None = None) -> list[tuple[Path, str]]:
    """Every violation of ``schema`` by ``value`` (empty list when valid). ``root``: the document
    whose ``definitions`` a ``$ref`` in ``schema`` points into (default ``schema`` itself)."""
    if schema is True:
        return []
    if schema is False:
        return [((), "no value is allowed here")]
    if root is not None and root is not schema:
        schema = {**schema, "definitions": {**root.get("definitions", {}), **schema.get("definitions", {})}}
    errors: list[tuple[Path, str]] = []
    for error in _Validator(schema).iter_errors(value):
        errors += _worded(error)
    return errors


def _worded(error: ValidationError) -> list[tuple[Path, str]]:
    """Our wording of one jsonschema error (several for a group such as unknown keys)."""
    path: Path = tuple(error.absolute_path)
    kind, expected, instance, schema = error.validator, error.validator_value, error.instance, error.schema
    if "propertyNames" in error.absolute_schema_path and isinstance(instance, str):
        inner = _worded_message(kind, expected, instance, schema)
        return [(path + (instance,), f"key '{instance}': {inner}")]
    if kind == "required":
        key = re.match(r"'(.*)' is a required property", error.message)
        return [(path, f"missing required key '{key.group(1) if key else error.message}'")]
    if kind == "additionalProperties" and expected is False:
        known = schema.get("properties", {})
        patterns = schema.get("patternProperties", {})
        return [(path + (key,), f"unknown key '{key}'") for key in instance
                if key not in known and not any(re.search(p, key) for p in patterns)]
    if kind in ("anyOf", "oneOf"):
        if not error.context:
            return [(path, "matches more than one alternative")]
        branches: dict[int, list[tuple[Path, str]]] = {}
        for sub in error.context:
            branches.setdefault(sub.relative_schema_path[0], []).extend(_worded(sub))
        return _best_branch([b for b in branches.values() if b], schema)
    return [(path, _worded_message(kind, expected, instance, schema))]


def _worded_message(kind: str | None, expected: Any, instance: Any, schema: dict) -> str:
    if kind == "type":
        return f"expected {describe_type(schema)}"
    if kind == "const":
        return f"expected {expected!r}"
    if kind == "enum":
        return "expected one of " + ", ".join(repr(v) for v in expected)
    bounds = {"minimum": ">=", "maximum": "<=", "exclusiveMinimum": ">", "exclusiveMaximum": "<"}
    if kind in bounds:
        return f"must be {bounds[kind]} {expected}"
    if kind == "minLength":
        return "must not be empty" if expected == 1 else f"too short (min {expected})"
    if kind == "pattern":
        return f"'{instance}' does not match the pattern {expected}"
    if kind in ("minItems", "maxItems"):
        return _count_message(schema, len(instance))
    if kind == "minProperties":
        return f"needs at least {expected} entries"
    if kind == "maxProperties":
        return f"takes at most {expected} entries"
    if kind == "uniqueItems":
        return "has repeated entries"
    if kind == "not":
        return "this value is not allowed here"
    return "no value is allowed here" if kind is None else f"does not satisfy '{kind}'"


def _count_message(schema: dict, count: int) -> str:
    low, high = schema.get("minItems"), schema.get("maxItems")
    if low is not None and low == high:
        return f"expected a list of {low} values, got {count}"
    if high is None:
        return f"expected at least {low} values, got {count}"
    if low is None:
        return f"expected at most {high} values, got {count}"
    return f"expected {low} to {high} values, got {count}"


def _best_branch(branches: list[list[tuple[Path, str]]], schema: dict) -> list[tuple[Path, str]]:
    """Errors of the alternative that got furthest (deepest path, then fewest errors)."""
    def score(errors: list[tuple[Path, str]]) -> tuple[int, int]:
        return (max(len(p) for p, _ in errors), -len(errors))

    best = max(branches, key=score)
    if max(len(p) for p, _ in best) == 0 and schema.get("description"):
        return [(best[0][0], f"expected {schema['description']}")]
    return best
