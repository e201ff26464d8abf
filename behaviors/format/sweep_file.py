"""Load what ``wbosc sweep FILE`` runs: a skill with its own ``sweep:``, or a sweep file naming a skill.

A sweep file is a small YAML mapping::

    skill: ../stand.yaml            # relative to this file
    description: the largest push stand.yaml survives, per direction
    sweep: {grid: {push.magnitude: [...], push.direction: [...]}, set: {...}}
    expect: {fell: false}           # optional: replaces the skill's expectations in these cases

Problems are reported like the skill format's (``file:line:col``, with hints); the skill it names
is loaded and checked too.
"""

from __future__ import annotations

from pathlib import Path
from typing import cast

from wbosc.behaviors.format.loader import SkillError, load_skill
from wbosc.behaviors.format.loading.context import Context
from wbosc.behaviors.format.loading.expectations import load_expectations
from wbosc.behaviors.format.loading.nodes import check_keys, string
from wbosc.behaviors.format.loading.sweeps import load_sweep
from wbosc.behaviors.format.robot_names import robot_names
from wbosc.behaviors.format.skill import Skill
from wbosc.behaviors.format.sweeps import SWEEP_FILE_KEYS, SweepFile
from wbosc.controller.problems import Problems
from wbosc.controller.yaml_source import YMap, YNode, YScalar, kind, read_yaml

__all__ = ["is_sweep_file", "load_sweep_target"]


def is_sweep_file(text: str) -> bool:
    """Whether YAML ``text`` looks like a sweep file (a top-level ``skill:`` key) rather than a skill."""
    return any(line.startswith("skill:") for line in text.splitlines())


def load_sweep_target(path: str | Path) -> tuple[Skill, SweepFile]:
    """The skill and its sweep, from a skill with ``sweep:`` or from a sweep file; raises
    :class:`SkillError` (every problem, ``file:line:col``) when either cannot be loaded or there is
    no sweep."""
    path = str(path)
    try:
        text = Path(path).read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError):
        text = None  # read_yaml reports it
    if text is None or not is_sweep_file(text):
        skill = load_skill(path)
        if skill.sweep is None:
            problems = Problems()
            problems.error(skill.span, "this skill has no sweep: block and is not a sweep file (skill: PATH, sweep:)",
                           "add `sweep: {grid: {seed: {range: [0, 10]}}}` or write a sweep file naming the skill")
            raise SkillError(problems.items)
        return skill, SweepFile(skill.name, path, path, skill.sweep, None, skill.description, skill.span)
    return _load_sweep_file(path, text)


def _load_sweep_file(path: str, text: str) -> tuple[Skill, SweepFile]:
    problems = Problems()
    ctx = Context(path, problems)
    root = read_yaml(path, problems, text)
    if root is not None and not isinstance(root, YMap):
        ctx.err(root, f"a sweep file is a mapping (skill:, sweep:, ...), got {kind(root)}")
    if root is None or not isinstance(root, YMap):
        raise SkillError(problems.sorted())
    check_keys(ctx, root, SWEEP_FILE_KEYS, "the sweep file")
    for key in ("skill", "sweep"):
        if key not in root:
            ctx.err(root, f"missing required top-level key '{key}'")
    skill_name = string(ctx, root.get("skill"), "skill")
    if skill_name is None:
        raise SkillError(problems.sorted())
    skill_path = str((Path(path).parent / skill_name).resolve())
    if not Path(skill_path).is_file():
        ctx.err(cast(YNode, root.get("skill")), f"skill: no such file {skill_path}",
                "the path is relative to this sweep file")
        raise SkillError(problems.sorted())
    skill = load_skill(skill_path)  # its own problems, in its own file
    ctx.robot = robot_names(skill.robot)
    ctx.scene_names = [entry.name for entry in skill.scene]
    ctx.moving_objects = [entry.name for entry in skill.scene if entry.motion is not None]
    sweep = load_sweep(ctx, root.get("sweep"))
    expectations = load_expectations(ctx, root.get("expect"), skill.states) if "expect" in root else None
    if problems.errors or sweep is None:
        raise SkillError(problems.sorted())
    name = root.get("name")
    description = root.get("description")
    return skill, SweepFile(
        name=str(name.value) if isinstance(name, YScalar) else Path(path).stem,
        path=path,
        skill_path=skill_path,
        sweep=sweep,
        expectations=expectations,
        description=str(description.value) if isinstance(description, YScalar) else "",
        span=root.span,
    )
