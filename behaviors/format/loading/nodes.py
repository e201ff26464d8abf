"""Typed reads of YAML nodes (mapping, list, name, true/false, allowed and required keys), reporting what is wrong."""

from __future__ import annotations

import math
from collections.abc import Mapping

from wbosc.behaviors.format.loading.context import Context
from wbosc.controller.problems import did_you_mean, one_of
from wbosc.controller.yaml_source import YMap, YNode, YScalar, YSeq, kind


def check_keys(ctx: Context, node: YMap, allowed: Mapping[str, str] | set[str] | list[str], what: str) -> None:
    for key, (key_node, _) in node.items.items():
        if key not in allowed:
            ctx.err(key_node, f"unknown key '{key}' in {what}", did_you_mean(key, allowed) or one_of(allowed))


def require(ctx: Context, node: YMap, keys, what: str) -> bool:
    ok = True
    for key in keys:
        if key not in node:
            ctx.err(node, f"{what}: missing required key '{key}'")
            ok = False
    return ok


def mapping(ctx: Context, node: YNode | None, what: str) -> YMap | None:
    if isinstance(node, YMap):
        return node
    if node is not None:
        ctx.err(node, f"{what}: expected a mapping, got {kind(node)}")
    return None


def sequence(ctx: Context, node: YNode | None, what: str) -> YSeq | None:
    if isinstance(node, YSeq):
        return node
    if node is not None:
        ctx.err(node, f"{what}: expected a list, got {kind(node)}")
    return None


def string(ctx: Context, node: YNode | None, what: str) -> str | None:
    if isinstance(node, YScalar) and isinstance(node.value, str) and node.value:
        return node.value
    if node is not None:
        ctx.err(node, f"{what}: expected a name (string), got {kind(node)}")
    return None


def boolean(ctx: Context, node: YNode | None, what: str, default: bool = False) -> bool:
    if node is None:
        return default
    if isinstance(node, YScalar) and isinstance(node.value, bool):
        return node.value
    ctx.err(node, f"{what}: expected true or false, got {kind(node)}")
    return default


def is_null(node: YNode) -> bool:
    """An unquoted ``null`` / ``~`` / empty value (``key: null`` removes an inherited value)."""
    return isinstance(node, YScalar) and node.value is None and node.plain


def is_number(value: object) -> bool:
    """A finite int or float (not a bool)."""
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)
