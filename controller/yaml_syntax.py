"""YAML syntax errors in an author's words: where the mistake is, and how to mend it.

PyYAML reports where its parser gave up, which is often a line after the mistake (a key without
its colon is found on the next line) and always in parser terms ("expected <block end>, but found
'<block mapping start>'"). :func:`explain` turns the common slips of hand-written YAML into a
position on the line that holds the mistake and a hint: indentation that matches no sibling, a
missing ``:``, a tab, a bracket or quote never closed, a list item without a space after its dash.
Anything else keeps PyYAML's own wording, with its position.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

import yaml


@dataclass(frozen=True)
class SyntaxExplanation:
    """A syntax error: 1-based line and column of the mistake, what is wrong, how to mend it."""

    line: int
    col: int
    message: str
    hint: str = ""


def _indent(line: str) -> int:
    return len(line) - len(line.lstrip(" "))


def _significant(lines: list[str], index: int) -> bool:
    text = lines[index].strip() if 0 <= index < len(lines) else ""
    return bool(text) and not text.startswith("#")


def _sibling_indents(lines: list[str], index: int) -> list[int]:
    """The indentation of the significant lines before line ``index`` (0-based), nearest first,
    each level once: the levels this line could have meant."""
    levels: list[int] = []
    for before in range(index - 1, -1, -1):
        if _significant(lines, before):
            level = _indent(lines[before])
            if level not in levels:
                levels.append(level)
            if level == 0:
                break
    return levels


def _mark(exc: yaml.MarkedYAMLError, attribute: str) -> tuple[int, int] | None:
    mark = getattr(exc, attribute, None)
    return (mark.line, mark.column) if mark is not None else None


def explain(exc: yaml.MarkedYAMLError, text: str) -> SyntaxExplanation:
    """The mistake behind PyYAML's ``exc`` raised on ``text``."""
    lines = text.splitlines()
    problem = " ".join(str(exc.problem or "").split())
    context = " ".join(str(exc.context or "").split())
    at = _mark(exc, "problem_mark") or _mark(exc, "context_mark") or (0, 0)
    started = _mark(exc, "context_mark")
    line, col = at
    source = lines[line] if 0 <= line < len(lines) else ""

    if "'\\t'" in problem or (source[:col + 1].count("\t") and "cannot start any token" in problem):
        return SyntaxExplanation(line + 1, source.find("\t") + 1 if "\t" in source else col + 1,
                                 "a tab character in the indentation",
                                 "YAML indents with spaces only: replace the tab with spaces")

    if "could not find expected ':'" in problem and started is not None:
        key_line = lines[started[0]] if started[0] < len(lines) else ""
        written = key_line.strip()
        words = written.split(None, 1)
        mend = f"`{words[0]}: {words[1]}`" if len(words) == 2 else f"`{written}:`"
        return SyntaxExplanation(started[0] + 1, started[1] + 1, f"`{written}` has no ':' after its key",
                                 f"write {mend}")

    if "expected <block end>" in problem and 0 <= line < len(lines):
        here = _indent(source)
        levels = _sibling_indents(lines, line)
        nearest = [max((level for level in levels if level > here), default=None, key=lambda level: -level),
                   max((level for level in levels if level < here), default=None)]
        options = " or ".join(str(level) for level in nearest if level is not None)
        hint = (f"indent it by {options} spaces, like the keys it belongs with" if options
                else "align it with the keys it belongs with")
        return SyntaxExplanation(line + 1, here + 1,
                                 f"this line is indented by {here} spaces, which matches none of the keys above it",
                                 hint)

    flow = re.search(r"flow (sequence|mapping)", context)
    if flow and started is not None and started[0] != line:
        opener, closer, what = ("[", "]", "list") if flow.group(1) == "sequence" else ("{", "}", "mapping")
        return SyntaxExplanation(started[0] + 1, started[1] + 1,
                                 f"the '{opener}' opened here is not closed on its line",
                                 f"close it with '{closer}' (or continue the {what} on the next lines, "
                                 f"indented, and close it there)")

    if "quoted scalar" in context and started is not None:
        quote = lines[started[0]][started[1]] if started[1] < len(lines[started[0]]) else "'"
        return SyntaxExplanation(started[0] + 1, started[1] + 1, f"the quote {quote} opened here is never closed",
                                 f"end the text with {quote} on the same line")

    if "mapping values are not allowed here" in problem:
        dash = re.match(r"\s*-(?=[^\s-])", source)
        if dash:
            return SyntaxExplanation(line + 1, dash.end(), "a list item's '-' needs a space after it",
                                     f"write `- {source[dash.end():].strip()}`")
        return SyntaxExplanation(line + 1, col + 1, "a second ': ' on this line",
                                 "put quotes around a value that contains ': ', or break the line into keys")

    message = f"invalid YAML: {problem}" if problem else "invalid YAML"
    if context and started is not None and started != at:
        message += f" ({context} started at line {started[0] + 1})"
    elif context:
        message += f" ({context})"
    return SyntaxExplanation(line + 1, col + 1, message)
