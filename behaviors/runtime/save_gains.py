"""Write gains tuned live back into the skill file, changing nothing but those gain values.

The file is re-loaded first (:func:`wbosc.behaviors.format.loader.load_skill`), so the spans are those of
the text on disk. Each tuned ``(state, task)`` is looked up in its state; a gain the operator
changed (``kp`` / ``kd``, or a force task's ``ki`` / ``kp`` / ``kv``; None in :class:`TunedGains`:
not changed, not written) and that differs from what the file gives (written, or the default:
``kd`` ``2 sqrt(kp)``, ``ki``, ``kv`` the task type's schema default) is written where the tuned
state defines it:

* replaced where the value is written (``TaskSpec.locations[key]``) when that is in the state's
  own block (states inheriting it from there change too: the summary names them);
* otherwise (a default, or a value written in a base state, which other states share) inserted
  into the state's own entry of the task (``TaskSpec.span``) or, when the state only inherits the
  task, added to its ``tasks:`` list as ``- {name: task, kp: ...}``: the base is never changed.
A state's internal-force feedback gains (``internal_forces: {kp, ki, limit}``) are replaced where
the file writes them (``InternalForceSpec.locations``); one the file does not write is not
inserted but reported as skipped.

The edit is a splice of the file's own text: only the characters of the values written change,
in the style they were written (``400.0`` replaced by ``300.0``, not ``300``; an inserted key adds
one ``key: value`` entry in the mapping's own style, block or flow); every other byte — comments, quoting, flow lists, ``null``s, line endings, a byte-order mark — is kept.
The new text must load and give back the written gains before anything is written. The file is
replaced atomically (a temporary file in the same folder, then a rename), and a symbolic link is
kept: its target is what gets replaced, with its permissions.
"""  # noqa: E501 (docstring: rewrapping would change its text)

from __future__ import annotations

import codecs
import os
import re
import stat
import tempfile
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from wbosc.behaviors.format.loader import SkillError, check_skill, load_skill
from wbosc.behaviors.format.loading.default_limits import NAME as SKILL_WIDE_LIMITS
from wbosc.behaviors.format.skill import Skill, TaskSpec
from wbosc.behaviors.runtime.state_runtime import spec_gains
from wbosc.controller.problems import Problems, Span
from wbosc.controller.yaml_source import YMap, YNode, YSeq, read_yaml
from wbosc.primitives.policies import critical_damping

SIGNIFICANT_DIGITS = 6
_LINE_BREAK = re.compile(r"\r\n|[\r\n\x85\u2028\u2029]")  # what PyYAML counts as a line break


@dataclass(frozen=True)
class TunedGains:
    """Gains in force for a task in a state (one value per task coordinate); None for a gain the
    task does not have (a force task has no ``kd``, a motion task no ``ki`` / ``kv``)."""

    kp: np.ndarray | None = None
    kd: np.ndarray | None = None
    ki: np.ndarray | None = None
    kv: np.ndarray | None = None


def _number(value: float, as_float: bool = False) -> int | float:
    """A gain rounded to :data:`SIGNIFICANT_DIGITS`; written as an integer when it is one, unless
    ``as_float`` (the file wrote the value it replaces as ``400.0``: the new one reads ``300.0``)."""
    rounded = float(f"{value:.{SIGNIFICANT_DIGITS}g}")
    return int(rounded) if rounded.is_integer() and abs(rounded) < 1e15 and not as_float else rounded


def _value_text(values: np.ndarray, as_list: bool, as_float: bool = False) -> str:
    """YAML text of a gain: one number when all coordinates agree (unless ``as_list``), else a flow list."""
    numbers = [_number(v, as_float) for v in np.asarray(values, dtype=float).reshape(-1)]
    if not as_list and all(n == numbers[0] for n in numbers):
        return repr(numbers[0])
    return "[" + ", ".join(repr(n) for n in numbers) + "]"


def _written_as_float(text: str) -> bool:
    """Whether a number (or list) of the file is written with a decimal point or an exponent."""
    return any(c in text for c in ".eE")


class _Text:
    """The file's text with (line, column) -> offset conversion in PyYAML's counting."""

    def __init__(self, text: str) -> None:
        self.text = text
        self.line_starts = [0] + [match.end() for match in _LINE_BREAK.finditer(text)]
        self.newline = "\r\n" if "\r\n" in text else "\n"

    def offset(self, line: int, col: int) -> int:
        return self.line_starts[line - 1] + col - 1

    def line_end(self, offset: int) -> int:
        """Offset of the line break ending the line that holds ``offset``."""
        match = _LINE_BREAK.search(self.text, offset)
        return match.start() if match else len(self.text)


