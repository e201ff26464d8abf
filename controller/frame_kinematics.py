"""Frame Jacobians and drifts of many frames at once, read out of Pinocchio's joint Jacobians.

Pinocchio's ``computeJointJacobiansTimeVariation`` fills ``J`` and ``J̇`` of every joint (WORLD
convention: the spatial velocity at the world origin). For a frame at world point ``p``, attached
to a joint whose support (the joints from the root to it) has velocity columns ``S``, the
LOCAL_WORLD_ALIGNED quantities are, on the columns ``S`` only (zero elsewhere):

* ``J_f = [J_lin - p × J_ang ; J_ang]`` (the point's velocity ``v_p = v_O + ω × p``);
* ``J̇_f v = [J̇_lin v - ṗ × ω - p × (J̇_ang v) ; J̇_ang v]`` with ``ω = J_ang v`` and ``ṗ`` the
  point's velocity: the classical acceleration at zero joint acceleration (the drift of Eq 38).

One compiled call does this for every tracked frame, instead of one ``getFrameJacobian`` and one
``getFrameClassicalAcceleration`` call (and two fresh arrays) per frame and per task.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
from numba import njit


def support_columns(model: pin.Model, frame_id: int) -> np.ndarray:
    """Velocity indices of the joints that move a frame (root to its parent joint)."""
    joint = model.frames[frame_id].parentJoint
    columns = [model.joints[j].idx_v + k for j in model.supports[joint] if j > 0 for k in range(model.joints[j].nv)]
    return np.array(columns, dtype=np.int64)


@njit(cache=True)
def frame_kinematics(J: np.ndarray, dJ: np.ndarray, v: np.ndarray, positions: np.ndarray, columns: np.ndarray,
                     counts: np.ndarray, jacobians: np.ndarray, drifts: np.ndarray) -> None:
    """Write J_f (k, 6, nv) and J̇_f v (k, 6) of k frames at ``positions`` (k, 3); frame f uses the
    first ``counts[f]`` entries of ``columns[f]``. Columns outside a frame's support are left as
    they are (zero from allocation)."""
    for f in range(positions.shape[0]):
        px, py, pz = positions[f, 0], positions[f, 1], positions[f, 2]
        jac = jacobians[f]
        vx = vy = vz = 0.0  # ṗ
        wx = wy = wz = 0.0  # ω
        dlx = dly = dlz = 0.0  # J̇_lin v
        dax = day = daz = 0.0  # J̇_ang v
        for index in range(counts[f]):
            c = columns[f, index]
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
        drifts[f, 0] = dlx - (vy * wz - vz * wy) - (py * daz - pz * day)
        drifts[f, 1] = dly - (vz * wx - vx * wz) - (pz * dax - px * daz)
        drifts[f, 2] = dlz - (vx * wy - vy * wx) - (px * day - py * dax)
        drifts[f, 3], drifts[f, 4], drifts[f, 5] = dax, day, daz
