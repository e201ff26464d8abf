"""What one control tick produced: the torques to send and, read on first access from a copy of
the tick's ``TickResult`` (:mod:`~wbosc.controller.engine_tick`), the per-level results (Eq 45),
the contact estimates (Eq 6, 16-17, 26-30) and the internal forces (Eq 50).
"""

from __future__ import annotations

from functools import cached_property
from typing import cast

import numpy as np

from wbosc.controller.contact_estimates import ContactEstimate, contact_estimates_from_table, estimate_table
from wbosc.controller.contact_space import ContactGeometry
from wbosc.controller.internal_force_planning import InternalForcePlan
from wbosc.controller.internal_forces import stack_sensed
from wbosc.controller.prioritized_control import level_results
from wbosc.controller.task_level import LevelResult, TaskLevel
from wbosc.controller.work_arrays import PrefixCopy


class TorqueCommand:
    """What one tick produced: the torques to send and everything worth reporting, read from a
    copy of the tick's ``TickResult`` (arrays built on first access; most ticks read only the
    torques and a few flags)."""

    def __init__(self, result: PrefixCopy | None, torques: np.ndarray, fault: str | None = None,
                 level_list: list[LevelResult] | None = None, solved: list[TaskLevel] | None = None,
                 geometry: ContactGeometry | None = None, internal_labels: tuple[str, ...] = (),
                 internal_correction: np.ndarray | None = None, internal_sensed: np.ndarray | None = None,
                 plan: InternalForcePlan | None = None, sensed_wrenches: np.ndarray | None = None,
                 friction: float = 0.0, support_scale: float = 1.0) -> None:
        self.torques = torques  # (n,) safe to send: finite and within effort limits
        self.fault = fault  # why the raw command was rejected, if it was
        #: per-level results given as they are (one-sided diagnostics, rejections), else None
        self.level_list = level_list
        self._result = result
        self._solved = solved  # the levels ``result`` solved
        self._geometry = geometry
        self.internal_labels = internal_labels
        self.internal_correction = np.zeros(0) if internal_correction is None else internal_correction
        # W_int on the sensed wrenches
        self.internal_sensed = np.zeros(0) if internal_sensed is None else internal_sensed
        self.plan = plan  # feasibility of the requested internal forces (Eq 18-30)
        self._friction = friction
        #: how far the motion references were scaled down this tick to keep the soles' CoPs on
        #: them (``support_governor``; 1: as the tasks asked)
        self.support_scale = support_scale
        #: (geometry, sensed wrenches (k, 6), friction) the estimates of what the plant sensed come from
        #: (sensed wrenches are only given with the geometry of their contacts)
        self.sensed_arrays = None if sensed_wrenches is None else (cast(ContactGeometry, geometry), sensed_wrenches,
                                                                   friction)

    @cached_property
    def raw_torques(self) -> np.ndarray:
        """(n,) before saturation (NaN for a rejected tick)."""
        if self._result is None:
            return np.full(self.torques.shape, np.nan)
        return self._result.field("raw_torques")

    @cached_property
    def saturated(self) -> np.ndarray:
        """(n,) bool: the joints whose torque was limited."""
        if self._result is None:
            return np.zeros(self.torques.shape, dtype=bool)
        return self.raw_torques != self.torques

    @property
    def internal_forces(self) -> np.ndarray:
        """Model estimate of the internal forces (Eq 50)."""
        return np.zeros(0) if self._result is None else self._result.field("internal_forces")

    @property
    def internal_reference(self) -> np.ndarray:
        """The internal-force reference applied, before the closed-loop correction."""
        return np.zeros(0) if self._result is None else self._result.field("internal_reference")

    @property
    def estimate_arrays(self) -> tuple | None:
        """(geometry, wrenches, ``estimate_table``, friction) the per-contact estimates come from;
        the geometry is the contact set's, rewritten by the next tick."""
        if self._result is None:
            return None
        return self._geometry, self._result.field("wrenches"), self._result.field("estimates"), self._friction

    @property
    def solved_levels(self) -> list[TaskLevel] | None:
        """The levels this tick's recursion solved (None for a rejected tick or a given list)."""
        return self._solved

    @cached_property
    def levels(self) -> list[LevelResult]:
        """Per-level forces, torques, κ and rank, built on first access (a runner reads only the
        κ, ``condition_numbers``)."""
        if self.level_list is not None:
            return self.level_list
        if self._result is None or self._solved is None:
            return []
        return level_results(self._solved, *recursion_outputs(self._result))

    @property
    def condition_numbers(self) -> list[float]:
        """κ of each level (Eq 45), in ``levels`` order, without building ``levels``."""
        if self.level_list is not None or self._result is None:
            return [level.condition_number for level in self.levels]
        return self._result.field("kappas").tolist()

    @cached_property
    def contacts(self) -> list[ContactEstimate]:
        """Reaction force, CoP and friction estimates per contact (Eq 6, 16-17, 26-30), built on
        first access: most ticks nobody reads them."""
        arrays = self.estimate_arrays
        return [] if arrays is None else contact_estimates_from_table(*arrays)

    @cached_property
    def sensed_contacts(self) -> list[ContactEstimate]:
        """The same estimates (Eq 16-30) of the wrenches the plant sensed, in the model's surface frames."""
        return [] if self.sensed_arrays is None else _sensed_estimates(*self.sensed_arrays)


def _sensed_estimates(geometry: ContactGeometry, sensed_wrenches: np.ndarray, friction: float) -> list[ContactEstimate]:
    """Normal force, CoP and friction of the sensed wrenches, in the same surface frames as the model's."""
    stacked = stack_sensed(geometry.contacts, sensed_wrenches)
    table = estimate_table(geometry.rotations, geometry.anchors, geometry.flat.astype(np.int64), geometry.half_sizes,
                           geometry.row_starts, stacked, friction)
    return contact_estimates_from_table(geometry, stacked, table, friction)


def recursion_outputs(result: PrefixCopy) -> tuple[np.ndarray, ...]:
    """The forces, per-level torques, κ and ranks of a copied ``TickResult``."""
    return result.field("forces"), result.field("level_torques"), result.field("kappas"), result.field("ranks")