def _mapping_at(node: YNode | None, span: Span) -> YMap | None:
    """The mapping node of the file that starts where ``span`` starts."""
    if isinstance(node, YMap):
        if (node.span.line, node.span.col) == (span.line, span.col):
            return node
        children = [value for _, value in node.items.values()]
    else:
        children = getattr(node, "items", None) or []
    for child in children:
        found = _mapping_at(child, span)
        if found is not None:
            return found
    return None


def _wanted(spec: TaskSpec, tuned: TunedGains) -> dict[str, np.ndarray]:
    """The gains to write for one task: those tuned (not None) whose value differs from what the
    file gives (written or by default; an unwritten ``kd`` is ``2 sqrt(kp)`` of the saved ``kp``).
    A gain tuned back to the file's value is not touched."""
    wanted: dict[str, np.ndarray] = {}
    if tuned.kp is not None and not np.allclose(tuned.kp, spec.kp):
        wanted["kp"] = tuned.kp
    if tuned.kd is not None:
        kp = wanted["kp"] if "kp" in wanted else np.asarray(spec.kp, dtype=float)
        kd_in_file = spec.kd if "kd" in spec.locations else critical_damping(kp)
        if not np.allclose(tuned.kd, kd_in_file, rtol=1e-6):
            wanted["kd"] = tuned.kd
    configured = spec_gains(spec, ("ki", "kv"))
    for name in ("ki", "kv"):
        value = getattr(tuned, name)
        if value is not None and not np.allclose(value, configured[name]):
            wanted[name] = value
    return wanted


def _inside(span: Span, block: Span) -> bool:
    """Whether ``span`` starts within the lines of ``block`` (a state's mapping) in the same file."""
    return span.file == block.file and block.line <= span.line and (span.line < block.end_line or block.end_line == 0)


def _sharing(skill: Skill, tuned_state: str, task_name: str, key: str, span: Span) -> list[str]:
    """The other states whose ``task_name`` reads ``key`` from ``span``: a save there changes them too."""
    return [name for name, state in skill.states.items() if name != tuned_state and not state.abstract
            and (spec := _spec(skill, name, task_name)) is not None and spec.locations.get(key) == span]


class _Splicer:
    """Collects replacements and insertions as (start, end, text) and applies them together."""

    def __init__(self, text: _Text, tree: YNode | None) -> None:
        self.text, self.tree = text, tree
        self.edits: dict[tuple[int, int], str] = {}

    def replace(self, span: Span, values: np.ndarray) -> str:
        start, end = self.text.offset(span.line, span.col), self.text.offset(span.end_line, span.end_col)
        old = self.text.text[start:end]
        new = _value_text(values, as_list=old.lstrip().startswith(("[", "-")), as_float=_written_as_float(old))
        self.edits[(start, end)] = new
        return new

    def add_task_entry(self, state_span: Span, task_name: str, entries: list[tuple[str, np.ndarray]]) -> str:
        """Add ``- {name: task_name, key: value, ...}`` at the end of the block list ``tasks:`` of
        the state whose mapping starts at ``state_span`` (it overrides those keys of the inherited
        task there, and only there); returns the text added. ValueError when the state has no
        block ``tasks:`` list to add it to."""
        state = _mapping_at(self.tree, state_span)
        tasks = state.get("tasks") if state is not None else None
        if not isinstance(tasks, YSeq) or not tasks.items or \
                self.text.text[self.text.offset(tasks.span.line, tasks.span.col)] != "-":
            raise ValueError("it has no block 'tasks:' list to add the task to")
        entry = "- {" + ", ".join([f"name: {task_name}"] + [f"{key}: {_value_text(values, as_list=False)}"
                                                           for key, values in entries]) + "}"
        self._after(tasks.items[-1], " " * (tasks.span.col - 1), [entry])
        return entry

    def _after(self, last: YNode, indent: str, lines: list[str]) -> None:
        """Insert ``lines`` at ``indent`` after the line where the node ``last`` ends."""
        text = self.text
        after = text.offset(last.span.end_line, last.span.end_col)
        if last.span.end_col == 1:  # a block value ends where the next line starts
            self.edits[(after, after)] = "".join(f"{indent}{line}{text.newline}" for line in lines)
        else:
            end = text.line_end(after)
            self.edits[(end, end)] = "".join(f"{text.newline}{indent}{line}" for line in lines)

    def insert(self, spec: TaskSpec, entries: list[tuple[str, np.ndarray]]) -> list[str]:
        """Add ``key: value`` entries to the task's mapping, after its ``kp``, else its ``type``,
        else its ``name``, else its last entry; returns the texts inserted."""
        mapping = _mapping_at(self.tree, spec.span)
        if mapping is None or not mapping.items:
            raise ValueError(f"cannot find the mapping of task '{spec.name}' at line {spec.span.line}")
        text = self.text
        anchor = next((key for key in ("kp", "type", "name") if key in mapping.items), list(mapping.items)[-1])
        last = mapping.items[anchor][1]
        after = text.offset(last.span.end_line, last.span.end_col)
        pairs = [f"{key}: {_value_text(values, as_list=False)}" for key, values in entries]
        if text.text[text.offset(mapping.span.line, mapping.span.col)] == "{":  # flow: {.., kp: 1, kd: 2}
            self.edits[(after, after)] = "".join(f", {pair}" for pair in pairs)
        else:  # block: one line per entry, at the mapping's indentation, after the anchor's line
            self._after(last, " " * (mapping.span.col - 1), pairs)
        return pairs

    def result(self) -> str:
        out = self.text.text
        for (start, end), new in sorted(self.edits.items(), reverse=True):
            out = out[:start] + new + out[end:]
        return out


