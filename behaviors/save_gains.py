"""Write gains tuned live back into the skill file, keeping its comments and layout.

The file is re-loaded first (:func:`wbosc.behaviors.loader.load_skill`), so the spans are those of the
text on disk. Each tuned ``(state, task)`` is looked up in its state; its gains (``kp`` / ``kd``,
or a force task's ``ki`` / ``kp`` / ``kv``) are replaced where the value is written (``TaskSpec.locations[key]``, possibly in a base state or a
template: then every state sharing that text gets the value), or inserted into the task's own
mapping (``TaskSpec.span``) when the file relied on a default. A gain is only written when the
file has it or the tuned value differs from the default (``kd``: ``2 sqrt(kp)``; ``ki``, ``kv``:
the task type's schema default). The edit is a ruamel.yaml
round trip (comments, key order, flow style and indentation are kept); the new file replaces the
old one atomically.
"""

from __future__ import annotations

import io
import os
import tempfile
from collections.abc import Iterator, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from ruamel.yaml import YAML
from ruamel.yaml.comments import CommentedMap, CommentedSeq
from ruamel.yaml.util import load_yaml_guess_indent

from wbosc.behaviors.loader import SkillError, load_skill
from wbosc.behaviors.runner import spec_gains
from wbosc.behaviors.skill import TaskSpec

SIGNIFICANT_DIGITS = 6


@dataclass(frozen=True)
class TunedGains:
    """Gains in force for a task in a state (one value per task coordinate); None for a gain the
    task does not have (a force task has no ``kd``, a motion task no ``ki`` / ``kv``)."""

    kp: np.ndarray | None = None
    kd: np.ndarray | None = None
    ki: np.ndarray | None = None
    kv: np.ndarray | None = None


def _number(value: float) -> int | float:
    rounded = float(f"{value:.{SIGNIFICANT_DIGITS}g}")
    return int(rounded) if rounded.is_integer() and abs(rounded) < 1e15 else rounded


def _plain(values: np.ndarray) -> int | float | list[int | float]:
    rounded = [_number(v) for v in np.asarray(values, dtype=float).reshape(-1)]
    return rounded[0] if all(v == rounded[0] for v in rounded) else rounded


def _mapping_indent(text: str) -> int:
    """Indentation step of nested block mappings (a key line under a ``key:`` line)."""
    lines = [line for line in text.splitlines() if line.strip() and not line.lstrip().startswith("#")]
    steps = []
    for parent, child in zip(lines, lines[1:]):
        if parent.split("#", 1)[0].rstrip().endswith(":") and not child.lstrip().startswith("- "):
            step = (len(child) - len(child.lstrip())) - (len(parent) - len(parent.lstrip()))
            if parent.lstrip().startswith("- "):
                step -= 2
            if step > 0:
                steps.append(step)
    return min(steps) if steps else 2


def _mappings(node: Any) -> Iterator[CommentedMap]:
    if isinstance(node, CommentedMap):
        yield node
        for value in node.values():
            yield from _mappings(value)
    elif isinstance(node, CommentedSeq):
        for item in node:
            yield from _mappings(item)


def _find_value_owner(root: Any, key: str, line: int, col: int) -> CommentedMap:
    for mapping in _mappings(root):
        if key in mapping and tuple(mapping.lc.value(key)) == (line, col):
            return mapping
    raise ValueError(f"cannot find '{key}' at line {line + 1}, column {col + 1}")


def _find_mapping(root: Any, line: int, col: int) -> CommentedMap:
    for mapping in _mappings(root):
        if (mapping.lc.line, mapping.lc.col) == (line, col):
            return mapping
    raise ValueError(f"cannot find the task mapping at line {line + 1}, column {col + 1}")


def _edits(spec: TaskSpec, tuned: TunedGains) -> dict[str, object]:
    """The keys to write for one task: each gain the file has or that differs from its default."""
    edits: dict[str, object] = {}
    if tuned.kp is not None and ("kp" in spec.locations or not np.allclose(tuned.kp, spec.kp)):
        edits["kp"] = _plain(tuned.kp)
    if tuned.kd is not None and ("kd" in spec.locations or tuned.kp is None
                                 or not np.allclose(tuned.kd, 2.0 * np.sqrt(tuned.kp), rtol=1e-6)):
        edits["kd"] = _plain(tuned.kd)
    configured = spec_gains(spec, ("ki", "kv"))
    for name in ("ki", "kv"):
        value = getattr(tuned, name)
        if value is not None and (name in spec.locations or not np.allclose(value, configured[name])):
            edits[name] = _plain(value)
    return edits


def render(path: str | Path, tuned: Mapping[tuple[str, str], TunedGains]) -> tuple[str, list[str]]:
    """The new file text and one line per change (nothing is written)."""
    path = Path(path)
    try:
        skill = load_skill(path)
    except SkillError as exc:
        raise ValueError(f"cannot save gains: {path.name} does not load ({exc})") from None
    text = path.read_text(encoding="utf-8")
    document, sequence_indent, block_seq_indent = load_yaml_guess_indent(text)
    changes = []
    for (state_name, task_name), gains in sorted(tuned.items()):
        state = skill.states.get(state_name)
        try:
            spec = state.task(task_name) if state is not None else None
        except KeyError:
            spec = None
        if spec is None:
            changes.append(f"skipped {state_name}/{task_name}: not in the file any more")
            continue
        previous = None
        for key, value in _edits(spec, gains).items():
            if key in spec.locations:
                span = spec.locations[key]
                _find_value_owner(document, key, span.line - 1, span.col - 1)[key] = value
                where = f"line {span.line}"
            else:
                mapping = _find_mapping(document, spec.span.line - 1, spec.span.col - 1)
                after = [k for k in (previous, "kp", "type", "name") if k in mapping]
                position = list(mapping).index(after[0]) + 1 if after else len(mapping)
                mapping.insert(position, key, value)
                previous = key
                where = f"inserted near line {spec.span.line}"
            changes.append(f"{state_name}/{task_name}: {key} = {value} ({where})")
    yaml = YAML()
    yaml.preserve_quotes = True
    yaml.width = 4096
    yaml.indent(mapping=_mapping_indent(text), sequence=sequence_indent, offset=block_seq_indent or 0)
    buffer = io.StringIO()
    yaml.dump(document, buffer)
    return buffer.getvalue(), changes


def save_gains(path: str | Path, tuned: Mapping[tuple[str, str], TunedGains]) -> str:
    """Write ``tuned`` into the skill file; returns a one-paragraph summary."""
    path = Path(path)
    if not tuned:
        return "no gains were changed: nothing to save"
    new_text, changes = render(path, tuned)
    handle, temporary = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(handle, "w", encoding="utf-8") as out:
            out.write(new_text)
        os.replace(temporary, path)
    except OSError as exc:
        Path(temporary).unlink(missing_ok=True)
        raise ValueError(f"cannot write {path}: {exc.strerror or exc}") from None
    return f"saved gains to {path.name}: " + "; ".join(changes)
