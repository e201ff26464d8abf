"""The whole-body torque engine: one control tick from task levels to safe joint torques.

Γ = Σ_k J*_{k|prec(k)}ᵀ F_k + N*_tᵀ Γ_posture + L*ᵀ Γ_int   (Eq 49)

followed by the reaction-force, CoP and friction estimates (Eq 6, 16-17, 26-30), feasibility of
every level (Eq 45) and the safety layer: torques saturate at the effort limits and a non-finite
command is never returned (the last safe command is, with the fault reported).

A tick is one compiled call (``_model_tick``): the contact operators (``contact_space``), the
level operators (the model part of the recursion, ``prioritized_control.level_operators``) and the
tick kernel (forces and torques, internal forces, saturation, estimates), composed of the kernels
of ``prioritized_control``, ``internal_forces`` and ``contact_estimates``. The interpreter is
entered once per tick, not once per matrix; the operators come back as opaque tuples that later
calls of the same tick (one-sided re-solves) or of the servo ticks that follow it (multi-rate)
take as they are. ``space``, the ``ContactSpace`` of the last model tick, is packaged only when
someone reads it.

Multi-rate (seed section 5: a fast servo process, a slower model process): with
``reuse_model=True`` the controller keeps the operators of its last model tick — contact space
and level operators (J*, Λ*, J̄*, the free accelerations μ* + p*) — and computes only the servo
part from the current task references: forces, torques, internal forces, estimates. A model
tick (the default) computes everything from the current state and replaces them.

The operators are handed back to the interpreter only when something may reuse them: one-sided
rows (their re-solves), a loop that runs servo ticks (``keep_model_operators``) or an
internal-force plan that was pulled back on the last tick (its re-solve). Otherwise the model
tick is ``_lean_model_tick``, and ``space`` recomputes the contact operators when read.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property
from typing import Sequence

import numpy as np
from numba import njit

from wbosc.controller.contact_estimates import ContactEstimate, contact_estimates_from_table, estimate_table
from wbosc.controller.contact_space import (
    ContactGeometry,
    ContactLayout,
    ContactSpace,
    CONTACT_SPACE_FAILURES,
    contact_geometry,
    contact_layout,
    contact_operator_kernel,
    contact_space_from_kernel,
    reaction_wrenches,
)
from wbosc.controller.contact_supports import ContactSupport, apply_supports
from wbosc.controller.internal_force_planning import InternalForcePlan, InternalForcePlanner, plan_summary
from wbosc.controller.internal_forces import (
    InternalForceReference,
    internal_force_kernel,
    internal_force_labels,
    regulated_rows,
    stack_sensed,
)
from wbosc.controller.one_sided import add_violated_rows, bound_rows, enforced_levels, has_free_rows, initial_selection
from wbosc.controller.prioritized_control import (
    LevelResult,
    LevelStack,
    TaskLevel,
    level_operators,
    level_results,
    level_torques,
    singular_directions,
    stack_levels,
)
from wbosc.controller.robot_description import ContactSurface, RobotDescriptionError
from wbosc.controller.robot_model import RobotModel


@dataclass
class TorqueCommand:
    """What one tick produced: the torques to send and everything worth reporting."""

    torques: np.ndarray  # (n,) safe to send: finite and within effort limits
    raw_torques: np.ndarray  # (n,) before saturation
    saturated: np.ndarray  # (n,) bool
    fault: str | None  # why the raw command was rejected, if it was
    #: per-level results given as they are (one-sided diagnostics, rejections), else None
    level_list: list[LevelResult] | None = None
    #: (levels, recursion outputs) the per-level results are built from on request (``level_results``)
    solved: tuple | None = field(default=None, repr=False)
    internal_labels: tuple[str, ...] = ()
    internal_forces: np.ndarray = field(default_factory=lambda: np.zeros(0))  # model estimate (Eq 50)
    internal_reference: np.ndarray = field(default_factory=lambda: np.zeros(0))  # applied, before correction
    internal_correction: np.ndarray = field(default_factory=lambda: np.zeros(0))  # closed-loop term added
    internal_sensed: np.ndarray = field(default_factory=lambda: np.zeros(0))  # W_int on the sensed wrenches
    plan: InternalForcePlan | None = None  # feasibility of the requested internal forces (Eq 18-30)
    #: (geometry, wrenches, ``estimate_table``, friction) the per-contact estimates are built from on request
    estimate_arrays: tuple | None = field(default=None, repr=False)
    #: (geometry, sensed wrenches (k, 6), friction) for the same estimates of what the plant sensed
    sensed_arrays: tuple | None = field(default=None, repr=False)

    @cached_property
    def levels(self) -> list[LevelResult]:
        """Per-level forces, torques, κ and rank, built on first access (a runner reads only the
        κ, ``condition_numbers``)."""
        if self.level_list is not None:
            return self.level_list
        return [] if self.solved is None else level_results(*self.solved)

    @property
    def condition_numbers(self) -> list[float]:
        """κ of each level (Eq 45), in ``levels`` order, without building ``levels``."""
        if self.level_list is not None or self.solved is None:
            return [level.condition_number for level in self.levels]
        return self.solved[1][3].tolist()

    @cached_property
    def contacts(self) -> list[ContactEstimate]:
        """Reaction force, CoP and friction estimates per contact (Eq 6, 16-17, 26-30), built on
        first access: most ticks nobody reads them."""
        return [] if self.estimate_arrays is None else contact_estimates_from_table(*self.estimate_arrays)

    @cached_property
    def sensed_contacts(self) -> list[ContactEstimate]:
        """The same estimates (Eq 16-30) of the wrenches the plant sensed, in the model's surface frames."""
        return [] if self.sensed_arrays is None else _sensed_estimates(*self.sensed_arrays)


