"""Read a robot description's YAML as data, keeping where each key is written.

PyYAML's safe loader (plain data only, no Python tags), with one more refusal: a key given twice
in one mapping (the safe loader silently keeps the last, so an edit that duplicates a key would
lose the other value). Every key's line and column are kept, so that a description's loader can
say ``file:line:col: contacts.left_foot.size: ...`` for a wrong value, and point at the enclosing
entry for a missing one.
"""

from __future__ import annotations

from collections.abc import Hashable
from dataclasses import dataclass
from pathlib import Path

import yaml
from yaml.nodes import MappingNode, Node, SequenceNode

KeyPath = tuple[str, ...]


class RobotDescriptionError(ValueError):
    """A robot description file is missing, malformed or points at missing files (or at a robot
    file, URDF or MJCF, that is)."""


class _UniqueKeyLoader(yaml.SafeLoader):
    """The safe loader, refusing a key given twice in one mapping (with the key's position)."""

    def construct_mapping(self, node: MappingNode, deep: bool = False) -> dict:
        seen: set = set()
        for key_node, _ in node.value:
            key = self.construct_object(key_node, deep=deep)
            if not isinstance(key, Hashable):
                continue  # the safe loader refuses it, with its position
            if key in seen:
                raise yaml.constructor.ConstructorError(
                    None, None, f"key {key!r} is given twice in this mapping", key_node.start_mark)
            seen.add(key)
        return super().construct_mapping(node, deep)


@dataclass(frozen=True)
class KeyPositions:
    """Where each key path of a document is written (1-based line and column of the key)."""

    path: Path
    positions: dict[KeyPath, tuple[int, int]]

    def at(self, *keys: object) -> str:
        """``file:line:col: a.b.c`` for the key path ``keys``, at its deepest key the file has
        (a missing key is reported at the entry that lacks it); just the file for no keys."""
        if not keys:
            return str(self.path)
        return f"{self.position(*keys)}: {'.'.join(str(key) for key in keys)}"

    def position(self, *keys: object) -> str:
        """``file:line:col`` of the key path ``keys`` (its deepest key the file has), or the file."""
        names = tuple(str(key) for key in keys)
        for depth in range(len(names), 0, -1):
            position = self.positions.get(names[:depth])
            if position is not None:
                return f"{self.path}:{position[0]}:{position[1]}"
        return str(self.path)


def _collect(root: Node) -> dict[KeyPath, tuple[int, int]]:
    """The position of every mapping key (and sequence item) under ``root``.

    Each node is walked once, depth first in document order, so at its first key path (an anchor
    comes before its aliases): an alias repeats a node (an alias bomb would repeat it
    exponentially often) and may refer to a node that contains it (a recursive anchor). An alias
    item's position is its anchor's, where the value is written."""
    positions: dict[KeyPath, tuple[int, int]] = {}
    seen: set[int] = set()
    stack: list[tuple[Node, KeyPath]] = [(root, ())]
    while stack:
        node, prefix = stack.pop()
        if id(node) in seen:
            continue
        seen.add(id(node))
        if isinstance(node, MappingNode):
            children = [(prefix + (str(key.value),), key, value) for key, value in node.value]
        elif isinstance(node, SequenceNode):
            children = [(prefix + (str(index),), item, item) for index, item in enumerate(node.value)]
        else:
            continue
        for path, marked, _child in children:
            positions.setdefault(path, (marked.start_mark.line + 1, marked.start_mark.column + 1))
        stack.extend((child, path) for path, _, child in reversed(children))  # the first child next
    return positions


def error_position(path: Path, error: Exception) -> str:
    """``file:line:col`` of a reading error that has a position (YAML's), else the file."""
    mark = getattr(error, "problem_mark", None)
    return f"{path}:{mark.line + 1}:{mark.column + 1}" if mark is not None else str(path)


def read_description_yaml(path: Path) -> tuple[object, KeyPositions]:
    """The document at ``path`` as plain data, and its keys' positions.

    Raises OSError when the file cannot be read, UnicodeDecodeError when it is not UTF-8,
    RecursionError for nesting deeper than PyYAML's recursive composer can take, and
    ``yaml.YAMLError`` (with the position) for broken YAML, a tag other than plain data, several
    documents or a key given twice."""
    with path.open(encoding="utf-8") as stream:  # read through the file: YAML's messages name it
        loader = _UniqueKeyLoader(stream)
        try:
            node = loader.get_single_node()
            positions = _collect(node) if node is not None else {}
            data = loader.construct_document(node) if node is not None else None
        finally:
            loader.dispose()
    return data, KeyPositions(path, positions)