def _spec(skill: Skill, state_name: str, task_name: str) -> TaskSpec | None:
    state = skill.states.get(state_name)
    try:
        return state.task(task_name) if state is not None else None
    except KeyError:
        return None


def render(path: str | Path, tuned: Mapping[tuple[str, str], TunedGains],
           internal: Mapping[str, Mapping[str, float]] | None = None) -> tuple[str, list[str]]:
    """The new file text and one line per change (nothing is written). ``internal``: tuned
    internal-force gains by state (``kp`` / ``ki`` / ``limit``)."""
    path = Path(path)
    try:
        skill = load_skill(path)
    except SkillError as exc:
        raise ValueError(f"cannot save gains: {path.name} does not load ({exc})") from None
    source = _Text(path.read_bytes().decode("utf-8-sig"))
    splicer = _Splicer(source, read_yaml(path, Problems(), text=source.text))
    changes = []
    written: dict[tuple[str, str], dict[str, np.ndarray]] = {}
    for (state_name, task_name), gains in sorted(tuned.items()):
        spec = _spec(skill, state_name, task_name)
        if spec is None:
            changes.append(f"skipped {state_name}/{task_name}: not in the file any more")
            continue
        state_span = skill.states[state_name].span
        if spec.name == SKILL_WIDE_LIMITS and not _inside(spec.span, state_span):
            changes.append(f"skipped {state_name}/{task_name}: the skill-wide joint limits (`joint_limits:` at "
                           "the top); write their kp, kd there")
            continue
        own_entry = _inside(spec.span, state_span)  # the state writes an entry of the task itself
        wanted = _wanted(spec, gains)
        missing = []
        for key, values in wanted.items():
            span = spec.locations.get(key)
            if span is not None and span.file != str(path):
                changes.append(f"skipped {state_name}/{task_name}: its {key} is written in {span.file}")
            elif span is not None and _inside(span, state_span):
                text = splicer.replace(span, values)
                also = _sharing(skill, state_name, task_name, key, span)
                changes.append(f"{state_name}/{task_name}: {key} = {text} (line {span.line}"
                               + (f"; also changes {', '.join(also)}, which inherit it)" if also else ")"))
            else:  # not written, or written in a base state: written in the tuned state's own entry
                missing.append((key, values))
        if missing and own_entry:
            for pair in splicer.insert(spec, missing):
                changes.append(f"{state_name}/{task_name}: {pair.replace(': ', ' = ', 1)} (inserted near line "
                               f"{spec.span.line})")
        elif missing:
            try:
                entry = splicer.add_task_entry(state_span, task_name, missing)
                changes.append(f"{state_name}/{task_name}: added '{entry}' to the tasks of '{state_name}' (line "
                               f"{state_span.line}; its base's entry is unchanged)")
            except ValueError as exc:
                keys = ", ".join(key for key, _ in missing)
                changes.append(f"skipped {state_name}/{task_name} {keys}: written in a base state, and "
                               f"'{state_name}' cannot take its own entry ({exc})")
                wanted = {key: value for key, value in wanted.items() if key not in keys.split(", ")}
        written[(state_name, task_name)] = wanted
    written_internal = {state_name: _splice_internal(skill, path, splicer, state_name, gains, changes)
                        for state_name, gains in sorted((internal or {}).items())}
    new_text = splicer.result()
    _check_written(path, new_text, written, written_internal)
    return new_text, changes


