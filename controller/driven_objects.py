"""Driven (``mocap``) scene objects in MuJoCo: their commanded motion, and the step that follows it.

A driven object is a free body, gravity-compensated and very heavy (:mod:`wbosc.controller.scene`).
Before every step the plant puts it on its commanded pose and velocity, and pushes it with the
wrench that gives it its commanded acceleration (:func:`driving_wrench`), so that it moves on its
path within the step too. Without that wrench the step moved it at a constant velocity that jumped
at the next step: each jump an impulse on what rests on it (a hand pressed with 7 N on a table
0.64 m/s² into its downstroke chattered between 3.6 and 8.9 N, while the controller predicted
7 N and the same hand matched it to 0.1 N below 0.6 m/s²).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import mujoco
import numpy as np

from wbosc.controller.rotations import cross


@dataclass
class DrivenObject:
    """One driven object: its free joint's ``qpos`` / ``qvel`` addresses, its body's id, mass,
    centre of mass (in its frame) and principal axes (columns, in its frame) and moments, read
    once; and its commanded ``pose`` [x y z, w x y z], ``twist`` and ``accelerations``
    [linear of the body origin; angular] (world axes)."""

    qpos: int
    qvel: int
    body: int
    mass: float
    com_offset: np.ndarray
    principal_axes: np.ndarray
    principal_moments: np.ndarray
    pose: np.ndarray = field(default_factory=lambda: np.zeros(7))
    twist: np.ndarray = field(default_factory=lambda: np.zeros(6))
    accelerations: np.ndarray = field(default_factory=lambda: np.zeros(6))

    @classmethod
    def of(cls, model: mujoco.MjModel, joint: str) -> DrivenObject:
        """The object whose free joint is named ``joint``, at rest where ``model`` places it."""
        joint_id = model.joint(joint).id
        body = int(model.jnt_bodyid[joint_id])
        axes = np.empty(9)
        mujoco.mju_quat2Mat(axes, model.body_iquat[body])
        return cls(int(model.jnt_qposadr[joint_id]), int(model.jnt_dofadr[joint_id]), body,
                   float(model.body_mass[body]), model.body_ipos[body].copy(), axes.reshape(3, 3),
                   model.body_inertia[body].copy())

    def hold(self, qpos: np.ndarray) -> None:
        """Command it to stay where the configuration ``qpos`` has it (a reset)."""
        self.pose[:] = qpos[self.qpos : self.qpos + 7]
        self.twist[:] = 0.0
        self.accelerations[:] = 0.0

    def command(self, position: np.ndarray, quat_wxyz: np.ndarray | None, velocity: np.ndarray | None,
                angular_velocity: np.ndarray | None, acceleration: np.ndarray | None,
                angular_acceleration: np.ndarray | None) -> None:
        """The pose, velocity and acceleration of the next step (world axes; None: kept for the
        orientation, zero for the others)."""
        self.pose[:3] = np.asarray(position, dtype=float).reshape(3)
        if quat_wxyz is not None:
            quat = np.asarray(quat_wxyz, dtype=float).reshape(4)
            self.pose[3:] = quat / np.linalg.norm(quat)
        for target, value in ((self.twist[:3], velocity), (self.twist[3:], angular_velocity),
                              (self.accelerations[:3], acceleration), (self.accelerations[3:], angular_acceleration)):
            target[:] = 0.0 if value is None else np.asarray(value, dtype=float).reshape(3)

    def apply(self, data: mujoco.MjData) -> None:
        """Before a step: the commanded pose and velocity into ``data`` (free joint: linear velocity
        in world axes, angular in the body's) and the driving wrench into its ``xfrc_applied``."""
        data.qpos[self.qpos : self.qpos + 7] = self.pose
        data.qvel[self.qvel : self.qvel + 3] = self.twist[:3]
        wrench = data.xfrc_applied[self.body]
        if self.twist[3:].any() or self.accelerations[3:].any():
            flat = np.empty(9)
            mujoco.mju_quat2Mat(flat, self.pose[3:])
            rotation = flat.reshape(3, 3)
            data.qvel[self.qvel + 3 : self.qvel + 6] = rotation.T @ self.twist[3:]
            wrench[:] = driving_wrench(self, rotation)
        else:  # translating only (a table's stroke) or at rest: no spin, m a
            data.qvel[self.qvel + 3 : self.qvel + 6] = 0.0
            wrench[:3] = self.mass * self.accelerations[:3]
            wrench[3:] = 0.0


def driving_wrench(driven: DrivenObject, rotation: np.ndarray) -> np.ndarray:
    """The wrench at the body's centre of mass (world axes, MuJoCo's ``xfrc_applied``: force, then
    torque) that gives the gravity-compensated body, at orientation ``rotation`` and its commanded
    velocity, its commanded accelerations: ``m a_com`` with ``a_com = a + α × r + ω × (ω × r)`` for
    the centre of mass at ``r`` from the origin, and Euler's ``I α + ω × I ω``."""
    omega, alpha = driven.twist[3:], driven.accelerations[3:]
    r = rotation @ driven.com_offset
    axes = rotation @ driven.principal_axes
    inertia = (axes * driven.principal_moments) @ axes.T
    com_acceleration = driven.accelerations[:3] + cross(alpha, r) + cross(omega, cross(omega, r))
    torque = inertia @ alpha + cross(omega, inertia @ omega)
    return np.concatenate([driven.mass * com_acceleration, torque])
