"""Load a skill file: safe YAML -> checked, merged, resolved :class:`~wbosc.behaviors.format.skill.Skill`.

Pipeline (each stage keeps going after a problem, so one run reports everything); one module of
:mod:`wbosc.behaviors.format.loading` per stage:

1. :mod:`wbosc.controller.yaml_source` reads the file safely into positioned nodes;
2. top-level keys (``loading.skill_file``), the robot (``loading.robot``: its real description and
   Pinocchio model), scene (``loading.scene``), parameters (``loading.parameters``) and templates
   (``loading.templates``) are checked;
3. each state's ``base:`` chain is merged (``loading.inheritance``, cycles reported), ``use:``
   templates are expanded and ``$parameters`` substituted;
4. every state is checked and turned into a :class:`StateSpec` (``loading.states``): task types and
   keys against the task registry's ``CONFIG_SCHEMA`` (``loading.tasks``, ``loading.goals``), names
   against the robot and the scene, each task built once with ``from_config`` on the real robot
   model, internal forces (``loading.internal_forces``), transitions and conditions against the
   states and tasks they name (``loading.transitions``);
5. the state machine is checked (initial state, terminal states, reachability);
6. every goal known before the run is checked against the robot's reach, the support polygon and
   the gaze's range (``loading.reach_checks``: warnings).

Use :func:`load_skill` (raises :class:`SkillError`) or :func:`check_skill` (returns problems).
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import replace
from pathlib import Path

from wbosc.behaviors.format.loading.reach_checks import check_reach
from wbosc.behaviors.format.loading.skill_file import load_file
from wbosc.behaviors.format.skill import Skill
from wbosc.controller.problems import Problem, Problems

__all__ = ["load_skill", "check_skill", "SkillError"]


class SkillError(ValueError):
    """A skill file cannot be loaded; ``problems`` lists every error and warning found."""

    def __init__(self, problems: Iterable[Problem]) -> None:
        self.problems = list(problems)
        super().__init__("\n".join(str(p) for p in self.problems))


def load_skill(path: str | Path, *, registry: Mapping[str, object] | None = None, text: str | None = None) -> Skill:
    """Load and check a skill file; raise :class:`SkillError` listing every error.

    ``registry``: task types (default ``wbosc.primitives.registry.TASK_TYPES``). ``text``: parse this
    instead of reading ``path`` (``path`` is then only used in messages)."""
    skill, problems = check_skill(path, registry=registry, text=text)
    if skill is None:
        raise SkillError(problems)
    return skill


def check_skill(
    path: str | Path, *, registry: Mapping[str, object] | None = None, text: str | None = None
) -> tuple[Skill | None, list[Problem]]:
    """``(skill, problems)``: skill is None when there is at least one error."""
    problems = Problems()
    skill = load_file(str(path), problems, registry, text)  # None whenever there are errors
    if skill is not None:
        if registry is None:
            from wbosc.primitives.registry import TASK_TYPES as registry  # noqa: PLC0415 (as load_file does)
        assert registry is not None  # given, or the default just imported
        check_reach(skill, problems, registry)
        skill = replace(skill, warnings=tuple(problems.warnings))
    return skill, problems.sorted()
