"""The whole-body torque engine: one control tick from task levels to safe joint torques.

Γ = Σ_k J*_{k|prec(k)}ᵀ F_k + N*_tᵀ Γ_posture + L*ᵀ Γ_int   (Eq 49)

followed by the reaction-force, CoP and friction estimates (Eq 6, 16-17, 26-30), feasibility of
every level (Eq 45) and the safety layer: torques saturate at the effort limits and a non-finite
command is never returned (the last safe command is, with the fault reported).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Sequence

import numpy as np

from controller.contact_estimates import ContactEstimate, estimate_contacts
from controller.contact_space import ContactSpace, ContactSpaceError, compute_contact_space
from controller.internal_forces import (
    InternalForceReference,
    internal_force_model,
    internal_force_torques,
)
from controller.prioritized_control import LevelResult, TaskLevel, prioritized_torques
from controller.robot_description import RobotDescriptionError
from controller.robot_model import RobotModel


@dataclass
class TorqueCommand:
    """What one tick produced: the torques to send and everything worth reporting."""

    torques: np.ndarray  # (n,) safe to send: finite and within effort limits
    raw_torques: np.ndarray  # (n,) before saturation
    saturated: np.ndarray  # (n,) bool
    fault: str | None  # why the raw command was rejected, if it was
    levels: list[LevelResult] = field(default_factory=list)
    contacts: list[ContactEstimate] = field(default_factory=list)
    internal_labels: list[str] = field(default_factory=list)
    internal_forces: np.ndarray = field(default_factory=lambda: np.zeros(0))
    internal_reference: np.ndarray = field(default_factory=lambda: np.zeros(0))


class WholeBodyController:
    """Prioritized WBOSC with contact constraints and internal-force control.

    The active contact set is passed every tick, so contacts can be added or removed between
    ticks (a hand touching a table, a foot lifting).
    """

    def __init__(self, robot: RobotModel, regulate_internal_forces: bool = True) -> None:
        self.robot = robot
        self.regulate_internal_forces = regulate_internal_forces
        self.effort_limits = robot.effort_limits
        self._last_safe = np.zeros(robot.n_actuated)
        self.space: ContactSpace | None = None

    def contacts(self, names: Sequence[str]):
        try:
            return [self.robot.robot.contacts[name] for name in names]
        except KeyError as exc:
            known = ", ".join(self.robot.robot.contacts)
            raise RobotDescriptionError(f"unknown contact {exc}; known contacts: {known}") from None

    def compute(
        self,
        levels: list[TaskLevel],
        posture_reference: np.ndarray | None,
        contact_names: Sequence[str],
        internal_reference: InternalForceReference | None = None,
    ) -> TorqueCommand:
        """Torques for the current state (``robot.update`` must have run this tick)."""
        robot = self.robot
        try:
            space = compute_contact_space(robot, self.contacts(contact_names))
        except ContactSpaceError as exc:
            return self._reject(f"contact space: {exc}")
        self.space = space
        solution = prioritized_torques(space, levels, posture_reference)
        torques = solution.torques
        wrenches = space.reaction_wrenches(torques, robot.bias)  # Eq 6 for the task torques
        model = internal_force_model(robot, space)
        internal_reference = internal_reference or InternalForceReference()
        normal_forces = self._normal_forces(space, wrenches) if internal_reference.cop else {}
        reference = model.reference_vector(internal_reference, normal_forces)
        if self.regulate_internal_forces:
            internal = internal_force_torques(space, model, wrenches, reference)
            torques = torques + internal.torques
            wrenches = wrenches + internal.wrench_change
        if not np.all(np.isfinite(torques)):
            return self._reject("non-finite torques", solution.levels)
        limited = np.clip(torques, -self.effort_limits, self.effort_limits)
        saturated = limited != torques
        self._last_safe = limited
        if saturated.any():
            wrenches = space.reaction_wrenches(limited, robot.bias)
        return TorqueCommand(
            torques=limited,
            raw_torques=torques,
            saturated=saturated,
            fault=None,
            levels=solution.levels,
            contacts=estimate_contacts(robot, space, wrenches, robot.robot.friction_coefficient),
            internal_labels=model.labels,
            internal_forces=model.W @ wrenches if model.W.shape[0] else np.zeros(0),
            internal_reference=reference,
        )

    def _normal_forces(self, space: ContactSpace, wrenches: np.ndarray) -> dict[str, float]:
        """Normal force of each contact in stacked contact wrenches, surface frame."""
        forces = {}
        for contact, rows in zip(space.contacts, space.row_slices):
            normal = self.robot.frame_placement(f"contact:{contact.name}").rotation[:, 2]
            forces[contact.name] = float(normal @ wrenches[rows][:3])
        return forces

    def _reject(self, reason: str, levels: list[LevelResult] | None = None) -> TorqueCommand:
        n = self.robot.n_actuated
        return TorqueCommand(
            torques=self._last_safe.copy(),
            raw_torques=np.full(n, np.nan),
            saturated=np.zeros(n, dtype=bool),
            fault=reason,
            levels=levels or [],
        )
