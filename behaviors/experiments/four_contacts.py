"""Seed Fig. 12: the compliant four-contact stance on a moving table.

The skill and its benchmark scenario (``yaml_skills/lean_on_table.yaml``, ``wbosc bench
--scenario four-contacts``) belong to the compliant multi-contact work (issue 7). Until they are
part of this tree the experiment reports itself as not available: it never passes.
"""

from __future__ import annotations

from pathlib import Path

from wbosc.behaviors.experiments.result import ExperimentResult, Target
from wbosc.behaviors.experiments.skills import SKILLS_DIR

SKILL = SKILLS_DIR / "lean_on_table.yaml"

SEED_FIGURE = "Fig. 12"
TITLE = "four contacts, moving table"
SEED_RESULT = ("left hand - right foot tension tracks a sinusoid with errors around 0.3 N (max) while the table "
               "is pivoted; CoM error below 0.1 mm")
TARGETS = [
    Target("tension_err_max_n", "<", 0.5),
    Target("com_err_max_mm", "<", 0.1),
    Target("contacts_lost", "==", 0),
]


def run(out: Path, quiet: bool = True) -> ExperimentResult:
    return ExperimentResult(
        "fig12", {}, TARGETS, "not available", out, available=False,
        reason=f"the four-contact skill ({SKILL.relative_to(SKILLS_DIR.parent)}) and `wbosc bench --scenario "
               "four-contacts` (compliant multi-contact, issue 7) are not in this tree yet")
