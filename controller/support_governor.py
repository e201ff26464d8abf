"""Motion slowed on the ticks it would tip a sole (beyond the seed).

The seed's recursion treats the contacts as bilateral: it commands whatever torques the tasks ask
for, and reports the CoP of each contact (Eq 16-17, 30) without acting on it. A flat sole whose
predicted CoP leaves its surface (or that would pull on the ground) is rotating about its edge on
the plant: the robot tips. The governor scales the motion references of the stack, ``a_ref`` of
every governed motion level and the residual posture's, by one factor ``s`` in [0, 1], the
largest that keeps every flat contact's predicted CoP within ``COP_SHARE`` of its half-sizes and
its normal force non-negative. Force-controlled levels and constraints (joint-limit locks, the
one-sided bounds of repulsion fields) keep their references, so the hierarchy still holds them
exactly.

The torques are affine in the references at fixed operators, and the contact wrenches affine in
the torques (Eq 6), so each sole's margins are affine in ``s``: from the wrenches of the tick as
asked (``s = 1``) and with every governed reference at zero (``s = 0``: the tasks hold their
velocities) the largest feasible ``s`` is one division per margin. When even ``s = 0`` violates a
margin (the state itself is tipping) ``s = 0``. Exact to saturation: clipped torques break the
affinity, which then only approximates.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

from wbosc.controller.contact_estimates import COP_LOCAL, NORMAL
from wbosc.controller.contact_space import ContactGeometry
from wbosc.controller.stack_layout import StackArrays
from wbosc.controller.task_level import TaskLevel

#: Share of each sole's half-sizes (its CoP support rectangle, Eq 30) the governor keeps the
#: predicted CoP within: room for the plant's contact to differ from the model's.
COP_SHARE = 0.8


def would_tip(flat: np.ndarray, half_sizes: np.ndarray, estimates: np.ndarray) -> bool:
    """Whether a ``flat`` sole's predicted CoP (``estimates``: the tick's ``estimate_table``, Eq 16-17)
    leaves ``COP_SHARE`` of its half-sizes, or its normal force is negative: :func:`sole_margins`'s
    test from what the tick computed anyway (False for non-finite estimates)."""
    soles = estimates[flat]
    cops = np.abs(soles[:, COP_LOCAL:COP_LOCAL + 2])
    return bool(np.any(soles[:, NORMAL] < 0.0) or np.any(cops > COP_SHARE * half_sizes[flat]))


def sole_margins(rotations: np.ndarray, row_starts: np.ndarray, flat: np.ndarray, half_sizes: np.ndarray,
                 wrenches: np.ndarray) -> np.ndarray:
    """The margins of every flat contact, five each, >= 0 when satisfied and linear in ``wrenches``
    (stacked contact wrenches, force then moment at the anchor, world axes): the normal force,
    and ``COP_SHARE h f_n ∓ m`` for the CoP's two surface axes (CoP x = -m_y / f_n, y = m_x / f_n,
    Eq 16-17)."""
    starts = row_starts[flat][:, None]
    local = np.einsum("kji,kjc->kic", rotations[flat], wrenches[starts + np.arange(6)].reshape(-1, 2, 3)
                      .transpose(0, 2, 1))  # (k, 3, 2): force and moment columns in each surface frame
    fn, moment = local[:, 2, 0], local[:, :, 1]
    half = COP_SHARE * half_sizes[flat]
    return np.stack([fn, half[:, 0] * fn + moment[:, 1], half[:, 0] * fn - moment[:, 1],
                     half[:, 1] * fn - moment[:, 0], half[:, 1] * fn + moment[:, 0]], axis=1).ravel()


def feasible_scale(asked: np.ndarray, still: np.ndarray) -> float:
    """The largest ``s`` in [0, 1] with ``still + s (asked - still) >= 0`` for every margin that
    ``asked`` (s = 1) violates (0 when ``still`` violates one of those too). A margin that only
    ``still`` violates is not looked at (it holds at s = 1; at a smaller factor it may not)."""
    violated = asked < 0.0
    if not violated.any():
        return 1.0
    at_one, at_zero = asked[violated], still[violated]
    if np.any(at_zero <= 0.0):
        return 0.0
    return float(np.min(at_zero / (at_zero - at_one)))


def govern(geometry: ContactGeometry, estimates: np.ndarray, wrenches: np.ndarray, stack: StackArrays,
           levels: Sequence[TaskLevel], use_posture: bool, solve_again: Callable[[], object]) -> float:
    """The governor on a tick just solved: ``estimates`` and ``wrenches`` are its result's (read
    again after each solve), ``stack`` holds the references of ``levels`` (and the residual
    posture's, with ``use_posture``) and ``solve_again`` solves the torques again at the tick's
    operators. When a sole would tip, the governed references are scaled in place by the largest
    feasible factor, with two more solves (on those ticks only). Returns the factor."""
    if not would_tip(geometry.flat, geometry.half_sizes, estimates):
        return 1.0
    soles = (geometry.rotations, geometry.row_starts, geometry.flat, geometry.half_sizes)
    asked = sole_margins(*soles, wrenches)
    governed = np.zeros(stack.reference.shape[0], dtype=bool)
    for level, end in zip(levels, stack.level_ends.tolist()):
        governed[end - level.jacobian.shape[0]:end] = (level.governed and not level.force_control
                                                       and not level.one_sided)  # bounds stay bounds
    references = stack.reference[governed]
    posture = stack.posture_reference.copy() if use_posture else None
    stack.reference[governed] = 0.0
    if posture is not None:
        stack.posture_reference[:] = 0.0
    solve_again()
    scale = feasible_scale(asked, sole_margins(*soles, wrenches))
    stack.reference[governed] = scale * references
    if posture is not None:
        stack.posture_reference[:] = scale * posture
    solve_again()
    return scale