def _structure(levels: list[TaskLevel]) -> tuple:
    """What the level operators depend on besides the state: level names and rows."""
    return tuple((level.name, level.jacobian.shape[0]) for level in levels)


@njit(cache=True)
def _tick_kernel(operators, levels, h, Js, dJs_v, anchors, rotations, flat, row_starts, half_sizes,
                 J_all, drift_all, reference_all, level_ends, force_control, posture_reference, use_posture,
                 W, W_regulated, reference, correction, regulate_internal, effort_limits, friction, com,
                 first_is_flat, with_linkage):
    """Given the contact operators (Eq 5-12, ``contact_operator_kernel``), the level operators
    (``level_operators``), W_int, the rows Eq 57 regulates (``W_regulated`` = W_int - C, ``cop_rows``:
    a CoP target's moment reference is linear in the final wrenches) and their reference (the
    constant part, from ``InternalForcePlanner``) plus the closed-loop ``correction``:
    Eq 33-43 → Eq 57 → saturation → Eq 6, 16-17, 26-30, in one call. Returns, besides the torques
    and wrenches, the internal forces W_int F_c and the reference they were regulated to
    (``reference + C F_c``, without the correction), the per-contact ``estimate_table`` and, when
    internal forces are regulated, the planner's ``plan_summary`` of the wrenches (its net wrench
    from the task torques' alone, whatever the internal forces and saturation do; with the linkage
    if ``with_linkage``; ``com``: the CoM the planner's request was made at)."""
    _, Lambda_s, Jbar_s_T, Psi_u, Phi, Phi_tilde_inv, Z, acc0 = operators
    task_torques, forces, per_level = level_torques(levels, Phi, Phi_tilde_inv, Z, acc0, J_all, drift_all,
                                                    reference_all, level_ends, force_control, posture_reference,
                                                    use_posture)
    recursion = (task_torques, forces, per_level, levels[3], levels[4])
    wrenches = task_wrenches = reaction_wrenches(Jbar_s_T, Lambda_s, dJs_v, h, task_torques)  # Eq 6
    raw = task_torques
    if regulate_internal:
        internal_torques, wrench_change, _ = internal_force_kernel(
            W_regulated, np.ascontiguousarray(Jbar_s_T[:, 6:].T), Z, wrenches, reference + correction)
        raw = task_torques + internal_torques  # Eq 49
        wrenches = wrenches + wrench_change
    limited = np.minimum(np.maximum(raw, -effort_limits), effort_limits)
    saturated = limited != raw
    if saturated.any():
        wrenches = reaction_wrenches(Jbar_s_T, Lambda_s, dJs_v, h, limited)
    estimates = estimate_table(rotations, anchors, flat, half_sizes, row_starts, wrenches, friction)
    finite = bool(np.all(np.isfinite(raw)))
    if regulate_internal and finite:
        summary = plan_summary(anchors, flat, row_starts, com, wrenches, task_wrenches, rotations, half_sizes,
                               friction, W_regulated, first_is_flat, with_linkage)
    else:  # nothing to plan
        summary = (np.zeros(6), np.zeros(rotations.shape[0], dtype=np.int64), np.zeros((0, 0)), 1.0, False)
    # the reference regulated to: reference + C F_c, with C = W_int - (W_int - C) exactly zero on
    # the rows without a CoP target (a tension's reference is reported exactly as requested)
    return (recursion, raw, finite, limited, saturated, wrenches, W @ wrenches,
            reference + (W - W_regulated) @ wrenches, estimates, summary)


