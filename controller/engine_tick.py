"""The engine's compiled model tick, one call (``engine_tick``): the contact geometry from the
robot model's tracked frames, the contact operators (``contact_space``), the level operators (the
model part of the recursion, ``prioritized_control``), the torques, internal forces
(``internal_forces``), saturation, estimates (``contact_estimates``) and the internal-force
planner's feasibility summary (``internal_force_planning.plan_summary_into``). Everything it
computes is written into arrays preallocated per contact set (``ContactWork``) and per contact set
and level shape (the solve buffer: ``TickResult``, ``LevelWork``, ``InternalWork``; see
``work_arrays``), so a tick allocates nothing and hands no array back: the interpreter reads named
views. The command keeps a copy of the ``TickResult`` (one contiguous block).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import NamedTuple

import numpy as np
from numba import uint64

from wbosc.controller.contact_estimates import COLUMNS, estimate_table_into
from wbosc.controller.contact_space import (
    ContactLayout,
    ContactWork,
    contact_operators_into,
    contact_views,
    gather_geometry_into,
    reaction_wrenches_into,
)
from wbosc.controller.frame_kinematics import FrameArrays, frame_views
from wbosc.controller.internal_force_planning import LinkageWork, linkage_views, linkage_work_shapes, plan_summary_into
from wbosc.controller.internal_forces import (
    INTERNAL_FIELDS,
    InternalWork,
    internal_force_into,
    internal_views,
    internal_work_shapes,
    regulated_rows_into,
)
from wbosc.controller.kernel_cache import njit
from wbosc.controller.linalg import copy_matrix, copy_vector
from wbosc.controller.prioritized_control import level_operators_into, level_torques_into
from wbosc.controller.stack_layout import (
    LEVEL_FIELDS,
    LevelWork,
    StackArrays,
    level_views,
    level_work_shapes,
    stack_views,
)
from wbosc.controller.work_arrays import WorkArrays, int_vector, matrix, vector


class TickResult(NamedTuple):
    """What a tick hands on, first in its solve buffer (so that a command copies one block)."""

    torques: np.ndarray  # (n,) safe to send: within the effort limits
    raw_torques: np.ndarray  # (n,) before saturation
    wrenches: np.ndarray  # (ns,) contact wrenches of the torques sent (Eq 6)
    internal_forces: np.ndarray  # (n_int,) W_int F_c (Eq 50)
    internal_reference: np.ndarray  # (n_int,) the reference regulated to, C F_c included, correction not
    estimates: np.ndarray  # (k, COLUMNS) ``contact_estimates.estimate_table_into``
    forces: np.ndarray  # (m,) F_{k|prec(k)} of every level, stacked
    level_torques: np.ndarray  # (levels, n) Γ_{k|prec(k)}
    kappas: np.ndarray  # (levels,) κ (Eq 45)
    net: np.ndarray  # (6,) net wrench about the CoM of the task torques' wrenches (Eq 21)
    controllable: np.ndarray  # (n_int, n_int) what internal wrenches can change (``linkage``)
    linkage_kappa: np.ndarray  # (1,) κ(W_int N)
    ranks: np.ndarray  # (levels,) int
    codes: np.ndarray  # (k,) int: what each contact violates (Eq 26-30)
    flags: np.ndarray  # (3,) int: finite, violated, contact-space status


#: ``TickResult.flags`` entries.
FINITE, VIOLATED, STATUS = 0, 1, 2
#: Table rows at which a solve buffer's ``LevelWork``, ``InternalWork`` and ``LinkageWork`` start.
LEVEL_BASE = len(TickResult._fields)
INTERNAL_BASE = LEVEL_BASE + LEVEL_FIELDS
LINKAGE_BASE = INTERNAL_BASE + INTERNAL_FIELDS
#: Bits of ``engine_tick``'s ``flags``: what it computes (else it is in place) and how.
GATHER = 1  # the contact geometry from the robot model's frames
CONTACT_OPERATORS = 2  # Eq 5-12, 47
BUILD_ROWS = 4  # W_int and W_int - C
LEVEL_OPERATORS = 8  # Eq 36, 43, 45
SOLVE = 16  # the torques and what follows them (``_tick_into``)
REGULATE = 32  # with Eq 57 and the planner's summary
WITH_LINKAGE = 64  # the summary's controllable projector and κ(W_int N)
USE_POSTURE = 128  # with the residual posture (Eq 35)
SOFTEN = 256  # the level operators with the directions the levels above took pushed gently (``soft_inertia``)
MODEL_TICK = GATHER | CONTACT_OPERATORS | BUILD_ROWS | LEVEL_OPERATORS | SOLVE


def solve_work(layout: ContactLayout, rows: Sequence[int], internal_rows: int, nv: int) -> WorkArrays:
    """The solve buffer of a contact set and level shape: ``TickResult``, ``LevelWork``,
    ``InternalWork``, ``LinkageWork``."""
    n, ns, k, levels = nv - 6, layout.ns, len(layout.contacts), len(rows)
    result = {"torques": (float, (n,)), "raw_torques": (float, (n,)), "wrenches": (float, (ns,)),
              "internal_forces": (float, (internal_rows,)), "internal_reference": (float, (internal_rows,)),
              "estimates": (float, (k, COLUMNS)), "forces": (float, (int(sum(rows)),)),
              "level_torques": (float, (levels, n)), "kappas": (float, (levels,)), "net": (float, (6,)),
              "controllable": (float, (internal_rows, internal_rows)), "linkage_kappa": (float, (1,)),
              "ranks": (int, (levels,)), "codes": (int, (k,)), "flags": (int, (3,))}
    return WorkArrays((TickResult, result), (LevelWork, level_work_shapes(rows, nv)),
                      (InternalWork, internal_work_shapes(internal_rows, ns, n)),
                      (LinkageWork, linkage_work_shapes(internal_rows, ns)))


@njit(cache=True)
def _result_views(floats: np.ndarray, ints: np.ndarray, table: np.ndarray) -> TickResult:
    return TickResult(vector(floats, table, 0), vector(floats, table, 1), vector(floats, table, 2),
                      vector(floats, table, 3), vector(floats, table, 4), matrix(floats, table, 5),
                      vector(floats, table, 6), matrix(floats, table, 7), vector(floats, table, 8),
                      vector(floats, table, 9), matrix(floats, table, 10), vector(floats, table, 11),
                      int_vector(ints, table, 12), int_vector(ints, table, 13), int_vector(ints, table, 14))


@njit(cache=True, fastmath={"contract"})
def _tick_into(h: np.ndarray, frames: FrameArrays, stack: StackArrays, contact: ContactWork, solve: tuple,
               result: TickResult, levels: LevelWork, internal: InternalWork, request: tuple,
               effort_limits: np.ndarray, flags: int) -> None:
    """Given the contact operators (Eq 5-12) and the level operators of ``stack``: Eq 33-43 →
    Eq 57 → saturation → Eq 6, 16-17, 26-30 and the planner's summary, into ``result``.

    ``request``: the internal-force reference Eq 57 is asked for (from ``InternalForcePlanner``),
    the closed-loop correction added to it, and the CoP targets with their flags (rows ``C`` of
    W_int - C, ``regulated_rows_into``). The reported reference is ``reference + C F_c`` without
    the correction (a tension's reference is reported exactly as requested); the planner's net
    wrench is that of the task torques alone, whatever internal forces and saturation do."""
    reference, correction, _, _ = request
    Z = contact.Z[: contact.internal[0]]
    raw = result.raw_torques
    level_torques_into(levels, contact.Psi_u[6:], contact.upper, Z, contact.free_acceleration, stack,
                       flags & USE_POSTURE != 0, raw, result.forces, result.level_torques)
    task_wrenches, wrenches = internal.task_wrenches, result.wrenches
    reaction_wrenches_into(contact.Jbar_s_T, contact.Lambda_s, contact.dJs_v, h, raw, task_wrenches)  # Eq 6
    copy_vector(task_wrenches, wrenches)
    applied = result.internal_reference
    if flags & REGULATE:
        for i in range(applied.shape[0]):
            applied[i] = reference[i] + correction[i]
        internal_force_into(contact.Jbar_s_T, Z, applied, internal)
        for j in range(raw.shape[0]):  # Eq 49
            raw[j] += internal.torques[j]
        for r in range(wrenches.shape[0]):
            wrenches[r] += internal.wrench_change[r]
    limited = result.torques
    saturated = False
    finite = True
    for j in range(raw.shape[0]):
        value = min(max(raw[j], -effort_limits[j]), effort_limits[j])
        saturated |= value != raw[j]
        finite &= np.isfinite(raw[j])
        limited[j] = value
    if saturated:
        reaction_wrenches_into(contact.Jbar_s_T, contact.Lambda_s, contact.dJs_v, h, limited, wrenches)
    estimate_table_into(contact.rotations, contact.anchors, contact.flat, contact.half_sizes, contact.row_starts,
                        wrenches, contact.friction[0], result.estimates)
    if flags & REGULATE and finite:
        kappa, violated = plan_summary_into(contact.anchors, contact.flat, contact.row_starts, frames.com, wrenches,
                                            task_wrenches, contact.rotations, contact.half_sizes, contact.friction[0],
                                            internal.W_regulated, contact.first_is_flat[0] != 0,
                                            flags & WITH_LINKAGE != 0, result.net, result.codes, *solve, LINKAGE_BASE)
        copy_matrix(linkage_views(*solve, LINKAGE_BASE).projector, result.controllable)
    else:  # nothing to plan
        result.net[:] = 0.0
        result.codes[:] = 0
        result.controllable[:] = 0.0
        kappa, violated = 1.0, False
    W, W_regulated = internal.W, internal.W_regulated
    for i in range(W.shape[0]):  # W_int F_c, and reference + C F_c with C = W_int - (W_int - C)
        total = cop_part = 0.0
        for r in range(uint64(W.shape[1])):
            total += W[i, r] * wrenches[r]
            cop_part += (W[i, r] - W_regulated[i, r]) * wrenches[r]
        result.internal_forces[i] = total
        applied[i] = reference[i] + cop_part
    result.linkage_kappa[0] = kappa
    result.flags[FINITE] = finite
    result.flags[VIOLATED] = violated


@njit(cache=True)
def engine_tick(Minv: np.ndarray, h: np.ndarray, frames: tuple, stack: tuple, contact: tuple, solve: tuple,
                request: tuple, effort_limits: np.ndarray, flags: int) -> int:
    """The engine's one compiled entry point: what ``flags`` asks, in this order (a model tick asks
    for all of it):

    * ``GATHER``: the contact geometry from the robot model's tracked frames;
    * ``CONTACT_OPERATORS``: the contact operators (Eq 5-12, 47) at A⁻¹ (``Minv``) and b + g (``h``);
      the rest is skipped when they fail (the status returned, and in ``TickResult.flags``);
    * ``BUILD_ROWS``: W_int and W_int - C at the geometry (``regulated_rows_into``);
    * ``LEVEL_OPERATORS``: the level operators of ``stack`` (Eq 36, 43, 45), with their κ and ranks;
    * ``SOLVE``: the torques and what follows them (``_tick_into``).

    ``frames``, ``stack``, ``contact``, ``solve``: the (floats, ints, table) of the robot model's
    ``FrameArrays``, a ``StackArrays``, the contact set's ``ContactWork`` and a solve buffer
    (``solve_work``); ``request``: see ``_tick_into``. One entry point, so that one warm-up call
    compiles (or loads) every path a tick can take, and numba builds its code once."""
    frame_arrays, contact_arrays, stack_arrays_ = frame_views(*frames), contact_views(*contact), stack_views(*stack)
    result, levels, internal = (_result_views(*solve), level_views(*solve, LEVEL_BASE),
                                internal_views(*solve, INTERNAL_BASE))
    if flags & GATHER:
        gather_geometry_into(frame_arrays, contact_arrays)
    if flags & CONTACT_OPERATORS:
        status = contact_operators_into(Minv, h, contact_arrays)
        result.flags[STATUS] = status
        if status != 0:
            return status
    if flags & BUILD_ROWS:
        _, _, cop, has_cop = request
        regulated_rows_into(contact_arrays.anchors, contact_arrays.rotations, contact_arrays.flat,
                            contact_arrays.row_starts, cop, has_cop, internal.W, internal.W_regulated)
    if flags & LEVEL_OPERATORS:
        level_operators_into(contact_arrays.Psi_u, contact_arrays.upper, stack_arrays_.jacobian,
                             stack_arrays_.level_ends, levels, flags & SOFTEN != 0)
        copy_vector(levels.kappas, result.kappas)
        copy_vector(levels.ranks, result.ranks)
    if flags & SOLVE:
        _tick_into(h, frame_arrays, stack_arrays_, contact_arrays, solve, result, levels, internal, request,
                   effort_limits, flags)
    return 0
