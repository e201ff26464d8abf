"""Read a YAML file safely into a tree of positioned nodes.

Only YAML's plain data model is accepted: mappings with string keys, sequences, strings, numbers,
booleans and null. Tags such as ``!!python/object`` are rejected, never constructed. The reader
guards against hostile or broken input:

* files larger than :data:`MAX_FILE_BYTES`, non-UTF-8 bytes and control characters;
* nesting deeper than :data:`MAX_DEPTH` (checked while composing, before Python's recursion limit);
* alias bombs ("billion laughs"): at most :data:`MAX_ALIASES` aliases, and the tree after alias
  expansion may hold at most :data:`MAX_NODES` nodes;
* several documents in one file, duplicate keys, non-scalar keys, an empty file.

Numbers: YAML 1.1 (PyYAML) reads ``1e-3`` as a string; here any plain scalar that is a YAML 1.2
number (``1e-3``, ``.5``, ``-2``) is a number, as authors expect. Keys are always the literal key
text (``on:`` is the string ``"on"``, not ``True``).
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path

import yaml
from yaml.composer import Composer
from yaml.constructor import SafeConstructor
from yaml.events import AliasEvent
from yaml.nodes import MappingNode, Node, ScalarNode, SequenceNode
from yaml.parser import Parser
from yaml.reader import Reader
from yaml.resolver import Resolver
from yaml.scanner import Scanner

from wbosc.controller.problems import Problems, Span
from wbosc.controller.yaml_syntax import explain

MAX_FILE_BYTES = 1 << 20  # 1 MiB: a skill is a few hundred lines
MAX_DEPTH = 50
MAX_ALIASES = 200
MAX_NODES = 100_000

_STD = "tag:yaml.org,2002:"
_ALLOWED_TAGS = {_STD + t for t in ("str", "int", "float", "bool", "null", "map", "seq", "timestamp", "merge")}
_NUMBER_12 = re.compile(r"^[-+]?(\.[0-9]+|[0-9]+(\.[0-9]*)?)([eE][-+]?[0-9]+)?$")


# -- positioned nodes ---------------------------------------------------------------------------
@dataclass(eq=False)
class YNode:
    """A node of the document with its source span."""

    span: Span


@dataclass(eq=False)
class YScalar(YNode):
    value: object = None  # str | int | float | bool | None
    plain: bool = True  # unquoted in the source


@dataclass(eq=False)
class YSeq(YNode):
    items: list[YNode] = field(default_factory=list)


@dataclass(eq=False)
class YMap(YNode):
    """Mapping: ``items[key] = (key node, value node)`` in source order."""

    items: dict[str, tuple[YScalar, YNode]] = field(default_factory=dict)

    def get(self, key: str) -> YNode | None:
        entry = self.items.get(key)
        return entry[1] if entry else None

    def __contains__(self, key: str) -> bool:
        return key in self.items


def to_python(node: YNode | None) -> object:
    """Plain Python value (dict / list / scalar) of a node."""
    if node is None:
        return None
    if isinstance(node, YScalar):
        return node.value
    if isinstance(node, YSeq):
        return [to_python(item) for item in node.items]
    assert isinstance(node, YMap)
    return {key: to_python(value) for key, (_, value) in node.items.items()}


def kind(node: YNode | None) -> str:
    """Human name of a node's type for messages (``a mapping``, ``the string 'x'``, ...)."""
    if node is None:
        return "nothing"
    if isinstance(node, YMap):
        return "a mapping"
    if isinstance(node, YSeq):
        return "a list"
    value = node.value  # type: ignore[attr-defined]  # a scalar: the other node kinds returned above
    if value is None:
        return "null"
    if isinstance(value, bool):
        return f"the boolean {str(value).lower()}"
    if isinstance(value, (int, float)):
        return f"the number {value}"
    text = str(value)
    return f"the string '{text if len(text) <= 40 else text[:37] + '...'}'"


# -- the guarded composer -----------------------------------------------------------------------
class _LimitError(yaml.MarkedYAMLError):
    pass


