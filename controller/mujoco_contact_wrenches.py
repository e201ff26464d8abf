"""Per-link contact wrenches from MuJoCo's contact list, in one compiled pass.

What a robot's force sensors would report, read off the simulation: for each link, the sum of the
wrenches its active contacts receive, in world axes, moments about a given point. MuJoCo's contact
frame has its normal pointing from geom1 to geom2, and a contact's force in that frame (what
``mj_contactForce`` copies out) is the force geom1 exerts on geom2. With elliptic cones that
contact-frame force is stored in ``efc_force`` itself, so the kernel reads it there; pyramidal
cones need ``mj_contactForce`` (a C call per contact), and the caller passes its results in.

The plant senses every tick of an internal-force loop: done with numpy on small arrays this cost
about 52 µs per tick (measured on the G1 standing, 8 contacts), compiled about 6 µs.
"""

from __future__ import annotations

import mujoco
import numpy as np

from wbosc.controller.kernel_cache import njit


def link_contact_wrenches(model: mujoco.MjModel, data: mujoco.MjData, body_ids: np.ndarray,
                          points: np.ndarray) -> np.ndarray:
    """(len(body_ids), 6) ``[force; moment]`` of the environment on each MuJoCo body, world axes,
    moments about ``points`` (one row per body)."""
    if data.ncon == 0:
        return np.zeros((len(body_ids), 6))
    contacts = data.contact
    elliptic = model.opt.cone == mujoco.mjtCone.mjCONE_ELLIPTIC
    local = np.zeros((0, 6))
    if not elliptic:
        local = np.zeros((data.ncon, 6))
        receiving = _touching(model.geom_bodyid, contacts.geom1, contacts.geom2, contacts.efc_address, body_ids)
        for c in np.flatnonzero(receiving):
            mujoco.mj_contactForce(model, data, int(c), local[c])
    return _wrenches(model.geom_bodyid, contacts.geom1, contacts.geom2, contacts.efc_address, contacts.dim,
                     contacts.frame, contacts.pos, data.efc_force, local, elliptic, body_ids, points)


def load_kernels(model: mujoco.MjModel, data: mujoco.MjData, contacts: slice) -> None:
    """Compile or load the kernels of :func:`link_contact_wrenches` for ``data``'s contacts cut
    to ``contacts`` (numba types a view of several contacts, strided, unlike one of a single
    contact, contiguous: a plant loads both, ``MujocoPlant._load_kernels``)."""
    c = data.contact
    geom1, geom2, efc_address, dim, frame, pos = (array[contacts] for array in (c.geom1, c.geom2, c.efc_address,
                                                                                 c.dim, c.frame, c.pos))
    body_ids, points = np.zeros(2, dtype=np.int64), np.zeros((2, 3))
    elliptic = model.opt.cone == mujoco.mjtCone.mjCONE_ELLIPTIC
    _touching(model.geom_bodyid, geom1, geom2, efc_address, body_ids)
    _wrenches(model.geom_bodyid, geom1, geom2, efc_address, dim, frame, pos, data.efc_force,
              np.zeros((0 if elliptic else len(geom1), 6)), elliptic, body_ids, points)


@njit(cache=True)
def _touching(geom_body, geom1, geom2, efc_address, body_ids):
    """Per contact: active (in the constraint solver) and on one of ``body_ids``."""
    result = np.zeros(geom1.shape[0], dtype=np.bool_)
    for c in range(geom1.shape[0]):
        if efc_address[c] < 0:
            continue
        for body in body_ids:
            if geom_body[geom1[c]] == body or geom_body[geom2[c]] == body:
                result[c] = True
    return result


@njit(cache=True)
def _wrenches(geom_body, geom1, geom2, efc_address, dim, frame, pos, efc_force, local, elliptic, body_ids, points):
    """Sum, per body, the world wrench of every active contact it is part of: ``+`` when it is the
    contact's geom2 (it receives the force), ``-`` when geom1."""
    wrenches = np.zeros((body_ids.shape[0], 6))
    force_local = np.zeros(3)
    torque_local = np.zeros(3)
    force = np.zeros(3)  # world axes: frame rows are the normal and the two tangents
    torque = np.zeros(3)
    for c in range(geom1.shape[0]):
        if efc_address[c] < 0:
            continue
        body1, body2 = geom_body[geom1[c]], geom_body[geom2[c]]
        if elliptic:
            for k in range(3):
                force_local[k] = efc_force[efc_address[c] + k] if k < dim[c] else 0.0
                torque_local[k] = efc_force[efc_address[c] + 3 + k] if k + 3 < dim[c] else 0.0
        else:
            force_local[:] = local[c, :3]
            torque_local[:] = local[c, 3:]
        force[:] = 0.0
        torque[:] = 0.0
        for j in range(3):
            for i in range(3):
                force[i] += frame[c, 3 * j + i] * force_local[j]
                torque[i] += frame[c, 3 * j + i] * torque_local[j]
        for row in range(body_ids.shape[0]):
            sign = (1.0 if body2 == body_ids[row] else 0.0) - (1.0 if body1 == body_ids[row] else 0.0)
            if sign == 0.0:
                continue
            arm = pos[c] - points[row]
            wrenches[row, :3] += sign * force
            wrenches[row, 3] += sign * (torque[0] + arm[1] * force[2] - arm[2] * force[1])
            wrenches[row, 4] += sign * (torque[1] + arm[2] * force[0] - arm[0] * force[2])
            wrenches[row, 5] += sign * (torque[2] + arm[0] * force[1] - arm[1] * force[0])
    return wrenches
