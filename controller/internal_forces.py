"""Internal forces and contact CoPs through the virtual linkage model (seed Eq 18-21, 46-58).

Internal quantities are linear functions ``F_int = W_int F_c`` of the stacked contact wrenches
(world axes, each taken at its contact's nominal CoP anchor):

* for every flat contact, the two tangential moments at the anchor (``m_cop``; zero means the CoP
  sits at the anchor, Eq 51) and the normal moment ``m_n``, both in the surface frame (Eq 22);
* for every pair of contacts (i, j), the tension ``t_ij = ½ e_ijᵀ (f_j - f_i)`` along the unit
  vector ``e_ij`` from anchor i to anchor j. With contact wrenches exerted by the environment on
  the robot, ``t_ij > 0`` when the robot squeezes the contacts towards each other (as a two-hand
  grasp squeezes a box) and ``t_ij < 0`` when it pushes them apart.

These rows span the 6(n_s - 1) internal directions; with two flat feet there are 7 rows of rank 6
(the moments along the line between the feet are tied by the CoM's moment balance), so the
controller of Eq 57 uses the Moore-Penrose left pseudo-inverse: a least-squares fit.

Torques that change only internal forces are ``L*ᵀ Γ_int = Z γ`` (Eq 47-48) with ``Z`` from
``ContactSpace``. The map from ``γ`` to internal forces is ``D = W_int J̄_s[6:]ᵀ Z`` (the transpose of
Eq 53 restricted to range(L*)), so Eq 57 becomes ``γ = D⁺ (F_int,ref - F_int(Γ_tasks))``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from itertools import combinations

import numpy as np
from numba import njit

from controller.contact_space import ContactSpace
from controller.linalg import cholesky_inverse
from controller.robot_model import RobotModel


@dataclass
class InternalForceReference:
    """Desired internal forces (Eq 51): tensions by contact pair, normal moments by contact, and
    optional CoP targets ``(x, y)`` in the surface frame relative to a flat contact's anchor.

    Unlisted quantities are regulated to zero, so by default every CoP is held at its anchor.
    Pairs are named ``"a-b"`` with contact names a, b in either order.
    """

    tensions: dict[str, float] = field(default_factory=dict)
    normal_moments: dict[str, float] = field(default_factory=dict)
    cop: dict[str, tuple[float, float]] = field(default_factory=dict)


@dataclass
class InternalForceModel:
    """W_int rows for one contact set at one state, with a label per row."""

    W: np.ndarray  # (n_int, ns)
    labels: list[str]

    def reference_vector(self, reference: InternalForceReference, normal_forces: dict[str, float]) -> np.ndarray:
        """F_int,ref (Eq 51). A CoP target p moves the tangential-moment reference at the anchor
        to m_x = p_y f_n, m_y = -p_x f_n (Eq 16-17 solved for the moments), with f_n the normal
        force predicted for this tick."""
        ref = np.zeros(len(self.labels))
        for i, label in enumerate(self.labels):
            kind, _, key = label.partition(":")
            if kind.startswith("cop_moment") and key in reference.cop:
                px, py = reference.cop[key]
                fn = normal_forces.get(key, 0.0)
                ref[i] = py * fn if kind.endswith("_x") else -px * fn
            elif kind == "tension":
                a, b = key.split("-")
                value = reference.tensions.get(key, reference.tensions.get(f"{b}-{a}", 0.0))
                ref[i] = value
            elif kind == "normal_moment":
                ref[i] = reference.normal_moments.get(key, 0.0)
        return ref


def _labels(space: ContactSpace) -> list[str]:
    labels = []
    for contact in space.contacts:
        if contact.kind == "flat":
            labels += [f"cop_moment_x:{contact.name}", f"cop_moment_y:{contact.name}", f"normal_moment:{contact.name}"]
    labels += [f"tension:{a.name}-{b.name}" for a, b in combinations(space.contacts, 2)]
    return labels


def internal_force_model(robot: RobotModel, space: ContactSpace) -> InternalForceModel:
    """Rows of W_int for the contact set of ``space`` (virtual linkage anchored at the CoPs)."""
    labels = _labels(space)
    W = np.zeros((len(labels), space.n_constraints))
    anchors = []
    row = 0
    for contact, rows_of in zip(space.contacts, space.row_slices):
        placement = robot.frame_placement(f"contact:{contact.name}")
        anchors.append(placement.translation)
        if contact.kind == "flat":
            # surface frame (Eq 22): columns of R, z along the normal; rows pick m·x, m·y, m·z
            W[row : row + 3, rows_of.start + 3 : rows_of.start + 6] = placement.rotation.T
            row += 3
    for (i, a), (j, b) in combinations(enumerate(space.row_slices), 2):
        direction = anchors[j] - anchors[i]
        direction *= 0.5 / np.linalg.norm(direction)
        W[row, b.start : b.start + 3] = direction
        W[row, a.start : a.start + 3] = -direction
        row += 1
    return InternalForceModel(W=W, labels=labels)


@dataclass
class InternalForceSolution:
    torques: np.ndarray  # L*ᵀ Γ_int (Eq 48)
    wrench_change: np.ndarray  # change of the stacked contact wrenches these torques cause
    predicted: np.ndarray  # F_int after adding the internal torques (Eq 52)
    reference: np.ndarray


@njit(cache=True)
def _internal_force_kernel(W, Jbar_s_joints, Z, task_wrenches, reference):
    """γ of Eq 57 by the left pseudo-inverse of D = W_int (-J̄_s[6:]ᵀ Z), with the torques Z γ,
    the contact wrench change they cause and the resulting internal forces."""
    current = W @ task_wrenches
    wrench_map = -(Jbar_s_joints.T @ Z)  # F_c = -(J̄_sᵀ(UᵀΓ - h) + Λ_s J̇_s v)
    D = W @ wrench_map
    residual = reference - current
    normal, ok = cholesky_inverse(D.T @ D)
    if ok:
        gamma = normal @ (D.T @ residual)
    else:
        gamma = np.linalg.lstsq(D, residual, rcond=1e-10)[0]
    return Z @ gamma, wrench_map @ gamma, current + D @ gamma


def internal_force_torques(
    space: ContactSpace,
    model: InternalForceModel,
    task_wrenches: np.ndarray,
    reference: np.ndarray,
) -> InternalForceSolution:
    """Eq 57: internal torques steering F_int to ``reference`` without moving the robot.

    ``task_wrenches`` are the contact wrenches (Eq 6) that the task and posture torques alone
    would produce, so ``W_int task_wrenches`` is ``F_int,{t,p} - μ_i - p_i`` of Eq 52-56.
    """
    if space.Z.shape[1] == 0 or model.W.shape[0] == 0:
        n = space.Z.shape[0]
        current = model.W @ task_wrenches
        return InternalForceSolution(np.zeros(n), np.zeros_like(task_wrenches), current, reference)
    torques, wrench_change, predicted = _internal_force_kernel(
        model.W, np.ascontiguousarray(space.Jbar_s[6:]), space.Z, task_wrenches, reference
    )
    return InternalForceSolution(torques, wrench_change, predicted, reference)
