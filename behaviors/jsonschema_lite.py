"""A small JSON-Schema (draft-07 subset) validator for plain Python values.

Used for the type-specific keys of task types (``CONFIG_SCHEMA`` fragments of
``wbosc.primitives.registry``) and by the tests to check that the generated skill schema accepts the
shipped skills without adding a ``jsonschema`` dependency. Supported keywords: ``type``, ``enum``,
``const``, ``properties``, ``required``, ``additionalProperties``, ``patternProperties``,
``propertyNames``, ``minProperties``, ``maxProperties``, ``items`` (schema or list), ``minItems``,
``maxItems``, ``minimum``, ``maximum``, ``exclusiveMinimum``, ``exclusiveMaximum``, ``minLength``,
``pattern``, ``anyOf``, ``oneOf``, ``allOf``, ``not``, ``if``/``then``/``else`` and local ``$ref``
(``#/definitions/...``, ``#/$defs/...``). Unknown keywords (``description``, ``x-...``) are ignored.

Errors are ``(path, message)`` pairs; ``path`` is a tuple of keys / indices into the value.
"""

from __future__ import annotations

import math
import re
from typing import Any

Path = tuple[Any, ...]


def _type_ok(value: object, name: str) -> bool:
    if name == "object":
        return isinstance(value, dict)
    if name == "array":
        return isinstance(value, list)
    if name == "string":
        return isinstance(value, str)
    if name == "boolean":
        return isinstance(value, bool)
    if name == "null":
        return value is None
    if isinstance(value, bool):
        return False
    if name == "integer":
        return isinstance(value, int) or (isinstance(value, float) and value.is_integer())
    if name == "number":
        return isinstance(value, (int, float)) and math.isfinite(value)
    return False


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


def validate(schema: dict | bool, value: object, root: dict | None = None, path: Path = ()) -> list[tuple[Path, str]]:
    """Every violation of ``schema`` by ``value`` (empty list when valid)."""
    root = root if root is not None else (schema if isinstance(schema, dict) else {})
    if schema is True:
        return []
    if schema is False:
        return [(path, "no value is allowed here")]
    assert isinstance(schema, dict)
    if "$ref" in schema:
        return validate(_resolve(root, schema["$ref"]), value, root, path)

    errors: list[tuple[Path, str]] = []
    types = schema.get("type")
    if types is not None:
        names = [types] if isinstance(types, str) else list(types)
        if not any(_type_ok(value, t) for t in names):
            return [(path, f"expected {describe_type(schema)}")]
    if "const" in schema and value != schema["const"]:
        errors.append((path, f"expected {schema['const']!r}"))
    if "enum" in schema and value not in schema["enum"]:
        errors.append((path, "expected one of " + ", ".join(repr(v) for v in schema["enum"])))

    if isinstance(value, (int, float)) and not isinstance(value, bool):
        if "minimum" in schema and value < schema["minimum"]:
            errors.append((path, f"must be >= {schema['minimum']}"))
        if "maximum" in schema and value > schema["maximum"]:
            errors.append((path, f"must be <= {schema['maximum']}"))
        if "exclusiveMinimum" in schema and value <= schema["exclusiveMinimum"]:
            errors.append((path, f"must be > {schema['exclusiveMinimum']}"))
        if "exclusiveMaximum" in schema and value >= schema["exclusiveMaximum"]:
            errors.append((path, f"must be < {schema['exclusiveMaximum']}"))
    if isinstance(value, str):
        if "minLength" in schema and len(value) < schema["minLength"]:
            errors.append((path, "must not be empty" if schema["minLength"] == 1 else f"too short (min {schema['minLength']})"))
        if "pattern" in schema and not re.search(schema["pattern"], value):
            errors.append((path, f"'{value}' does not match the pattern {schema['pattern']}"))
    if isinstance(value, list):
        if "minItems" in schema and len(value) < schema["minItems"]:
            errors.append((path, _count_message(schema, len(value))))
        elif "maxItems" in schema and len(value) > schema["maxItems"]:
            errors.append((path, _count_message(schema, len(value))))
        items = schema.get("items")
        if isinstance(items, list):
            for i, (item, sub) in enumerate(zip(value, items)):
                errors += validate(sub, item, root, path + (i,))
        elif items is not None:
            for i, item in enumerate(value):
                errors += validate(items, item, root, path + (i,))
    if isinstance(value, dict):
        for key in schema.get("required", []):
            if key not in value:
                errors.append((path, f"missing required key '{key}'"))
        if "minProperties" in schema and len(value) < schema["minProperties"]:
            errors.append((path, f"needs at least {schema['minProperties']} entries"))
        if "maxProperties" in schema and len(value) > schema["maxProperties"]:
            errors.append((path, f"takes at most {schema['maxProperties']} entries"))
        props = schema.get("properties", {})
        patterns = schema.get("patternProperties", {})
        for key, item in value.items():
            if "propertyNames" in schema:
                for _, message in validate(schema["propertyNames"], key, root, path):
                    errors.append((path + (key,), f"key '{key}': {message}"))
            matched = False
            if key in props:
                matched = True
                errors += validate(props[key], item, root, path + (key,))
            for pattern, sub in patterns.items():
                if re.search(pattern, key):
                    matched = True
                    errors += validate(sub, item, root, path + (key,))
            if not matched and "additionalProperties" in schema:
                extra = schema["additionalProperties"]
                if extra is False:
                    errors.append((path + (key,), f"unknown key '{key}'"))
                elif isinstance(extra, dict):
                    errors += validate(extra, item, root, path + (key,))

    for sub in schema.get("allOf", []):
        errors += validate(sub, value, root, path)
    if "anyOf" in schema:
        branches = [validate(sub, value, root, path) for sub in schema["anyOf"]]
        if all(branches):
            errors += _best_branch(branches, schema)
    if "oneOf" in schema:
        branches = [validate(sub, value, root, path) for sub in schema["oneOf"]]
        passing = sum(1 for b in branches if not b)
        if passing == 0:
            errors += _best_branch(branches, schema)
        elif passing > 1:
            errors.append((path, "matches more than one alternative"))
    if "not" in schema and not validate(schema["not"], value, root, path):
        errors.append((path, "this value is not allowed here"))
    if "if" in schema:
        if not validate(schema["if"], value, root, path):
            if "then" in schema:
                errors += validate(schema["then"], value, root, path)
        elif "else" in schema:
            errors += validate(schema["else"], value, root, path)
    return errors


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


def _resolve(root: dict, ref: str) -> dict:
    if not ref.startswith("#/"):
        raise ValueError(f"only local $ref are supported, got {ref!r}")
    node: Any = root
    for part in ref[2:].split("/"):
        node = node[part.replace("~1", "/").replace("~0", "~")]
    return node
