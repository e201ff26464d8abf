"""``parameters:`` and ``$name``: declared once, substituted into any value or numeric field."""

from __future__ import annotations

import re
from typing import Any, cast

from wbosc.behaviors.format.loading.context import BAD, Context
from wbosc.behaviors.format.loading.nodes import is_number, mapping
from wbosc.behaviors.format.skill import ParameterSpec
from wbosc.controller.problems import did_you_mean, one_of
from wbosc.controller.yaml_source import YMap, YNode, YScalar, YSeq, kind, to_python

_PARAM_NAME = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")


def load_parameters(ctx: Context, node: YNode | None) -> None:
    params = mapping(ctx, node, "parameters")
    if params is None:
        return
    for name, (key, value) in params.items.items():
        if not _PARAM_NAME.match(name):
            ctx.err(key, f"parameter name '{name}' must be an identifier (letters, digits, _)")
            continue
        plain = to_python(value)
        ok = is_number(plain) or (
            isinstance(plain, list) and plain and all(is_number(v) for v in plain)
        ) or (isinstance(plain, dict) and plain and all(is_number(v) for v in plain.values()))
        if not ok:
            ctx.err(value, f"parameter '{name}': expected a number, a list of numbers or a "
                           f"{{name: number}} mapping, got {kind(value)}")
            continue
        if isinstance(plain, (int, float)):
            plain = float(plain)
        elif isinstance(plain, list):
            plain = [float(v) for v in plain]
        else:
            plain = {k: float(v) for k, v in cast(dict, plain).items()}  # a mapping of numbers (checked above)
        ctx.params[name] = ParameterSpec(name, plain, value.span)


def resolve(ctx: Context, node: YNode) -> Any:
    """Plain value of ``node`` with ``$parameters`` substituted (``BAD`` after an error)."""
    if isinstance(node, YScalar):
        value = node.value
        if isinstance(value, str) and value.startswith("$"):
            name = value[1:]
            if name in ctx.params:
                return ctx.params[name].value
            hint = did_you_mean(name, ctx.params)
            hint = hint.replace("'", "'$", 1) if hint else (one_of("$" + p for p in ctx.params)
                                                           if ctx.params else "no parameters are defined")
            ctx.err(node, f"unknown parameter '{value}'", hint)
            return BAD
        return value
    if isinstance(node, YSeq):
        values = [resolve(ctx, item) for item in node.items]
        return BAD if any(v is BAD for v in values) else values
    assert isinstance(node, YMap)
    entries = {key: resolve(ctx, value) for key, (_, value) in node.items.items()}
    return BAD if any(v is BAD for v in entries.values()) else entries


def parameter_name(node: YNode) -> str | None:
    """``name`` when ``node`` is the whole-value reference ``$name``."""
    if isinstance(node, YScalar) and isinstance(node.value, str) and node.value.startswith("$"):
        return node.value[1:]
    return None


def number(ctx: Context, node: YNode | None, what: str, minimum: float | None = None,
           exclusive: bool = False) -> float | None:
    """A finite number (or a scalar $parameter); None (error reported) otherwise."""
    if node is None:
        return None
    value = resolve(ctx, node)
    if value is BAD:
        return None
    if not is_number(value):
        ctx.err(node, f"{what}: expected a number, got {kind(node)}")
        return None
    if minimum is not None and (value <= minimum if exclusive else value < minimum):
        ctx.err(node, f"{what}: must be {'>' if exclusive else '>='} {minimum:g}, got {value:g}")
        return None
    return float(value)
