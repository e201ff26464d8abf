"""Frame placements, Jacobians and drifts of many frames at once, read out of Pinocchio's data.

Pinocchio's ``computeJointJacobiansTimeVariation`` fills ``J`` and ``J̇`` of every joint (WORLD
convention: the spatial velocity at the world origin). For a frame at world point ``p``, attached
to a joint whose support (the joints from the root to it) has velocity columns ``S``, the
LOCAL_WORLD_ALIGNED quantities are, on the columns ``S`` only (zero elsewhere):

* ``J_f = [J_lin - p × J_ang ; J_ang]`` (the point's velocity ``v_p = v_O + ω × p``);
* ``J̇_f v = [J̇_lin v - ṗ × ω - p × (J̇_ang v) ; J̇_ang v]`` with ``ω = J_ang v`` and ``ṗ`` the
  point's velocity: the classical acceleration at zero joint acceleration (the drift of Eq 38).

One compiled call does this for every tracked frame (``frame_kinematics``), instead of one
``getFrameJacobian`` and one ``getFrameClassicalAcceleration`` call (and two fresh arrays) per
frame and per task, and gathers each tracked frame's placement and the centre of mass into the
same buffer (``FrameArrays``): what the tasks and the engine read, in one buffer the compiled code
takes whole.

The placements come from ``placement_table``: a read-only view of Pinocchio's ``data.oMf`` (one
contiguous ``std::vector`` of SE3, 12 doubles each: the rotation column by column, then the
translation), checked against Pinocchio's own accessors when it is made.
"""

from __future__ import annotations

import ctypes
from typing import NamedTuple

import numpy as np
import pinocchio as pin
from numba import uint64

from wbosc.controller.kernel_cache import njit
from wbosc.controller.work_arrays import WorkArrays, cube, int_matrix, int_vector, matrix, vector

#: Doubles per placement in ``data.oMf``: a 3 x 3 rotation (column-major) then a translation.
SE3_DOUBLES = 12


def support_columns(model: pin.Model, frame_id: int) -> np.ndarray:
    """Velocity indices of the joints that move a frame (root to its parent joint)."""
    joint = model.frames[frame_id].parentJoint
    columns = [model.joints[j].idx_v + k for j in model.supports[joint] if j > 0 for k in range(model.joints[j].nv)]
    return np.array(columns, dtype=np.int64)


def placement_table(data: pin.Data) -> np.ndarray | None:
    """A read-only (frames, 12) view of ``data.oMf``, or None when Pinocchio does not lay the
    placements out as one contiguous array of column-major SE3 (then they are copied frame by
    frame). The view is valid while ``data`` lives."""
    placements = data.oMf
    count = len(placements)
    if count == 0:
        return None

    def address(array: np.ndarray) -> int:
        return int(array.__array_interface__["data"][0])

    start = address(placements[0].rotation)
    for i in range(count):
        placement = placements[i]
        if (address(placement.rotation) != start + 8 * SE3_DOUBLES * i or placement.rotation.strides != (8, 24)
                or address(placement.translation) != start + 8 * (SE3_DOUBLES * i + 9)):
            return None
    table = np.frombuffer((ctypes.c_double * (SE3_DOUBLES * count)).from_address(start),  # type: ignore[call-overload]  # a ctypes array is a buffer; typeshed's Array does not say so
                          dtype=np.float64)
    table = table.reshape(count, SE3_DOUBLES)
    table.flags.writeable = False
    for i in range(count):
        if not (np.array_equal(table[i, :9].reshape(3, 3).T, placements[i].rotation)
                and np.array_equal(table[i, 9:], placements[i].translation)):
            return None
    return table


class FrameArrays(NamedTuple):
    """The tracked frames' kinematics and the centre of mass, at the last model update."""

    jacobians: np.ndarray  # (k, 6, nv) J_f [linear; angular], world axes at the frame
    drifts: np.ndarray  # (k, 6) J̇_f v
    positions: np.ndarray  # (k, 3) frame origins, world
    rotations: np.ndarray  # (k, 3, 3) frame rotations, world
    com: np.ndarray  # (3,) centre of mass
    com_jacobian: np.ndarray  # (3, nv)
    com_drift: np.ndarray  # (3,) J̇_com v
    columns: np.ndarray  # (k, nv) int: frame f's support columns (first ``counts[f]``)
    counts: np.ndarray  # (k,) int
    frame_ids: np.ndarray  # (k,) int: Pinocchio frame ids


