"""The whole-body torque engine: one control tick from task levels to safe joint torques.

Γ = Σ_k J*_{k|prec(k)}ᵀ F_k + N*_tᵀ Γ_posture + L*ᵀ Γ_int   (Eq 49)

followed by the reaction-force, CoP and friction estimates (Eq 6, 16-17, 26-30), feasibility of
every level (Eq 45), the support governor (motion references scaled down on a tick whose
predicted CoPs would leave the soles, :mod:`~wbosc.controller.support_governor`) and the safety
layer: torques saturate at the effort limits and a non-finite command is never returned (the
last safe command is, with the fault reported).

A model tick is one compiled call, ``engine_tick`` (:mod:`~wbosc.controller.engine_tick`);
:class:`WholeBodyController` keeps the arrays it writes, per contact set and level shape
(:mod:`~wbosc.controller.engine_buffers`), and hands the result on as a
:class:`~wbosc.controller.torque_command.TorqueCommand`.

The operators stay in those arrays until the next model tick: a re-solve (one-sided rows, a
pulled-back internal-force plan) and the servo ticks of a multi-rate loop
(``reuse_model=True``, seed section 5: a fast servo process, a slower model process) reuse them
and compute only what they need: the level operators of a new level shape, then the torques from
the current task references.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import cast

import numpy as np

from wbosc.controller.contact_space import (
    CONTACT_SPACE_FAILURES,
    ContactGeometry,
    ContactLayout,
    ContactSpace,
    ContactWork,
    contact_space_from_work,
    contact_work,
)
from wbosc.controller.contact_supports import ContactSupport, apply_supports
from wbosc.controller.engine_buffers import ContactSet, Solve, filled_stack, new_contact_set, solve_for
from wbosc.controller.engine_tick import (
    BUILD_ROWS,
    CONTACT_OPERATORS,
    FINITE,
    GATHER,
    LEVEL_OPERATORS,
    MODEL_TICK,
    REGULATE,
    SOFTEN,
    SOLVE,
    USE_POSTURE,
    VIOLATED,
    WITH_LINKAGE,
    TickResult,
    engine_tick,
)
from wbosc.controller.internal_force_planning import InternalForcePlan, InternalForcePlanner
from wbosc.controller.internal_forces import InternalForceReference, InternalWork, stack_sensed
from wbosc.controller.one_sided import (
    add_violated_rows,
    bound_rows,
    enforced_levels,
    has_free_rows,
    initial_selection,
    level_diagnostics,
)
from wbosc.controller.prioritized_control import level_results, singular_directions
from wbosc.controller.robot_description import ContactSurface, RobotDescriptionError
from wbosc.controller.robot_model import RobotModel
from wbosc.controller.row_blending import blend_references, blend_weights, rows_above
from wbosc.controller.stack_layout import LevelStack, StackArrays
from wbosc.controller.support_governor import govern
from wbosc.controller.task_level import LevelResult, TaskLevel
from wbosc.controller.torque_command import TorqueCommand, recursion_outputs
from wbosc.controller.work_arrays import PrefixCopy, WorkArrays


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
        self._sets: dict[tuple[str, ...], ContactSet] = {}
        #: True in a multi-rate loop (``ServoLoop`` sets it): servo ticks reuse the operators of the
        #: last model tick, which stay in the contact set's work arrays until the next one
        self.keep_model_operators = False
        #: (contact set, robot.update_count) of the last model tick whose contact operators hold
        self._model: tuple[ContactSet, int] | None = None
        self._model_ticks = 0  # stamps of level operators (``Solve.stamp``)
        self._space: ContactSpace | None = None  # packaged from the last model tick on request
        self._no_internal = InternalForceReference()  # every internal force at zero, every CoP at its anchor
        self.planner = InternalForcePlanner(robot.total_mass * 9.81, robot.robot.friction_coefficient)

    @property
    def space(self) -> ContactSpace | None:
        """The contact space (Eq 5-12, 47) of the last model tick, packaged (copied) on first
        access; it takes A⁻¹ from the robot, so it must be read before the robot's next update."""
        if self._space is None and self._model is not None:
            contact, stamp = self._model
            if stamp != self.robot.update_count:
                raise RuntimeError("the contact space of the last model tick is read after the robot moved on: "
                                   "read it right after compute")
            self._space = contact_space_from_work(contact.layout, contact.work, self.robot.mass_matrix_inverse)
        return self._space

    def singular_directions(self, command: TorqueCommand, level: str) -> tuple[np.ndarray, np.ndarray] | None:
        """Singular values and task-space directions of the level named ``level`` in ``command``
        (:func:`~wbosc.controller.prioritized_control.singular_directions`), or None when that
        command solved no such level or the robot has moved on since (the contact space is that of
        the last model tick: read this right after ``compute``)."""
        if command.solved_levels is None or command.fault is not None or self._model is None or (
                self._model[1] != self.robot.update_count):
            return None
        levels = command.solved_levels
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
        return self._contact_set(tuple(names)).layout

    def internal_labels(self, contact_names: Sequence[str]) -> tuple[str, ...]:
        """Labels of the internal-force coordinates of a contact set (``internal_rows`` order),
        built once per set."""
        return self._contact_set(tuple(contact_names)).labels

    def _contact_set(self, key: tuple[str, ...]) -> ContactSet:
        found = self._sets.get(key)
        if found is None:
            found = self._sets[key] = new_contact_set(self.robot, key, self.contacts(key))
        return found

    def compute(
        self,
        levels: list[TaskLevel] | LevelStack,
        posture_reference: np.ndarray | None,
        contact_names: Sequence[str],
        internal_reference: InternalForceReference | None = None,
        reuse_model: bool = False,
        supports: Sequence[ContactSupport | None] | None = None,
        sensed_wrenches: np.ndarray | None = None,
        guarded: bool = False,
    ) -> TorqueCommand:
        """Torques for the current state (``robot.update`` must have run this tick).

        ``levels``: in priority order, as a list or already stacked (``LevelStack``, what a
        primitive keeps).

        ``reuse_model``: a servo tick of a multi-rate loop; the operators of the last model tick
        are used (``robot.update_kinematics`` is enough then). They are computed now if there
        are none for this contact set yet.
        ``supports`` (one per contact, or None): surface normals and support motion
        (``contact_supports``; taken on model ticks, with the operators). ``sensed_wrenches``
        (k, 6): the wrenches the plant senses on the contacts (environment on robot, world axes,
        moments about the anchors), reported as internal forces for a closed loop to act on
        (``InternalForceReference.correction``) and as estimates (``TorqueCommand.sensed_contacts``).
        The internal-force request is checked and, if need be, pulled back (Eq 18-30,
        ``InternalForcePlanner``).

        ``guarded`` (beyond the seed; a skill's ``guard: true``): the levels'
        forces are softened along the directions the levels above took (``soft_inertia``, on the
        model ticks' level operators) and the motion is slowed on the ticks it would tip a sole
        (``support_governor``). False: the seed's recursion exactly, whatever the CoPs.
        """
        robot = self.robot
        stacked = levels if isinstance(levels, LevelStack) else None
        level_list = stacked.levels if stacked is not None else cast("list[TaskLevel]", levels)
        contact = self._contact_set(tuple(contact_names))
        layout, geometry = contact.layout, contact.geometry
        one_sided = stacked is None and any([level.one_sided for level in level_list])  # a stack has none
        selected = initial_selection(level_list) if one_sided else None  # the active set of one-sided rows
        active = enforced_levels(level_list, cast("list[np.ndarray | None]", selected)) if one_sided else level_list
        solve = solve_for(contact, active, self.robot.nv, stacked)
        stack = stacked.work if stacked is not None else filled_stack(solve, active)
        flags = SOLVE | BUILD_ROWS  # rows at the geometry of the model tick (a servo tick keeps it)
        if guarded:
            flags |= SOFTEN
        if posture_reference is not None:
            posture = stack.views[StackArrays].posture_reference
            if posture_reference is not posture:
                posture[:] = posture_reference
            flags |= USE_POSTURE
        internal = internal_reference or self._no_internal
        (cop, has_cop, *_), request = internal.prepared(layout.contacts)
        regulate = self.regulate_internal_forces
        model = self._model
        reuse = reuse_model and model is not None and model[0] is contact
        rows_request = (contact.no_correction, contact.no_correction, cop, has_cop)
        if not reuse:
            flags |= MODEL_TICK
            if supports or not layout.all_flat or (regulate and request[3]):  # the geometry is needed before the tick
                self._gather(contact, solve, supports)
                self._run(contact, solve, stack, rows_request, BUILD_ROWS)
                flags &= ~(GATHER | BUILD_ROWS)
        elif solve.stamp != self._model_ticks:
            flags |= LEVEL_OPERATORS
        W_regulated = solve.work.views[InternalWork].W_regulated
        if regulate:
            flags |= REGULATE
            reference, plan = self.planner.before(geometry, W_regulated, request, internal.shift, robot.com())
        else:
            reference, plan = contact.no_correction, None
        if plan is None:
            flags |= WITH_LINKAGE  # the summary gives the plan of a feasible request its linkage
        correction = contact.no_correction
        if internal.correction is not None and internal.correction.shape == correction.shape:
            correction = np.asarray(internal.correction, dtype=float)
        tick_request = (reference, correction, cop, has_cop)
        if not reuse:
            self._model_ticks += 1
            self._space = None
            self._model = None
        # Rows being blended are solved once their references are (``_blend_rows``): before that,
        # only the operators (and, for one-sided rows to choose from, the torques) are needed.
        blending = stacked is None and any([level.activation is not None for level in active])
        status = self._run(contact, solve, stack, tick_request, flags & ~SOLVE if blending and not one_sided else flags)
        if status != 0:
            return self._reject(f"contact space: {CONTACT_SPACE_FAILURES[status]}")
        if not reuse:
            self._model = (contact, robot.update_count)
        solve.stamp = self._model_ticks
        flags &= ~(GATHER | CONTACT_OPERATORS)  # what follows solves again with this tick's contact operators
        if one_sided:
            assert selected is not None  # chosen above when one_sided
            operators = contact.work.views[ContactWork]
            for _ in range(bound_rows(level_list)):  # rows are only added: bounded by their number
                acceleration = operators.Psi_u @ solve.work.views[TickResult].raw_torques + operators.free_acceleration
                if not add_violated_rows(level_list, selected, acceleration):  # ϑ̇ = Ψ Uᵀ Γ + ϑ̇_0 (Eq 7)
                    break
                active = enforced_levels(level_list, selected)
                solve = solve_for(contact, active, self.robot.nv)
                stack = filled_stack(solve, active)
                if posture_reference is not None:  # the new stack's arrays: the posture is solved again too
                    stack.views[StackArrays].posture_reference[:] = posture_reference
                self._run(contact, solve, stack, tick_request, flags | BUILD_ROWS | LEVEL_OPERATORS)
                solve.stamp = self._model_ticks
        if blending:
            self._blend_rows(contact, solve, active, posture_reference, tick_request, flags)
            stack = solve.stack
        support_scale = 1.0
        if guarded:
            result_arrays = solve.work.views[TickResult]
            solve_again = flags & ~(GATHER | CONTACT_OPERATORS | BUILD_ROWS | LEVEL_OPERATORS)
            support_scale = govern(geometry, result_arrays.estimates, result_arrays.wrenches, stack.views[StackArrays],
                                   active, flags & USE_POSTURE != 0,
                                   lambda: self._run(contact, solve, stack, tick_request, solve_again))
        result = PrefixCopy(solve.work)
        finite = bool(result.scalar("flags", FINITE))
        if regulate and finite:  # feasibility of what Eq 57 was asked (Eq 18-30); pulled back if need be
            summary = (result.field("net"), result.field("codes"), result.field("controllable"),
                       result.scalar("linkage_kappa"), bool(result.scalar("flags", VIOLATED)))
            plan, again = self.planner.after(geometry, W_regulated, result.field("wrenches"), plan, summary)
            if again:
                self._run(contact, solve, stack, (plan.reference, correction, cop, has_cop),
                          flags & ~(WITH_LINKAGE | BUILD_ROWS | LEVEL_OPERATORS))
                result = PrefixCopy(solve.work)
                finite = bool(result.scalar("flags", FINITE))
                self.planner.check_applied(geometry, plan, result.field("codes"))
        diagnostics = None
        if one_sided:
            assert selected is not None  # chosen above when one_sided
            solved = level_results(active, *recursion_outputs(result))
            band = self._band(contact, level_list) if has_free_rows(selected) else None  # κ, ranks
            diagnostics = level_diagnostics(level_list, selected, solved, band, robot.n_actuated)
        if not finite:
            return self._reject("non-finite torques", diagnostics if diagnostics is not None
                                else level_results(active, *recursion_outputs(result)))
        torques = result.field("torques")
        self._last_safe = torques
        return TorqueCommand(result, torques, level_list=diagnostics, solved=active, geometry=geometry,
                             internal_labels=contact.labels, internal_correction=correction,
                             internal_sensed=_sensed(geometry, solve.work.views[InternalWork].W, sensed_wrenches),
                             plan=plan, friction=robot.robot.friction_coefficient, support_scale=support_scale,
                             sensed_wrenches=None if sensed_wrenches is None else np.asarray(sensed_wrenches,
                                                                                              dtype=float))

    def _blend_rows(self, contact: ContactSet, solve: Solve, levels: list[TaskLevel],
                    posture_reference: np.ndarray | None, request: tuple, flags: int) -> None:
        """Rows being blended in or out (``TaskLevel.activation`` w < 1) get the reference
        ``w a_ref + (1 - w) ẍ_free``, then ``levels`` are solved again into ``solve``.

        ẍ_free = J ϑ̈ + J̇ v is the row's acceleration under the torques of the stack without it
        (a recursion at this tick's contact operators; ϑ̈ = Ψ Uᵀ Γ + ϑ̈_0, Eq 7; internal-force
        torques add none, Eq 46). A row whose reference is the acceleration the other rows
        already give it changes no torque (the recursion's solution still satisfies it: checked to
        1e-11 in tests/test_engine_identities.py), and the torques are affine in the references,
        so adding the row at weight w gives ``w Γ_with + (1 - w) Γ_without``: exactly the seed's
        recursion at w = 1, continuous in w.

        Several rows blending at once are taken by weight, highest first (rows of one weight
        together): the stack a row's ẍ_free comes from holds the fully active rows and those of
        higher weight, at the references already blended. A row just starting (w = 0) is so
        given what the torques of this tick give it, and one finishing (w = 1) is the first of
        the others' stack: starting or finishing a ramp while others ramp changes no torque. One
        recursion more per distinct weight, on the ticks that blend. The references are written
        into the levels' own arrays: a task reports the reference it was given. ``solve`` holds
        the levels' operators already (``compute``): only their torques are computed here."""
        operators = contact.work.views[ContactWork]
        for weight in blend_weights(levels):
            above = [kept for kept in (rows_above(level, weight) for level in levels) if kept is not None]
            shadow = solve_for(contact, above, self.robot.nv)
            shadow_stack = filled_stack(shadow, above)
            if posture_reference is not None:
                shadow_stack.views[StackArrays].posture_reference[:] = posture_reference
            self._run(contact, shadow, shadow_stack, request, (flags | BUILD_ROWS | LEVEL_OPERATORS) & ~REGULATE)
            shadow.stamp = self._model_ticks
            acceleration = operators.Psi_u @ shadow.work.views[TickResult].raw_torques + operators.free_acceleration
            blend_references(levels, weight, acceleration)
        self._run(contact, solve, filled_stack(solve, levels), request, flags & ~(BUILD_ROWS | LEVEL_OPERATORS))

    def _run(self, contact: ContactSet, solve: Solve, stack: WorkArrays, request: tuple, flags: int) -> int:
        """``engine_tick`` on these buffers at the robot's state."""
        robot = self.robot
        return engine_tick(robot.mass_matrix_inverse, robot.bias, robot.frame_work.arrays, stack.arrays,
                           contact.work.arrays, solve.work.arrays, request, self.effort_limits, flags)

    def _gather(self, contact: ContactSet, solve: Solve, supports: Sequence[ContactSupport | None] | None) -> None:
        """The contact geometry now (into ``contact``; ``solve``: any of its buffers), with the
        supports' normals and motion applied."""
        self._run(contact, solve, solve.stack, contact.no_request, GATHER)
        if supports or not contact.layout.all_flat:  # else nothing to apply: flat soles on the floor
            apply_supports(contact.geometry, list(supports or ()))

    def _band(self, contact: ContactSet, levels: list[TaskLevel]) -> tuple[np.ndarray, np.ndarray]:
        """κ and rank of every level with all its bound rows (``level_diagnostics``)."""
        solve = solve_for(contact, levels, self.robot.nv)
        self._run(contact, solve, filled_stack(solve, levels), contact.no_request, LEVEL_OPERATORS)
        solve.stamp = None  # its level operators are of the band, not of a solve
        result = solve.work.views[TickResult]
        return result.kappas, result.ranks

    def preview_internal_forces(self, contact_names: Sequence[str], internal_reference: InternalForceReference,
                                supports: Sequence[ContactSupport | None] | None = None,
                                sensed_wrenches: np.ndarray | None = None) -> tuple[InternalForcePlan, np.ndarray]:
        """The full internal-force plan for the request now (for the last tick's net wrench) and the
        sensed internal forces, without computing torques (e.g. to start a new contact set's
        references where the robot is)."""
        kept = self._contact_set(tuple(contact_names))
        layout = kept.layout  # gathered into a set of its own: the kept geometry stays the model tick's
        contact = ContactSet(layout, contact_work(layout, self.robot.nv, self.robot.robot.friction_coefficient),
                              kept.labels, kept.no_correction)
        solve = solve_for(contact, [], self.robot.nv)
        (cop, has_cop, *_), request = internal_reference.prepared(layout.contacts)
        self._gather(contact, solve, supports)
        self._run(contact, solve, solve.stack, (kept.no_correction, kept.no_correction, cop, has_cop), BUILD_ROWS)
        W_regulated = solve.work.views[InternalWork].W_regulated
        return (self.planner.preview(contact.geometry, W_regulated, request, internal_reference.shift,
                                     self.robot.com()),
                _sensed(contact.geometry, W_regulated, sensed_wrenches))

    def _reject(self, reason: str, levels: list[LevelResult] | None = None) -> TorqueCommand:
        return TorqueCommand(None, self._last_safe.copy(), fault=reason, level_list=levels or [])


def _sensed(geometry: ContactGeometry, W: np.ndarray, sensed_wrenches: np.ndarray | None) -> np.ndarray:
    """Internal forces of the sensed wrenches (W_int F_c,sensed), empty when nothing was sensed."""
    if sensed_wrenches is None:
        return np.zeros(0)
    return W @ stack_sensed(geometry.contacts, np.asarray(sensed_wrenches, dtype=float))