class _GuardedLoader(Reader, Scanner, Parser, Composer, SafeConstructor, Resolver):
    """PyYAML's safe loader, composing only (nothing is constructed), with depth/alias limits."""

    def __init__(self, text: str) -> None:
        Reader.__init__(self, text)
        Scanner.__init__(self)
        Parser.__init__(self)
        Composer.__init__(self)
        SafeConstructor.__init__(self)
        Resolver.__init__(self)
        self._depth = 0
        self._aliases = 0

    def compose_node(self, parent, index):
        if self.check_event(AliasEvent):
            self._aliases += 1
            if self._aliases > MAX_ALIASES:
                event = self.peek_event()
                raise _LimitError(
                    None, None, f"too many aliases (more than {MAX_ALIASES}); is this an alias bomb?",
                    event.start_mark,
                )
        self._depth += 1
        if self._depth > MAX_DEPTH:
            event = self.peek_event()
            raise _LimitError(None, None, f"nesting deeper than {MAX_DEPTH} levels", event.start_mark)
        try:
            return super().compose_node(parent, index)
        finally:
            self._depth -= 1


class _Builder:
    """Turns composed PyYAML nodes into YNodes, expanding aliases under a node budget."""

    def __init__(self, file: str, problems: Problems) -> None:
        self.file = file
        self.problems = problems
        self.count = 0
        self.stack: list[int] = []  # ids of nodes being built (alias recursion guard)

    def span(self, node: Node) -> Span:
        s, e = node.start_mark, node.end_mark
        return Span(self.file, s.line + 1, s.column + 1, e.line + 1, e.column + 1)

    def build(self, node: Node) -> YNode:
        self.count += 1
        if self.count > MAX_NODES:
            raise _LimitError(
                None, None, f"document expands to more than {MAX_NODES} nodes; is this an alias bomb?",
                node.start_mark,
            )
        if node.tag not in _ALLOWED_TAGS:
            raise _LimitError(
                None, None,
                f"tag '{_short_tag(node.tag)}' is not allowed; skills are plain data "
                "(mappings, lists, strings, numbers, booleans)",
                node.start_mark,
            )
        if id(node) in self.stack:
            raise _LimitError(None, None, "recursive alias", node.start_mark)
        self.stack.append(id(node))
        try:
            if isinstance(node, ScalarNode):
                return YScalar(self.span(node), self.scalar(node), node.style is None)
            if isinstance(node, SequenceNode):
                return YSeq(self.span(node), [self.build(item) for item in node.value])
            assert isinstance(node, MappingNode)
            return self.mapping(node)
        finally:
            self.stack.pop()

    def scalar(self, node: ScalarNode) -> object:
        tag, text = node.tag, node.value
        if tag == _STD + "str":
            if node.style is None and _NUMBER_12.match(text):
                return float(text) if any(c in text for c in ".eE") else int(text)
            return text
        if tag == _STD + "timestamp":
            return text
        constructor = _CONSTRUCTOR
        try:
            return {
                _STD + "int": constructor.construct_yaml_int,
                _STD + "float": constructor.construct_yaml_float,
                _STD + "bool": constructor.construct_yaml_bool,
                _STD + "null": constructor.construct_yaml_null,
            }[tag](node)
        except (ValueError, KeyError):
            raise _LimitError(None, None, f"invalid {_short_tag(tag)} value '{text}'", node.start_mark) from None

    def mapping(self, node: MappingNode) -> YMap:
        result = YMap(self.span(node))
        merged: list[YMap] = []
        for key_node, value_node in node.value:
            if key_node.tag == _STD + "merge":
                merged.extend(self.merge_sources(value_node))
                continue
            if not isinstance(key_node, ScalarNode):
                self.problems.error(self.span(key_node), "mapping keys must be plain strings")
                continue
            key = YScalar(self.span(key_node), key_node.value, key_node.style is None)
            if key_node.value in result.items:
                first = result.items[key_node.value][0].span
                self.problems.error(
                    key.span, f"duplicate key '{key_node.value}' (first defined at line {first.line})"
                )
                continue
            result.items[key_node.value] = (key, self.build(value_node))
        for source in merged:  # YAML merge keys: explicit keys win, earlier sources win
            for name, entry in source.items.items():
                result.items.setdefault(name, entry)
        return result

    def merge_sources(self, node: Node) -> list[YMap]:
        built = self.build(node)
        sources = built.items if isinstance(built, YSeq) else [built]
        maps = [s for s in sources if isinstance(s, YMap)]
        if len(maps) != len(sources):
            self.problems.error(built.span, "a merge key '<<' takes a mapping or a list of mappings")
        return maps


