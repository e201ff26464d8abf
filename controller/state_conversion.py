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
copied. These run every servo tick, hence plain numpy and a closed-form rotation matrix.
"""

from __future__ import annotations

import numpy as np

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