def _internal_rows(geometry: ContactGeometry, internal: InternalForceReference) -> tuple[np.ndarray, np.ndarray, tuple]:
    """W_int, the rows Eq 57 regulates (W_int - C: CoP targets as rows linear in the wrenches,
    ``cop_rows``) at this tick's placements (``regulated_rows``) and the request as
    ``InternalForcePlanner`` takes it (constant reference, automatic and offset tension rows,
    whether any is automatic: ``request_rows``, kept while the request and contact set are)."""
    (cop, has_cop, *_), request = internal.prepared(geometry.contacts)
    W, W_regulated = regulated_rows(geometry.anchors, geometry.rotations, geometry.flat, geometry.row_starts,
                                    geometry.Js.shape[0], cop, has_cop)
    return W, W_regulated, request


def _sensed(geometry: ContactGeometry, W: np.ndarray, sensed_wrenches: np.ndarray | None) -> np.ndarray:
    """Internal forces of the sensed wrenches (W_int F_c,sensed), empty when nothing was sensed."""
    if sensed_wrenches is None:
        return np.zeros(0)
    return W @ stack_sensed(geometry.contacts, np.asarray(sensed_wrenches, dtype=float))


def _sensed_estimates(geometry: ContactGeometry, sensed_wrenches: np.ndarray, friction: float) -> list[ContactEstimate]:
    """Normal force, CoP and friction of the sensed wrenches, in the same surface frames as the model's."""
    stacked = stack_sensed(geometry.contacts, sensed_wrenches)
    table = estimate_table(geometry.rotations, geometry.anchors, geometry.flat, geometry.half_sizes,
                           geometry.row_starts, stacked, friction)
    return contact_estimates_from_table(geometry, stacked, table, friction)


@njit(cache=True)
def _model_tick(Minv, first_is_flat, h, Js, dJs_v, anchors, rotations, flat, row_starts, half_sizes, J_all,
                drift_all, reference_all, level_ends, force_control, posture_reference, use_posture, *rest):
    """A model tick in one call: the contact operators (Eq 5-12, 47), the level operators of the
    stacked levels (Eq 36, 43, 45) and ``_tick_kernel`` (``rest``: its arguments after
    ``use_posture``). Returns both operator tuples (kept for re-solves and servo ticks) and the
    tick kernel's results; the caller checks the contact operators' status (element 0) first."""
    operators = contact_operator_kernel(Minv, h, Js, dJs_v, first_is_flat)
    levels = level_operators(operators[3], operators[4], operators[5], J_all, level_ends)
    return operators, levels, _tick_kernel(operators, levels, h, Js, dJs_v, anchors, rotations, flat, row_starts,
                                           half_sizes, J_all, drift_all, reference_all, level_ends, force_control,
                                           posture_reference, use_posture, *rest)