_CONSTRUCTOR = SafeConstructor()


def _short_tag(tag: str) -> str:
    return "!!" + tag[len(_STD):] if tag.startswith(_STD) else tag


# -- entry point --------------------------------------------------------------------------------
def read_text(path: str | Path, problems: Problems) -> str | None:
    """The text of the file ``path``, or None with an error added to ``problems`` when it cannot be
    read, is larger than :data:`MAX_FILE_BYTES` or is not UTF-8."""
    file = str(path)
    top = Span(file, 1, 1)
    try:
        with open(path, "rb") as handle:
            data = handle.read(MAX_FILE_BYTES + 1)
    except IsADirectoryError:
        problems.error(top, "is a directory, not a skill file")
        return None
    except OSError as exc:
        problems.error(top, f"cannot read file: {exc.strerror or exc}")
        return None
    if len(data) > MAX_FILE_BYTES:
        problems.error(top, f"file is larger than {MAX_FILE_BYTES // 1024} KiB; "
                            "a skill file is a few hundred lines")
        return None
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        line = data.count(b"\n", 0, exc.start) + 1
        col = exc.start - (data.rfind(b"\n", 0, exc.start) + 1) + 1
        problems.error(
            Span(file, line, col), f"not a UTF-8 text file (byte 0x{data[exc.start]:02x} at offset {exc.start})"
        )
        return None


def read_yaml(path: str | Path, problems: Problems, text: str | None = None) -> YNode | None:
    """Parse ``path`` (or ``text``, reported as ``path``) into a YNode tree.

    Returns None, with an error added to ``problems``, when the file cannot be read or parsed.
    """
    file = str(path)
    top = Span(file, 1, 1)
    if text is None:
        text = read_text(path, problems)
        if text is None:
            return None
    elif len(text.encode("utf-8", "replace")) > MAX_FILE_BYTES:
        problems.error(top, f"file is larger than {MAX_FILE_BYTES // 1024} KiB")
        return None
    if not text.strip() or all(not line.strip() or line.lstrip().startswith("#") for line in text.splitlines()):
        problems.error(top, "empty file: expected a skill (a mapping with robot, states, initial_state, ...)")
        return None

    loader = None
    try:
        loader = _GuardedLoader(text)
        node = loader.get_single_node()
        if node is None:
            problems.error(top, "empty document: expected a skill mapping")
            return None
        return _Builder(file, problems).build(node)
    except yaml.MarkedYAMLError as exc:
        if isinstance(exc, _LimitError) or "expected a single document" in f"{exc.context} {exc.problem}":
            mark = exc.problem_mark or exc.context_mark
            span = Span(file, mark.line + 1, mark.column + 1) if mark else top
            message = exc.problem if isinstance(exc, _LimitError) else \
                "more than one YAML document in the file; a skill is one document"
            problems.error(span, _clean(str(message)))
        else:
            mistake = explain(exc, text)
            problems.error(Span(file, mistake.line, mistake.col), _clean(mistake.message), mistake.hint)
        return None
    except yaml.YAMLError as exc:  # ReaderError (control characters) has no MarkedYAMLError base
        position = getattr(exc, "position", None)
        if position is not None:
            line = text.count("\n", 0, position) + 1
            col = position - (text.rfind("\n", 0, position) + 1) + 1
            span = Span(file, line, col)
        else:
            span = top
        reason = getattr(exc, "reason", None) or str(exc)
        problems.error(span, f"not a readable YAML text file: {reason}")
        return None
    except RecursionError:
        problems.error(top, f"nesting too deep (limit {MAX_DEPTH})")
        return None
    finally:
        if loader is not None:
            loader.dispose()


def _clean(message: str) -> str:
    return " ".join(message.split())
