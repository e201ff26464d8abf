"""When a task counts as infeasible (Eq 45) and the directions it cannot move in (seed Fig. 10).

A skill says what κ it takes for infeasible: the ``condition`` of its ``infeasible`` transitions.
The same threshold decides, in telemetry and logs, when a task is reported infeasible and which
of its singular directions are reported as uncontrollable: those whose singular value is below
the largest one divided by the threshold (``σ_i < σ_1 / κ_max``; at least the weakest one once
κ passes the threshold).
"""

from __future__ import annotations

import numpy as np

from wbosc.behaviors.format.condition import walk_conditions
from wbosc.behaviors.format.conditions.infeasible import Infeasible
from wbosc.behaviors.format.skill import Skill
from wbosc.controller.engine import WholeBodyController
from wbosc.controller.torque_command import TorqueCommand
from wbosc.primitives.action_primitive import ActionPrimitive

#: κ above which a task no skill transition names is reported infeasible.
INFEASIBLE_CONDITION = 1e3


def condition_limits(skill: Skill) -> dict[str, float]:
    """Per task name, the smallest ``infeasible`` condition any state's transition names it with."""
    limits: dict[str, float] = {}
    for state in skill.states.values():
        for transition in state.transitions:
            for condition in walk_conditions(transition.when):
                if isinstance(condition, Infeasible):
                    limits[condition.task] = min(limits.get(condition.task, np.inf), condition.condition)
    return limits


def is_infeasible(kappa: float, limit: float) -> bool:
    return not np.isfinite(kappa) or kappa > limit


def uncontrollable_directions(primitive: ActionPrimitive, controller: WholeBodyController,
                              command: TorqueCommand | None, name: str, kappa: float, limit: float) -> np.ndarray:
    """(k, rows) unit task-space directions, weakest first, in which task ``name`` of the primitive
    that computed ``command`` cannot move (``σ_i < σ_1 / limit``); none while κ ≤ ``limit``. The
    rows are the task level's coordinates (a position task's: world x, y, z). Read right after the
    tick, as :meth:`~wbosc.controller.engine.WholeBodyController.singular_directions`."""
    if command is None or not is_infeasible(kappa, limit):
        return np.zeros((0, 0))
    found = primitive.singular_directions(controller, command, name)
    if found is None:
        return np.zeros((0, 0))
    values, directions = found
    weak = [i for i in range(len(values) - 1, -1, -1) if not values[i] * limit >= values[0]]
    return directions[:, weak or [len(values) - 1]].T.copy()