def frame_arrays(columns: list[np.ndarray], frame_ids: list[int], nv: int) -> WorkArrays:
    """``FrameArrays`` for frames with these support columns and ids."""
    k = len(frame_ids)
    work = WorkArrays((FrameArrays, {
        "jacobians": (float, (k, 6, nv)), "drifts": (float, (k, 6)), "positions": (float, (k, 3)),
        "rotations": (float, (k, 3, 3)), "com": (float, (3,)), "com_jacobian": (float, (3, nv)),
        "com_drift": (float, (3,)), "columns": (int, (k, nv)), "counts": (int, (k,)), "frame_ids": (int, (k,))}))
    views = work.views[FrameArrays]
    for f, support in enumerate(columns):
        views.columns[f, : len(support)] = support
        views.counts[f] = len(support)
    views.frame_ids[:] = frame_ids
    return work


@njit(cache=True)
def frame_views(floats: np.ndarray, ints: np.ndarray, table: np.ndarray) -> FrameArrays:
    """``FrameArrays`` of a ``frame_arrays`` buffer."""
    return FrameArrays(cube(floats, table, 0), matrix(floats, table, 1), matrix(floats, table, 2),
                       cube(floats, table, 3), vector(floats, table, 4), matrix(floats, table, 5),
                       vector(floats, table, 6), int_matrix(ints, table, 7), int_vector(ints, table, 8),
                       int_vector(ints, table, 9))


@njit(cache=True)
def _placements_into(placements: np.ndarray, com: np.ndarray, frames: FrameArrays) -> None:
    """Each tracked frame's position and rotation from the placement table, and the CoM."""
    for f in range(frames.frame_ids.shape[0]):
        row = placements[frames.frame_ids[f]]
        for a in range(3):
            frames.positions[f, a] = row[9 + a]
            for b in range(3):
                frames.rotations[f, a, b] = row[3 * b + a]
    for a in range(3):
        frames.com[a] = com[a]


@njit(cache=True)
def frame_placements(placements: np.ndarray, com: np.ndarray, floats: np.ndarray, ints: np.ndarray,
                     table: np.ndarray) -> None:
    """``_placements_into`` on a ``frame_arrays`` buffer (a servo tick's kinematics update)."""
    _placements_into(placements, com, frame_views(floats, ints, table))


@njit(cache=True)
def frame_kinematics(J: np.ndarray, dJ: np.ndarray, v: np.ndarray, placements: np.ndarray, com: np.ndarray,
                     com_jacobian: np.ndarray, com_drift: np.ndarray, floats: np.ndarray, ints: np.ndarray,
                     table: np.ndarray) -> None:
    """Fill a ``frame_arrays`` buffer: placements, J_f (k, 6, nv) and J̇_f v (k, 6) of the tracked
    frames, and the centre of mass with its Jacobian and drift. Columns outside a frame's support
    are left as they are (zero from allocation)."""
    frames = frame_views(floats, ints, table)
    _placements_into(placements, com, frames)
    for a in range(3):
        frames.com_drift[a] = com_drift[a]
        for j in range(com_jacobian.shape[1]):
            frames.com_jacobian[a, j] = com_jacobian[a, j]
    for f in range(frames.positions.shape[0]):
        px, py, pz = frames.positions[f, 0], frames.positions[f, 1], frames.positions[f, 2]
        jac = frames.jacobians[f]
        vx = vy = vz = 0.0  # ṗ
        wx = wy = wz = 0.0  # ω
        dlx = dly = dlz = 0.0  # J̇_lin v
        dax = day = daz = 0.0  # J̇_ang v
        for index in range(uint64(frames.counts[f])):
            c = frames.columns[f, index]
            ax, ay, az = J[3, c], J[4, c], J[5, c]
            lx = J[0, c] - (py * az - pz * ay)
            ly = J[1, c] - (pz * ax - px * az)
            lz = J[2, c] - (px * ay - py * ax)
            jac[0, c], jac[1, c], jac[2, c] = lx, ly, lz
            jac[3, c], jac[4, c], jac[5, c] = ax, ay, az
            rate = v[c]
            vx += lx * rate
            vy += ly * rate
            vz += lz * rate
            wx += ax * rate
            wy += ay * rate
            wz += az * rate
            dlx += dJ[0, c] * rate
            dly += dJ[1, c] * rate
            dlz += dJ[2, c] * rate
            dax += dJ[3, c] * rate
            day += dJ[4, c] * rate
            daz += dJ[5, c] * rate
        drifts = frames.drifts
        drifts[f, 0] = dlx - (vy * wz - vz * wy) - (py * daz - pz * day)
        drifts[f, 1] = dly - (vz * wx - vx * wz) - (pz * dax - px * daz)
        drifts[f, 2] = dlz - (vx * wy - vy * wx) - (px * day - py * dax)
        drifts[f, 3], drifts[f, 4], drifts[f, 5] = dax, day, daz
