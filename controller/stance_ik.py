"""Whole-body inverse kinematics with the stance contacts held: the solver of the reach model.

One step of damped least squares in two priorities, the closed-loop IK pattern of Pinocchio's
examples: the held frames first (the stance contacts), exactly (the support constraint of Eq 5 at the position level,
``J_s Δq = e_s``), the objectives in its null space,

    Δq = J_s⁺ e_s + N_s (J_o N_s)⁺_λ (e_o − J_o J_s⁺ e_s),   N_s = I − J_s⁺ J_s,

with ``(·)⁺_λ`` the damped pseudo-inverse (``λ`` keeps steps bounded near singularities). A joint
that the step would carry past a position limit is frozen (its column removed) and the step
solved again, so every configuration stays within the limits. Objectives are functions of the
model data after the step's kinematics (:func:`update_kinematics`), returning error rows and
their Jacobian, or None while they are inactive (a balance objective that acts only when the
centre of mass leaves the support polygon). Jacobians are Pinocchio's LOCAL_WORLD_ALIGNED rows
``[linear; angular]``, errors in world axes.

(The pin-pink library solves the same problem as a QP with limits as inequalities; measured on
this machine it took 4 ms a step and 3 s to import its QP layer, against about 0.2 ms a step here,
and the reach model takes thousands of steps.)
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from wbosc.controller.support_polygon import pulled_inside

LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED

#: Largest change of any coordinate in one step (rad or m): keeps the linearisation valid.
MAX_STEP = 0.2
#: An objective: (error rows, Jacobian rows) at the current model data, or None when inactive.
Objective = Callable[[pin.Model, pin.Data], "tuple[np.ndarray, np.ndarray] | None"]


#: What a held frame keeps: its whole placement, its position, or its orientation.
HOLD_ROWS = {"pose": slice(0, 6), "position": slice(0, 3), "orientation": slice(3, 6)}


@dataclass(frozen=True)
class HeldFrames:
    """Frames held at fixed world placements: a flat contact its pose, a point contact its
    position, a root held upright its orientation (``holds``: keys of :data:`HOLD_ROWS`)."""

    frames: tuple[int, ...]
    placements: tuple[pin.SE3, ...]
    holds: tuple[str, ...]

    def rows(self, model: pin.Model, data: pin.Data) -> tuple[np.ndarray, np.ndarray]:
        """Errors (held placement minus current, world axes) and Jacobian rows of the held coordinates."""
        errors, rows = [], []
        for frame, target, hold in zip(self.frames, self.placements, self.holds, strict=True):
            now = data.oMf[frame]
            error = np.concatenate([target.translation - now.translation, pin.log3(target.rotation @ now.rotation.T)])
            errors.append(error[HOLD_ROWS[hold]])
            rows.append(pin.getFrameJacobian(model, data, frame, LWA)[HOLD_ROWS[hold]])
        if not rows:
            return np.zeros(0), np.zeros((0, model.nv))
        return np.concatenate(errors), np.vstack(rows)

    def error(self, model: pin.Model, data: pin.Data) -> float:
        """Largest held-coordinate error (m or rad) at the current data."""
        errors, _ = self.rows(model, data)
        return float(np.max(np.abs(errors))) if errors.size else 0.0


def update_kinematics(model: pin.Model, data: pin.Data, q: np.ndarray) -> None:
    """Placements, joint Jacobians, centre of mass and its Jacobian at ``q``: what the contact
    rows and the objectives read."""
    pin.computeJointJacobians(model, data, q)
    pin.updateFramePlacements(model, data)
    pin.jacobianCenterOfMass(model, data, q, False)


def ik_step(model: pin.Model, data: pin.Data, q: np.ndarray, held: HeldFrames, objectives: Sequence[Objective],
            movable: np.ndarray | None = None, damping: float = 1e-3, max_step: float = MAX_STEP) -> np.ndarray:
    """The configuration one damped least-squares step from ``q`` (module docstring), within the
    joint limits; ``movable``: the velocity coordinates the step may change (default all), the step
    scaled down to at most ``max_step`` (rad or m) in any coordinate. ``model`` must have one-DOF
    actuated joints after its free flyer (``nq = nv + 1``, as the controller's model has), so that
    velocity index ``k >= 6`` is configuration index ``k + 1``."""
    update_kinematics(model, data, q)
    contact_error, contact_rows = held.rows(model, data)
    active = [rows for rows in (objective(model, data) for objective in objectives) if rows is not None]
    goal_error = np.concatenate([e for e, _ in active]) if active else np.zeros(0)
    goal_rows = np.vstack([j for _, j in active]) if active else np.zeros((0, model.nv))
    low, high = model.lowerPositionLimit[7:], model.upperPositionLimit[7:]
    free = np.ones(model.nv, dtype=bool) if movable is None else movable.copy()
    for _ in range(model.nv):
        step = _solve(contact_error, contact_rows * free, goal_error, goal_rows * free, damping)
        step *= min(1.0, max_step / max(float(np.max(np.abs(step))), 1e-12))
        q_next = pin.integrate(model, q, step)
        joints = q_next[7:]
        beyond = ((joints < low) & (step[6:] < 0)) | ((joints > high) & (step[6:] > 0))
        beyond &= free[6:]
        if not beyond.any():
            break
        free[6:][beyond] = False
    q_next[7:] = np.clip(q_next[7:], low, high)
    return q_next


def _solve(contact_error: np.ndarray, contact_rows: np.ndarray, goal_error: np.ndarray, goal_rows: np.ndarray,
           damping: float) -> np.ndarray:
    """The two-priority step; pseudo-inverses through the Gram matrices (``J⁺ = Jᵀ (J Jᵀ)⁻¹``, a
    tiny ridge for rows that lost their columns), not SVDs: the rows are few and of full rank."""
    nv = contact_rows.shape[1]
    step, null = np.zeros(nv), None
    if contact_rows.any():
        gram = contact_rows @ contact_rows.T + 1e-10 * np.eye(contact_rows.shape[0])
        step = contact_rows.T @ np.linalg.solve(gram, contact_error)
        null = np.eye(nv) - contact_rows.T @ np.linalg.solve(gram, contact_rows)
    if goal_rows.shape[0]:
        projected = goal_rows if null is None else goal_rows @ null
        residual = goal_error - goal_rows @ step
        gram = projected @ projected.T + damping * np.eye(projected.shape[0])
        step = step + projected.T @ np.linalg.solve(gram, residual)
    return step


# -- objectives ---------------------------------------------------------------------------------
def com_objective(target: np.ndarray, weight: float = 1.0, axes: slice = slice(0, 3)) -> Objective:
    """Move the centre of mass to ``target`` (world; ``axes``: which coordinates)."""

    def rows(model: pin.Model, data: pin.Data) -> tuple[np.ndarray, np.ndarray]:
        return weight * (target[axes] - data.com[0][axes]), weight * data.Jcom[axes]

    return rows


def orientation_objective(frame: int, target: np.ndarray, weight: float = 1.0) -> Objective:
    """Turn a frame to the world rotation ``target``."""

    def rows(model: pin.Model, data: pin.Data) -> tuple[np.ndarray, np.ndarray]:
        error = pin.log3(target @ data.oMf[frame].rotation.T)
        return weight * error, weight * pin.getFrameJacobian(model, data, frame, LWA)[3:]

    return rows


def position_objective(frame: int, target: np.ndarray, weight: float = 1.0) -> Objective:
    """Move a frame's origin to the world point ``target``."""

    def rows(model: pin.Model, data: pin.Data) -> tuple[np.ndarray, np.ndarray]:
        error = target - data.oMf[frame].translation
        return weight * error, weight * pin.getFrameJacobian(model, data, frame, LWA)[:3]

    return rows


def gaze_objective(frame: int, axis: np.ndarray, target: np.ndarray, weight: float = 1.0) -> Objective:
    """Turn a frame so that its ``axis`` (frame coordinates) points at the world point ``target``:
    the error is the rotation vector from the axis to the direction of the target (the frame's
    translation is left to the iterations)."""

    def rows(model: pin.Model, data: pin.Data) -> tuple[np.ndarray, np.ndarray] | None:
        placement = data.oMf[frame]
        sight = target - placement.translation
        if np.linalg.norm(sight) < 1e-6:
            return None
        error = rotation_between(placement.rotation @ axis, sight)
        return weight * error, weight * pin.getFrameJacobian(model, data, frame, LWA)[3:]

    return rows


def balance_objective(edges: np.ndarray, centre: np.ndarray, margin: float, weight: float = 1.0) -> Objective:
    """Keep the centre of mass above the support polygon (``edges`` from
    :func:`wbosc.controller.support_polygon.halfplanes`, ``margin`` inside it): inactive while it
    is there, else a pull back in x, y towards ``centre``."""
    def rows(model: pin.Model, data: pin.Data) -> tuple[np.ndarray, np.ndarray] | None:
        com = data.com[0][:2]
        if np.max(edges[:, :2] @ com + edges[:, 2]) <= -margin:
            return None
        return weight * (pulled_inside(com, edges, centre, margin) - com), weight * data.Jcom[:2]

    return rows


def rotation_between(u: np.ndarray, direction: np.ndarray) -> np.ndarray:
    """Rotation vector (world) of the smallest rotation that turns ``u`` onto ``direction``; its
    norm is the angle between them (rad)."""
    u = u / np.linalg.norm(u)
    d = direction / np.linalg.norm(direction)
    turn = np.cross(u, d)
    sine = float(np.linalg.norm(turn))
    angle = float(np.arctan2(sine, float(u @ d)))
    if sine < 1e-12:  # aligned, or opposite: any perpendicular axis
        if angle < 1.0:
            return np.zeros(3)
        helper = np.array([1.0, 0.0, 0.0]) if abs(u[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
        turn = np.cross(u, helper)
        sine = float(np.linalg.norm(turn))
    return angle * turn / sine
