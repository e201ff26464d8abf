"""The experiments, by the key ``--only`` and ``--json`` use: one module per seed figure."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from types import ModuleType

from wbosc.behaviors.tools.experiments import (
    box_teleop,
    fast_obstacles,
    four_contacts,
    joint_lock,
    reach_feasibility,
    screwgun,
)
from wbosc.behaviors.tools.experiments.result import ExperimentResult
from wbosc.behaviors.tools.experiments.skills import SKILLS_DIR


@dataclass(frozen=True)
class Experiment:
    """One seed figure: what the seed shows and how we measure it (``run(out, quiet)``)."""

    name: str
    seed_figure: str
    title: str
    seed_result: str
    skill: str  # the shipped skill it runs, relative to the source tree
    run: Callable[[Path, bool], ExperimentResult]

    @classmethod
    def of(cls, name: str, module: ModuleType) -> Experiment:
        skill = Path(module.SKILL)
        return cls(name, module.SEED_FIGURE, module.TITLE, module.SEED_RESULT,
                   str(skill.relative_to(SKILLS_DIR.parent)), module.run)


EXPERIMENTS: dict[str, Experiment] = {
    experiment.name: experiment
    for experiment in (
        Experiment.of("fig4", screwgun),
        Experiment.of("fig8", joint_lock),
        Experiment.of("fig10", reach_feasibility),
        Experiment.of("fig12", four_contacts),
        Experiment.of("fig13", fast_obstacles),
        Experiment.of("fig14", box_teleop),
    )
}
