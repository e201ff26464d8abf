"""Values checked against JSON Schema fragments (the jsonschema package, our wording: behaviors/format/schema_validation.py), each violation reported at its YAML node."""  # noqa: E501 (docstring: rewrapping would change its text)

from __future__ import annotations

from collections.abc import Mapping

from wbosc.behaviors.format import schema_validation
from wbosc.behaviors.format.loading.context import Context
from wbosc.controller.yaml_source import YMap, YNode, YSeq


def check_schema(ctx: Context, schema: Mapping, value: object, node: YNode, label: str,
                 root: Mapping | None = None, under: tuple = (), hint: str = "") -> bool:
    """True when ``value`` (read from ``node``) satisfies ``schema``; else report each violation as
    ``label: under.path: message`` at the deepest node along its path."""
    errors = schema_validation.validate(schema, value, root)
    for path, message in errors:
        ctx.err(_node_at(node, path), f"{label}: {_path_prefix(under + path)}{message}", hint)
    return not errors


def _node_at(node: YNode, path: tuple) -> YNode:
    """Deepest node along ``path`` (a parameter's value has no nodes: stop at the reference)."""
    for part in path:
        if isinstance(node, YMap) and isinstance(part, str) and part in node.items:
            node = node.items[part][1]
        elif isinstance(node, YSeq) and isinstance(part, int) and part < len(node.items):
            node = node.items[part]
        else:
            break
    return node


def _path_prefix(path: tuple) -> str:
    """``a.b[1]: `` for a non-empty path, else ``""``."""
    text = "".join(f"[{p}]" if isinstance(p, int) else f".{p}" for p in path)
    return text.lstrip(".") + ": " if path else ""
