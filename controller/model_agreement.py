"""Do the plant (MuJoCo) and the controller's model (Pinocchio) describe the same robot?

Both are built from one robot description; a URDF or MJCF feature one side reads and the other
does not (a joint damping, an inertia repaired on one side only, a different armature) makes the
model-based torques wrong without any error. :func:`dynamics_disagreement` measures it at random
states: the largest difference of the mass matrix, the bias forces (Coriolis, centrifugal,
gravity: Eq 3's b + g) and the centre of mass, in Pinocchio's coordinates.

MuJoCo's free joint has its linear velocity in world axes, Pinocchio's in base axes: with
``qvel = T v``, ``T = blockdiag(R, I)``, the mass matrix compares as ``Tᵀ M_mj T`` and the bias
forces as ``Tᵀ (qfrc_bias + M_mj Ṫ v)`` with ``Ṫ v = [R (ω × v_lin); 0]`` (MuJoCo's bias is the
force at zero ``qacc``, not at Pinocchio's zero ``a``).
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np
import pinocchio as pin

from wbosc.controller.mujoco_plant import MujocoPlant
from wbosc.controller.robot_model import RobotModel


@dataclass(frozen=True)
class Disagreement:
    """Largest absolute differences between plant and model over the sampled states."""

    mass_matrix: float
    bias: float
    com: float

    def largest(self) -> float:
        return max(self.mass_matrix, self.bias, self.com)


def dynamics_disagreement(plant: MujocoPlant, model: RobotModel, states: int = 3, seed: int = 0) -> Disagreement:
    """Plant against model at ``states`` random states (base 2 m above the floor, joints inside
    their limits, random velocities); the plant is left at its home configuration."""
    rng = np.random.default_rng(seed)
    dofs = plant.dof_index
    full = np.zeros((plant.model.nv, plant.model.nv))
    worst = np.zeros(3)
    low, high = model.lower_limits, model.upper_limits
    for _ in range(states):
        q = pin.neutral(model.model)
        q[2] = 2.0
        quat = rng.normal(size=4)
        q[3:7] = quat / np.linalg.norm(quat)
        q[7:] = low + (high - low) * rng.uniform(0.2, 0.8, size=model.n_actuated)
        v = rng.normal(size=model.nv)
        plant.set_state(q, v)
        mujoco.mj_fullM(plant.model, plant.data, full)
        mass_mj = full[np.ix_(dofs, dofs)]
        rotation = pin.Quaternion(q[6], q[3], q[4], q[5]).toRotationMatrix()
        T = np.eye(model.nv)
        T[:3, :3] = rotation
        t_dot_v = np.zeros(model.nv)
        t_dot_v[:3] = rotation @ np.cross(v[3:6], v[:3])
        model.update(q, v)
        bias_mj = T.T @ (plant.data.qfrc_bias[dofs] + mass_mj @ t_dot_v)
        com_mj = plant.data.subtree_com[plant.link_body(plant.robot.root_body)[0]]
        worst = np.maximum(worst, [np.abs(T.T @ mass_mj @ T - model.mass_matrix).max(),
                                   np.abs(bias_mj - model.bias).max(), np.abs(com_mj - model.com()).max()])
    plant.reset()
    return Disagreement(*map(float, worst))
