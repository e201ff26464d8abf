"""The whole-body torque engine: one control tick from task levels to safe joint torques.

Γ = Σ_k J*_{k|prec(k)}ᵀ F_k + N*_tᵀ Γ_posture + L*ᵀ Γ_int   (Eq 49)

followed by the reaction-force, CoP and friction estimates (Eq 6, 16-17, 26-30), feasibility of
every level (Eq 45) and the safety layer: torques saturate at the effort limits and a non-finite
command is never returned (the last safe command is, with the fault reported).

A tick runs three compiled kernels: the contact operators (``contact_space``), the level
operators (the model part of the recursion, ``prioritized_control.level_operators``) and the tick
kernel (forces and torques, internal forces, saturation, estimates), composed of the kernels of
``prioritized_control``, ``internal_forces`` and ``contact_estimates``: the interpreter is entered a
few times per tick, not once per matrix.

Multi-rate (seed section 5: a fast servo process, a slower model process): with
``reuse_model=True`` the controller keeps the operators of its last model tick — contact space
and level operators (J*, Λ*, N*, the free accelerations μ* + p*) — and computes only the servo
part from the current task references: forces, torques, internal forces, estimates. A model
tick (the default) computes everything from the current state and replaces them.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property
from typing import Sequence

import numpy as np
from numba import njit

from wbosc.controller.contact_estimates import ContactEstimate, contact_estimates_from_arrays, estimate_arrays
from wbosc.controller.contact_space import (
    ContactLayout,
    ContactSpace,
    ContactSpaceError,
    contact_geometry,
    contact_layout,
    contact_operator_kernel,
    contact_space_from_kernel,
    reaction_wrenches,
)
from wbosc.controller.internal_forces import (
    InternalForceReference,
    internal_force_kernel,
    internal_force_labels,
    internal_reference,
    internal_rows,
    normal_forces,
)
from wbosc.controller.prioritized_control import LevelResult, TaskLevel, level_operators, level_results, level_torques, stack_levels
from wbosc.controller.robot_description import ContactSurface, RobotDescriptionError
from wbosc.controller.robot_model import RobotModel


@dataclass
class TorqueCommand:
    """What one tick produced: the torques to send and everything worth reporting."""

    torques: np.ndarray  # (n,) safe to send: finite and within effort limits
    raw_torques: np.ndarray  # (n,) before saturation
    saturated: np.ndarray  # (n,) bool
    fault: str | None  # why the raw command was rejected, if it was
    levels: list[LevelResult] = field(default_factory=list)
    internal_labels: list[str] = field(default_factory=list)
    internal_forces: np.ndarray = field(default_factory=lambda: np.zeros(0))
    internal_reference: np.ndarray = field(default_factory=lambda: np.zeros(0))
    #: (geometry, wrenches, estimate arrays) the per-contact estimates are built from on request
    estimate_arrays: tuple | None = field(default=None, repr=False)

    @cached_property
    def contacts(self) -> list[ContactEstimate]:
        """Reaction force, CoP and friction estimates per contact (Eq 6, 16-17, 26-30), built on
        first access: most ticks nobody reads them."""
        return [] if self.estimate_arrays is None else contact_estimates_from_arrays(*self.estimate_arrays)


@njit(cache=True)
def _tick_kernel(operators, levels, h, Js, dJs_v, anchors, rotations, flat, row_starts, half_sizes,
                 J_all, drift_all, reference_all, level_ends, force_control, posture_reference, use_posture,
                 cop, has_cop, normal_moments, tensions, regulate_internal, effort_limits, friction):
    """Given the contact operators (Eq 5-12, ``contact_operator_kernel``) and the level operators
    (``level_operators``): Eq 33-43 → Eq 57 → saturation → Eq 6, 16-17, 26-30, in one call."""
    _, Lambda_s, Jbar_s_T, Psi_u, Phi, Phi_tilde_inv, Z, acc0 = operators
    task_torques, forces, per_level = level_torques(levels, Phi, Phi_tilde_inv, Z, acc0, J_all, drift_all,
                                                    reference_all, level_ends, force_control, posture_reference,
                                                    use_posture)
    recursion = (task_torques, forces, per_level, levels[3], levels[4])
    wrenches = reaction_wrenches(Jbar_s_T, Lambda_s, dJs_v, h, task_torques)  # Eq 6
    W = internal_rows(anchors, rotations, flat, row_starts, Js.shape[0])
    reference = internal_reference(flat, normal_forces(rotations, row_starts, wrenches), cop, has_cop,
                                   normal_moments, tensions)
    raw = task_torques
    if regulate_internal:
        internal_torques, wrench_change, _ = internal_force_kernel(
            W, np.ascontiguousarray(Jbar_s_T[:, 6:].T), Z, wrenches, reference)
        raw = task_torques + internal_torques  # Eq 49
        wrenches = wrenches + wrench_change
    limited = np.minimum(np.maximum(raw, -effort_limits), effort_limits)
    saturated = limited != raw
    if saturated.any():
        wrenches = reaction_wrenches(Jbar_s_T, Lambda_s, dJs_v, h, limited)
    estimates = estimate_arrays(rotations, anchors, flat, half_sizes, row_starts, wrenches, friction)
    finite = bool(np.all(np.isfinite(raw)))
    return recursion, raw, finite, limited, saturated, wrenches, W @ wrenches, reference, estimates


class WholeBodyController:
    """Prioritized WBOSC with contact constraints and internal-force control.

    The active contact set is passed every tick, so contacts can be added or removed between
    ticks (a hand touching a table, a foot lifting).
    """

    def __init__(self, robot: RobotModel, regulate_internal_forces: bool = True) -> None:
        self.robot = robot
        self.regulate_internal_forces = regulate_internal_forces
        self.effort_limits = np.ascontiguousarray(robot.effort_limits)
        self._last_safe = np.zeros(robot.n_actuated)
        self.space: ContactSpace | None = None
        self._layouts: dict[tuple[str, ...], ContactLayout] = {}
        # operators of the last model tick, for servo ticks (reuse_model=True)
        self._model: tuple | None = None  # (contact names, geometry, contact operators, space)
        self._level_operators: dict[tuple, tuple] = {}  # by level structure, since the last model tick

    def contacts(self, names: Sequence[str]) -> list[ContactSurface]:
        try:
            return [self.robot.robot.contacts[name] for name in names]
        except KeyError as exc:
            known = ", ".join(self.robot.robot.contacts)
            raise RobotDescriptionError(f"unknown contact {exc}; known contacts: {known}") from None

    def layout(self, names: Sequence[str]) -> ContactLayout:
        """Frames and rows of a contact set, built once per set."""
        key = tuple(names)
        layout = self._layouts.get(key)
        if layout is None:
            layout = self._layouts[key] = contact_layout(self.robot, self.contacts(names))
        return layout

    def compute(
        self,
        levels: list[TaskLevel],
        posture_reference: np.ndarray | None,
        contact_names: Sequence[str],
        internal_reference: InternalForceReference | None = None,
        reuse_model: bool = False,
    ) -> TorqueCommand:
        """Torques for the current state (``robot.update`` must have run this tick).

        ``reuse_model``: a servo tick of a multi-rate loop; the operators of the last model tick
        are used (``robot.update_kinematics`` is enough then). They are computed now if there
        are none for this contact set and level structure yet.
        """
        robot = self.robot
        names = tuple(contact_names)
        if reuse_model and self._model is not None and self._model[0] == names:
            _, geometry, operators, space = self._model
        else:
            layout = self.layout(names)
            geometry = contact_geometry(robot, layout.contacts, layout)
            operators = contact_operator_kernel(robot.mass_matrix_inverse, robot.bias, geometry.Js, geometry.dJs_v,
                                           geometry.first_is_flat)  # once per tick, whatever the levels
            self._model, self._level_operators = None, {}
            try:
                space = contact_space_from_kernel(geometry, robot.mass_matrix_inverse, operators)
            except ContactSpaceError as exc:
                return self._reject(f"contact space: {exc}")
            self._model = (names, geometry, operators, space)
        self.space = space
        cop, has_cop, moments, tensions = (internal_reference or InternalForceReference()).arrays(geometry.contacts)

        def solve(active_levels: list[TaskLevel]) -> tuple:
            stacked = stack_levels(active_levels, robot.nv, robot.n_actuated, posture_reference)
            key = (tuple((level.name, level.jacobian.shape[0]) for level in active_levels), stacked[-1])
            levels_operators = self._level_operators.get(key)
            if levels_operators is None:
                levels_operators = self._level_operators[key] = level_operators(
                    space.Psi_u, space.Phi, space.Phi_tilde_inv, stacked[0], stacked[3], stacked[-1])
            return _tick_kernel(
                operators, levels_operators, robot.bias, geometry.Js, geometry.dJs_v, geometry.anchors,
                geometry.rotations, geometry.flat, geometry.row_starts, geometry.half_sizes, *stacked,
                cop, has_cop, moments, tensions, self.regulate_internal_forces, self.effort_limits,
                robot.robot.friction_coefficient,
            )

        enforced = [not level.one_sided for level in levels]
        result = solve([level for level, on in zip(levels, enforced) if on])
        if not all(enforced):  # one active-set step: enforce the bounds the free motion violates
            acceleration = space.Psi_u @ result[1] + space.free_acceleration  # ϑ̇ = Ψ Uᵀ Γ + ϑ̇_0 (Eq 7)
            for index, level in enumerate(levels):
                if level.one_sided:
                    enforced[index] = bool(np.any(level.jacobian @ acceleration + level.drift < level.reference))
            if any(enforced[i] for i, level in enumerate(levels) if level.one_sided):
                result = solve([level for level, on in zip(levels, enforced) if on])
        recursion, raw, finite, limited, saturated, wrenches, internal, reference, estimates = result
        diagnostics = self._diagnostics(levels, enforced, recursion)
        if not finite:
            return self._reject("non-finite torques", diagnostics)
        self._last_safe = limited
        return TorqueCommand(
            torques=limited,
            raw_torques=raw,
            saturated=saturated,
            fault=None,
            levels=diagnostics,
            estimate_arrays=(geometry, wrenches, estimates),
            internal_labels=list(internal_force_labels(geometry.contacts)),
            internal_forces=internal,
            internal_reference=reference,
        )

    def _diagnostics(self, levels: list[TaskLevel], enforced: list[bool], recursion: tuple) -> list[LevelResult]:
        """One result per input level; a one-sided level left out is reported inactive."""
        computed = iter(level_results([level for level, on in zip(levels, enforced) if on], recursion))
        n = self.robot.n_actuated
        return [
            next(computed) if on else LevelResult(level.name, level.jacobian.shape[0], 1.0, 0,
                                                  np.zeros(level.jacobian.shape[0]), np.zeros(n), active=False)
            for level, on in zip(levels, enforced)
        ]

    def _reject(self, reason: str, levels: list[LevelResult] | None = None) -> TorqueCommand:
        n = self.robot.n_actuated
        return TorqueCommand(
            torques=self._last_safe.copy(),
            raw_torques=np.full(n, np.nan),
            saturated=np.zeros(n, dtype=bool),
            fault=reason,
            levels=levels or [],
        )
