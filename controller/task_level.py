"""What one priority level is and what the recursion gives back for it.

``TaskLevel``: the stacked rows of one or more tasks (Jacobian, drift, reference acceleration or
operational force), one-sided or blended in row by row; ``LevelResult``: a level's diagnostics
after the recursion (κ, Eq 45; its force and torque, Eq 37-38); ``PrioritizedSolution``: the
torques of Eq 35 with them. The data tasks, the engine and the recursion
(:mod:`wbosc.controller.prioritized_control`) share.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass
class TaskLevel:
    """One priority level: stacked task rows and what to do with them."""

    jacobian: np.ndarray  # (m, nv)
    drift: np.ndarray  # (m,) J̇ v
    reference: np.ndarray  # (m,) a_ref, or the operational force when ``force_control``
    force_control: bool = False
    name: str = ""
    #: rows are lower bounds ẍ >= a_ref (a repulsion field): the level is enforced only when the
    #: motion the other levels produce would violate them, row by row (see controller.one_sided)
    one_sided: bool = False
    #: per row, how far it is blended in (0..1; None: every row fully there, as the seed has it).
    #: A row at weight w < 1 is given ``w a_ref + (1 - w) ẍ_free``, ẍ_free its acceleration under
    #: the torques of the stack without it and the rows blended no further than it
    #: (``WholeBodyController._blend_rows``), so that the torques are ``w Γ_with + (1 - w)
    #: Γ_without``: a row added or removed over a ramp of w causes no torque step (a joint lock
    #: engaging, ``JointLimitsTask``)
    activation: np.ndarray | None = None
    #: filled by the engine for the rows it blends (``activation`` < 1; the others are left as they
    #: are): each one's ẍ_free, what the row would do released
    free_acceleration: np.ndarray | None = None
    #: its motion reference may be scaled down on ticks it would tip a sole (``support_governor``);
    #: False for constraints (joint-limit locks), which the hierarchy holds exactly
    governed: bool = True

    def rows(self, mask: np.ndarray) -> TaskLevel:
        """The level reduced to the rows of ``mask`` (its enforced one-sided rows, the rows above a
        blending weight), named after them: operator caches keyed by level names tell row sets apart."""
        return TaskLevel(self.jacobian[mask], self.drift[mask], self.reference[mask], self.force_control,
                         f"{self.name}{np.flatnonzero(mask).tolist()}", one_sided=self.one_sided,
                         governed=self.governed)


@dataclass(slots=True)
class LevelResult:
    """Diagnostics of one level after the recursion."""

    name: str
    dim: int
    condition_number: float  # κ(J*_{k|prec(k)}), Eq 45; inf when a direction is lost
    rank: int
    force: np.ndarray  # F_{k|prec(k)}
    torque: np.ndarray  # Γ_{k|prec(k)}
    active: bool = True  # False for a one-sided level whose bounds held without it


@dataclass
class PrioritizedSolution:
    torques: np.ndarray  # Σ_k Γ_{k|prec(k)} + N*_tᵀ Γ_posture (Eq 35)
    levels: list[LevelResult] = field(default_factory=list)
