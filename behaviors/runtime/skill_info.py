"""A skill's state machine as plain data: what GUIs draw (the wire's SKILL_INFO, a recording's
``skill_info.json``)."""

from __future__ import annotations

from typing import Any

from wbosc.behaviors.format.skill import Skill
from wbosc.behaviors.runtime.conditions import describe


def skill_info(skill: Skill, path: str, teleop_targets: list[str]) -> dict[str, Any]:
    """Name, file, initial, runnable and terminal states, and every transition as
    ``[from, to, condition text ("timeout" for on_timeout), needs confirmation]``."""
    return {
        "name": skill.name,
        "path": path,
        "initial_state": skill.initial_state,
        "states": skill.runnable_states(),
        "terminal": list(skill.terminal),
        "transitions": [
            [source, target, describe(t.when) if t is not None else "timeout", bool(t and t.confirm)]
            for source, target, t in skill.graph()
        ],
        "teleop_targets": teleop_targets,
    }
