"""Free-flyer state conversion between MuJoCo and Pinocchio.

The two libraries describe the same floating-base state with different conventions:

============  ===========================  ===========================================
              MuJoCo (free joint)          Pinocchio (``JointModelFreeFlyer``)
============  ===========================  ===========================================
position      ``qpos = [x y z, w x y z]``  ``q = [x y z, x y z w]``
linear vel.   world axes                   base (local) axes
angular vel.  base (local) axes            base (local) axes
============  ===========================  ===========================================

Joint coordinates after the base (``qpos[7:]`` / ``q[7:]``, ``qvel[6:]`` / ``v[6:]``) are
identical. So ``v[:3] = R^T qvel[:3]`` with ``R`` the base rotation, and the angular part is
copied. ``pinocchio_state`` runs every servo tick (one compiled call for the whole state);
the two array conversions are its reference (and convert single states elsewhere).
"""

from __future__ import annotations

import numpy as np

from wbosc.controller.kernel_cache import njit
from wbosc.controller.rotations import quat_wxyz_to_matrix


def mujoco_to_pinocchio(qpos: np.ndarray, qvel: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Convert a MuJoCo free-flyer state ``(qpos, qvel)`` to Pinocchio ``(q, v)`` (new arrays)."""
    q = np.array(qpos, dtype=float)
    v = np.array(qvel, dtype=float)
    w, x, y, z = q[3:7].tolist()
    q[3:7] = (x, y, z, w)
    v[:3] = qvel[:3] @ quat_wxyz_to_matrix(w, x, y, z)  # Rᵀ v = (vᵀ R)ᵀ
    return q, v


def pinocchio_to_mujoco(q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Convert a Pinocchio free-flyer state ``(q, v)`` to MuJoCo ``(qpos, qvel)`` (new arrays)."""
    qpos = np.array(q, dtype=float)
    qvel = np.array(v, dtype=float)
    x, y, z, w = q[3:7]
    qpos[3] = w
    qpos[4:7] = (x, y, z)
    qvel[:3] = quat_wxyz_to_matrix(w, x, y, z) @ v[:3]
    return qpos, qvel


@njit(cache=True)
def pinocchio_state(qpos: np.ndarray, qvel: np.ndarray, qpos_index: np.ndarray,
                    qvel_index: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Pinocchio ``(q, v)`` (new arrays) of a MuJoCo state whose free joint comes first and
    whose joint coordinates are ``qpos[qpos_index]``, ``qvel[qvel_index]`` (the model's joint
    order): ``mujoco_to_pinocchio`` on the free joint, the joints gathered, in one call."""
    q = np.empty(7 + qpos_index.shape[0])
    v = np.empty(6 + qvel_index.shape[0])
    w, x, y, z = qpos[3], qpos[4], qpos[5], qpos[6]
    q[0], q[1], q[2] = qpos[0], qpos[1], qpos[2]
    q[3], q[4], q[5], q[6] = x, y, z, w
    R = quat_wxyz_to_matrix(w, x, y, z)
    for i in range(3):  # v_lin = Rᵀ qvel_lin
        v[i] = qvel[0] * R[0, i] + qvel[1] * R[1, i] + qvel[2] * R[2, i]
    v[3], v[4], v[5] = qvel[3], qvel[4], qvel[5]
    for i in range(qpos_index.shape[0]):
        q[7 + i] = qpos[qpos_index[i]]
    for i in range(qvel_index.shape[0]):
        v[6 + i] = qvel[qvel_index[i]]
    return q, v