def _splice_internal(skill: Skill, path: Path, splicer: _Splicer, state_name: str, gains: Mapping[str, float],
                     changes: list[str]) -> dict[str, float]:
    """Replace a state's internal-force gains where the file writes them; the gains written."""
    state = skill.states.get(state_name)
    if state is None:
        changes.append(f"skipped {state_name}/internal_forces: not in the file any more")
        return {}
    spec, written = state.internal_forces, {}
    for key, value in gains.items():
        span = spec.locations.get(key)
        if span is None:
            if not np.isclose(value, getattr(spec, key)):
                changes.append(f"skipped {state_name}/internal_forces: {key} is not written in the file "
                               f"(add 'internal_forces: {{{key}: ...}}' to the state to save it)")
        elif span.file != str(path):
            changes.append(f"skipped {state_name}/internal_forces: its {key} is written in {span.file}")
        else:
            text = splicer.replace(span, np.array([value]))
            changes.append(f"{state_name}/internal_forces: {key} = {text} (line {span.line})")
            written[key] = value
    return written


def _check_written(path: Path, new_text: str, written: dict[tuple[str, str], dict[str, np.ndarray]],
                   internal: dict[str, dict[str, float]]) -> None:
    """The new text must load and give back every gain written (a last check before writing)."""
    skill, problems = check_skill(path, text=new_text)
    if skill is None:
        first = next((str(p) for p in problems if p.severity == "error"), "?")
        raise ValueError(f"cannot save gains: the edited {path.name} would not load ({first}); the file is unchanged")
    tolerance = 10.0 ** (1 - SIGNIFICANT_DIGITS)
    for (state_name, task_name), wanted in written.items():
        spec = _spec(skill, state_name, task_name)
        read = spec_gains(spec, tuple(wanted)) if spec is not None else {}
        for key, values in wanted.items():
            if spec is None or not np.allclose(read[key], values, rtol=tolerance, atol=0.0):
                raise ValueError(f"cannot save gains: {state_name}/{task_name} {key} would not read back; "
                                 "the file is unchanged")
    for state_name, gains in internal.items():
        state = skill.states.get(state_name)
        for key, value in gains.items():
            if state is None or not np.isclose(getattr(state.internal_forces, key), value, rtol=tolerance, atol=0.0):
                raise ValueError(f"cannot save gains: {state_name}/internal_forces {key} would not read back; "
                                 "the file is unchanged")


def warm_up_helper() -> None:
    """What the engine's file helper process runs first: unpickling this function imports this
    module and the loader, all that saving gains and checking an edit need (and nothing of the
    engine)."""


def save_gains(path: str | Path, tuned: Mapping[tuple[str, str], TunedGains],
               internal: Mapping[str, Mapping[str, float]] | None = None) -> str:
    """Write ``tuned`` (and the internal-force gains ``internal``, by state) into the skill file;
    returns a one-paragraph summary."""
    path = Path(path)
    if not tuned and not internal:
        return "no gains were changed: nothing to save"
    new_text, changes = render(path, tuned, internal)
    target = Path(os.path.realpath(path))  # a symbolic link stays one: its target is replaced
    bom = codecs.BOM_UTF8 if target.read_bytes().startswith(codecs.BOM_UTF8) else b""
    handle, temporary = tempfile.mkstemp(dir=target.parent, prefix=f".{target.name}.", suffix=".tmp")
    try:
        with os.fdopen(handle, "wb") as out:
            out.write(bom + new_text.encode("utf-8"))
            out.flush()
            os.fsync(out.fileno())
        os.chmod(temporary, stat.S_IMODE(target.stat().st_mode))
        os.replace(temporary, target)
    except OSError as exc:
        Path(temporary).unlink(missing_ok=True)
        raise ValueError(f"cannot write {path}: {exc.strerror or exc}") from None
    return f"saved gains to {path.name}: " + "; ".join(changes)