@njit(cache=True)
def _lean_model_tick(*args):
    """``_model_tick`` returning only the contact operators' status and the tick kernel's results:
    for a tick after which nothing reuses the operators (no one-sided rows, no re-solve, no servo
    tick), 13 arrays fewer to hand to the interpreter (~5 µs a tick)."""
    operators, _, result = _model_tick(*args)
    return operators[0], result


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
        self._layouts: dict[tuple[str, ...], ContactLayout] = {}
        self._labels: dict[tuple[str, ...], tuple[str, ...]] = {}  # internal-force row labels per contact set
        # operators of the last model tick, for servo ticks (reuse_model=True) and re-solves
        self._model: tuple | None = None  # (contact names, geometry, contact operators or None, robot.update_count)
        #: True in a multi-rate loop: the servo ticks between model ticks reuse the operators (``ServoLoop`` sets it)
        self.keep_model_operators = False
        self._resolved = False  # the last tick solved again for a pulled-back internal-force plan
        self._loaded = False  # every kernel a tick may call compiled or loaded (``_load_kernels``)
        self._space: ContactSpace | None = None  # packaged from ``_model`` on request
        self._level_operators: dict[tuple, tuple] = {}  # by level structure, since the last model tick
        self._unkeyed: tuple | None = None  # (levels, operators) of the model tick, keyed when looked up
        self._no_internal = InternalForceReference()  # every internal force at zero, every CoP at its anchor
        self.planner = InternalForcePlanner(robot.total_mass * 9.81, robot.robot.friction_coefficient)

    @property
    def space(self) -> ContactSpace | None:
        """The contact space (Eq 5-12, 47) of the last model tick, packaged on first access; it
        takes A⁻¹ from the robot, so it must be read before the robot's next update."""
        if self._space is None and self._model is not None:
            names, geometry, operators, stamp = self._model
            if stamp != self.robot.update_count:
                raise RuntimeError("the contact space of the last model tick is read after the robot moved on: "
                                   "read it right after compute")
            if operators is None:  # a lean model tick: the same operators, from the same state
                operators = self._contact_operators(geometry)
            self._space = contact_space_from_kernel(geometry, self.robot.mass_matrix_inverse, operators)
        return self._space

    def singular_directions(self, command: TorqueCommand, level: str) -> tuple[np.ndarray, np.ndarray] | None:
        """Singular values and task-space directions of the level named ``level`` in ``command``
        (:func:`~wbosc.controller.prioritized_control.singular_directions`), or None when that
        command solved no such level or the robot has moved on since (the contact space is that of
        the last model tick: read this right after ``compute``)."""
        if command.solved is None or command.fault is not None or self._model is None or (
                self._model[3] != self.robot.update_count):
            return None
        levels = command.solved[0]
        index = next((i for i, solved in enumerate(levels) if solved.name == level), None)
        space = self.space
        if index is None or space is None:
            return None
        return singular_directions(space, levels, index)

    def contacts(self, names: Sequence[str]) -> list[ContactSurface]:
        try:
            return [self.robot.robot.contacts[name] for name in names]
        except KeyError as exc:
            known = ", ".join(self.robot.robot.contacts)
            raise RobotDescriptionError(f"unknown contact {exc}; known contacts: {known}") from None

    def layout(self, names: Sequence[str]) -> ContactLayout:
        """Frames and rows of a contact set, built once per set; a set naming a contact twice is
        refused (``RobotDescriptionError``), as the skill loader refuses it."""
        key = tuple(names)
        layout = self._layouts.get(key)
        if layout is None:
            twice = sorted({name for name in key if key.count(name) > 1})
            if twice:  # two copies of a contact have no distance between them: no internal force, no Λ_s
                raise RobotDescriptionError(f"contact set {list(key)} lists {', '.join(map(repr, twice))} twice; "
                                            "name each contact once")
            layout = self._layouts[key] = contact_layout(self.robot, self.contacts(names))
        return layout

    def compute(
        self,
        levels: list[TaskLevel] | LevelStack,
        posture_reference: np.ndarray | None,
        contact_names: Sequence[str],
        internal_reference: InternalForceReference | None = None,
        reuse_model: bool = False,
        supports: Sequence[ContactSupport | None] | None = None,
        sensed_wrenches: np.ndarray | None = None,
    ) -> TorqueCommand:
        """Torques for the current state (``robot.update`` must have run this tick).

        ``levels``: in priority order, as a list or already stacked (``LevelStack``, what a
        primitive keeps).

        ``reuse_model``: a servo tick of a multi-rate loop; the operators of the last model tick
        are used (``robot.update_kinematics`` is enough then). They are computed now if there
        are none for this contact set and level structure yet.
        ``supports`` (one per contact, or None): surface normals and support motion
        (``contact_supports``; taken on model ticks, with the operators). ``sensed_wrenches``
        (k, 6): the wrenches the plant senses on the contacts (environment on robot, world axes,
        moments about the anchors), reported as internal forces for a closed loop to act on
        (``InternalForceReference.correction``) and as estimates (``TorqueCommand.sensed_contacts``).
        The internal-force request is checked and, if need be, pulled back (Eq 18-30,
        ``InternalForcePlanner``).
        """
        robot = self.robot
        prestacked = levels if isinstance(levels, LevelStack) else None
        if prestacked is not None:
            levels = prestacked.levels
        names = tuple(contact_names)
        model = self._model
        reuse = reuse_model and model is not None and model[0] == names and model[2] is not None
        if reuse:
            geometry, operators = model[1], model[2]
        else:
            geometry = self._geometry(self.layout(names), supports)
        internal = internal_reference or self._no_internal
        W, W_regulated, request = _internal_rows(geometry, internal)
        regulate = self.regulate_internal_forces
        reference, plan = (self.planner.before(geometry, W_regulated, request, internal.shift, robot.com()) if regulate
                           else (np.zeros(W.shape[0]), None))
        correction = np.zeros(W.shape[0])
        if internal.correction is not None and internal.correction.shape == correction.shape:
            correction = np.asarray(internal.correction, dtype=float)
        first_is_flat = geometry.first_is_flat
        limits = (regulate, self.effort_limits, robot.robot.friction_coefficient, robot.com(), first_is_flat)
        tail = (W, W_regulated, reference, correction, *limits, plan is None)  # the linkage if no plan was made
        one_sided = prestacked is None and any([level.one_sided for level in levels])  # a stack has none
        selected = initial_selection(levels) if one_sided else None  # the active set of one-sided rows
        active = enforced_levels(levels, selected) if one_sided else levels
        if prestacked is not None:
            stacked = prestacked.stacked(robot.n_actuated, posture_reference)
        else:
            stacked = stack_levels(active, robot.nv, robot.n_actuated, posture_reference)
        if reuse:
            result = self._solve(geometry, operators, self._operators_for(operators, active, stacked), stacked, tail)
        else:
            model_args = (robot.mass_matrix_inverse, first_is_flat, robot.bias, geometry.Js, geometry.dJs_v,
                          geometry.anchors, geometry.rotations, geometry.flat, geometry.row_starts,
                          geometry.half_sizes, *stacked, *tail)
            keep = one_sided or self.keep_model_operators or self._resolved
            if not self._loaded:
                self._loaded = self._load_kernels(model_args, geometry, stacked, tail)
            if keep:
                operators, level_ops, result = _model_tick(*model_args)
                status = operators[0]
            else:
                status, result = _lean_model_tick(*model_args)
                operators = level_ops = None
            self._model = (names, geometry, operators, robot.update_count)
            self._space, self._level_operators = None, {}
            self._unkeyed = None if level_ops is None else (active, level_ops)
            if status != 0:
                self._model = self._unkeyed = None
                return self._reject(f"contact space: {CONTACT_SPACE_FAILURES[status]}")
        if one_sided:
            for _ in range(bound_rows(levels)):  # rows are only added: bounded by their number
                acceleration = operators[3] @ result[1] + operators[7]  # ϑ̇ = Ψ Uᵀ Γ + ϑ̇_0 (Eq 7)
                if not add_violated_rows(levels, selected, acceleration):
                    break
                active = enforced_levels(levels, selected)
                stacked = stack_levels(active, robot.nv, robot.n_actuated, posture_reference)
                result = self._solve(geometry, operators, self._operators_for(operators, active, stacked), stacked, tail)
        self._resolved = False
        if regulate and result[2]:  # feasibility of what Eq 57 was asked (Eq 18-30); pulled back if need be
            plan, again = self.planner.after(geometry, W_regulated, result[5], plan, result[9])
            if again:
                if operators is None:  # a lean model tick: its contact operators once more (the next tick keeps them)
                    operators = self._contact_operators(geometry)
                    self._model = (names, geometry, operators, robot.update_count)
                result = self._solve(geometry, operators, self._operators_for(operators, active, stacked), stacked,
                                     (W, W_regulated, plan.reference, correction, *limits, False))
                self.planner.check_applied(geometry, plan, result[9][1])
                self._resolved = True
        band = None
        if one_sided and has_free_rows(selected):
            # κ under every bound row in its influence band, enforced or not: no flicker when one toggles
            band = self._operators_for(operators, levels, stack_levels(levels, robot.nv, robot.n_actuated,
                                                                       posture_reference))
        recursion, raw, finite, limited, saturated, wrenches, internal_forces, applied, estimates, _ = result
        diagnostics = self._diagnostics(levels, selected, level_results(active, recursion), band) if one_sided else None
        if not finite:
            return self._reject("non-finite torques",
                                diagnostics if diagnostics is not None else level_results(active, recursion))
        self._last_safe = limited
        return TorqueCommand(
            torques=limited,
            raw_torques=raw,
            saturated=saturated,
            fault=None,
            level_list=diagnostics,
            solved=(active, recursion),
            estimate_arrays=(geometry, wrenches, estimates, robot.robot.friction_coefficient),
            internal_labels=self.internal_labels(names),
            internal_forces=internal_forces,
            internal_reference=applied,
            internal_correction=correction,
            internal_sensed=_sensed(geometry, W, sensed_wrenches),
            plan=plan,
            sensed_arrays=(None if sensed_wrenches is None
                           else (geometry, np.asarray(sensed_wrenches, dtype=float), robot.robot.friction_coefficient)),
        )

    def internal_labels(self, contact_names: Sequence[str]) -> tuple[str, ...]:
        """Labels of the internal-force coordinates of a contact set (``internal_rows`` order),
        built once per set."""
        key = tuple(contact_names)
        labels = self._labels.get(key)
        if labels is None:
            labels = self._labels[key] = internal_force_labels(self.layout(key).contacts)
        return labels

    def preview_internal_forces(self, contact_names: Sequence[str], internal_reference: InternalForceReference,
                                supports: Sequence[ContactSupport | None] | None = None,
                                sensed_wrenches: np.ndarray | None = None) -> tuple[InternalForcePlan, np.ndarray]:
        """The full internal-force plan for the request now (for the last tick's net wrench) and the
        sensed internal forces, without computing torques (e.g. to start a new contact set's
        references where the robot is)."""
        geometry = self._geometry(self.layout(contact_names), supports)
        _, W_regulated, request = _internal_rows(geometry, internal_reference)
        return (self.planner.preview(geometry, W_regulated, request, internal_reference.shift, self.robot.com()),
                _sensed(geometry, W_regulated, sensed_wrenches))

    def _geometry(self, layout: ContactLayout, supports: Sequence[ContactSupport | None] | None) -> ContactGeometry:
        geometry = contact_geometry(self.robot, layout.contacts, layout)
        if supports or not layout.all_flat:  # else nothing to apply: flat soles on the floor
            apply_supports(geometry, list(supports or ()))
        return geometry

    def _operators_for(self, operators: tuple, levels: list[TaskLevel], stacked: tuple) -> tuple:
        """The level operators of ``levels`` under the contact ``operators`` of the last model
        tick: computed once per level structure (names and row counts)."""
        if self._unkeyed is not None:  # the model tick's own, keyed on the first look-up
            model_levels, model_ops = self._unkeyed
            self._unkeyed = None
            self._level_operators[_structure(model_levels)] = model_ops
        key = _structure(levels)
        found = self._level_operators.get(key)
        if found is None:
            found = self._level_operators[key] = level_operators(operators[3], operators[4], operators[5],
                                                                 stacked[0], stacked[3])
        return found

    def _solve(self, geometry: ContactGeometry, operators: tuple, level_ops: tuple, stacked: tuple,
               tail: tuple) -> tuple:
        """``_tick_kernel`` with the kept contact operators and the levels' operators (``_operators_for``)."""
        return _tick_kernel(operators, level_ops, self.robot.bias, geometry.Js, geometry.dJs_v, geometry.anchors,
                            geometry.rotations, geometry.flat, geometry.row_starts, geometry.half_sizes, *stacked, *tail)

    def _load_kernels(self, model_args: tuple, geometry: ContactGeometry, stacked: tuple, tail: tuple) -> bool:
        """At the first model tick: call every compiled entry point a later tick may call, with this
        tick's argument types (both model-tick variants; the tick kernel and the level operators of a
        re-solve: one-sided rows, a servo tick, a pulled-back plan; the contact operators, for
        ``space``). Numba compiles each, or loads it from its cache (up to 80 ms, measured), on its
        first call: without this, mid-run. Nothing is kept. False
        when the contact space is degenerate (the next model tick tries again)."""
        operators, _, _ = _model_tick(*model_args)
        _lean_model_tick(*model_args)
        if operators[0] != 0:
            return False
        level_ops = level_operators(operators[3], operators[4], operators[5], stacked[0], stacked[3])
        self._solve(geometry, operators, level_ops, stacked, tail)
        self._contact_operators(geometry)
        return True

    def _diagnostics(self, levels: list[TaskLevel], selected: list[np.ndarray | None], solved: list[LevelResult],
                     band: tuple | None) -> list[LevelResult]:
        """One result per input level: forces and torques of the solve (zero for bound rows not
        enforced; a one-sided level with none is reported inactive); κ and rank (Eq 45) from
        ``band``, the level operators of all levels with every bound row, when some bound row
        was not enforced, so a row entering or leaving the active set leaves the κ seen by
        lower levels (and by infeasibility transitions) unchanged."""
        computed = iter(solved)  # one per level solved, in order
        n = self.robot.n_actuated
        results = []
        for k, (level, rows) in enumerate(zip(levels, selected)):
            dim = level.jacobian.shape[0]
            if rows is None or (rows.size and rows.all()):
                result = next(computed)
            elif rows.any():
                partial = next(computed)
                force = np.zeros(dim)
                force[rows] = partial.force
                result = LevelResult(level.name, dim, partial.condition_number, partial.rank, force, partial.torque)
            else:
                result = LevelResult(level.name, dim, 1.0, 0, np.zeros(dim), np.zeros(n), active=False)
            if band is not None:
                result.condition_number, result.rank = float(band[3][k]), int(band[4][k])
            results.append(result)
        return results

    def _contact_operators(self, geometry: ContactGeometry) -> tuple:
        """The contact operators (Eq 5-12, 47) at the robot's state, as the model tick computed them."""
        robot = self.robot
        return contact_operator_kernel(robot.mass_matrix_inverse, robot.bias, geometry.Js, geometry.dJs_v,
                                       geometry.first_is_flat)

    def _reject(self, reason: str, levels: list[LevelResult] | None = None) -> TorqueCommand:
        n = self.robot.n_actuated
        return TorqueCommand(
            torques=self._last_safe.copy(),
            raw_torques=np.full(n, np.nan),
            saturated=np.zeros(n, dtype=bool),
            fault=reason,
            level_list=levels or [],
        )
