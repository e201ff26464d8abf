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

import numpy as np

#: Share of each sole's half-sizes (its CoP support rectangle, Eq 30) the governor keeps the
#: predicted CoP within: room for the plant's contact to differ from the model's.
COP_SHARE = 0.8


def sole_margins(rotations: np.ndarray, row_starts: np.ndarray, flat: np.ndarray, half_sizes: np.ndarray,
                 wrenches: np.ndarray) -> np.ndarray:
    """The margins of every flat contact, each >= 0 when satisfied and linear in ``wrenches``
    (stacked contact wrenches, force then moment at the anchor, world axes): the normal force,
    and ``COP_SHARE h f_n ∓ m`` for the CoP's two surface axes (CoP x = -m_y / f_n, y = m_x / f_n,
    Eq 16-17)."""
    margins: list[float] = []
    for i in np.flatnonzero(flat):
        start = row_starts[i]
        force = rotations[i].T @ wrenches[start:start + 3]
        moment = rotations[i].T @ wrenches[start + 3:start + 6]
        fn = force[2]
        half_x, half_y = COP_SHARE * half_sizes[i]
        margins += (fn, half_x * fn + moment[1], half_x * fn - moment[1], half_y * fn - moment[0],
                    half_y * fn + moment[0])
    return np.asarray(margins, dtype=float)


def feasible_scale(asked: np.ndarray, still: np.ndarray) -> float:
    """The largest ``s`` in [0, 1] with ``still + s (asked - still) >= 0`` for every margin that
    ``asked`` (s = 1) violates (0 when ``still`` violates one of those too). A margin that only
    ``still`` violates is not looked at (it holds at s = 1; at a smaller factor it may not)."""
    scale = 1.0
    for at_one, at_zero in zip(asked.tolist(), still.tolist()):
        if at_one < 0.0:
            scale = min(scale, 0.0 if at_zero <= 0.0 else at_zero / (at_zero - at_one))
    return scale
