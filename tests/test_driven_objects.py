"""Driven (``mocap``) scene objects in MuJoCo: through each step they move on their commanded path
(pose, velocity and acceleration), and what rests on them feels that motion.

Before the plant pushed them with :func:`~wbosc.controller.driven_objects.driving_wrench`, a driven
object moved at a constant velocity through each step and jumped to the next step's velocity: an
impulse every millisecond on what rests on it. A hand on a table accelerating downwards faster
than about 0.6 m/s² chattered (3.6-8.9 N sensed against 7 N predicted on ``lean_on_table``).
"""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from wbosc.controller.mujoco_plant import MujocoPlant
from wbosc.controller.robot_description import load_robot
from wbosc.controller.rotations import quat_wxyz_to_matrix
from wbosc.controller.scene import SceneObject

ZERO_TORQUES = np.zeros(29)


@pytest.fixture(scope="module")
def robot():
    return load_robot("g1")


def _free_velocity(plant: MujocoPlant, name: str, rotation: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The linear (world) velocity of a free-jointed scene object and its angular velocity (body
    axes, MuJoCo's) turned into world axes by ``rotation``."""
    dof = plant.model.jnt_dofadr[plant.model.joint(name).id]
    qvel = plant.data.qvel[dof : dof + 6]
    return qvel[:3].copy(), rotation @ qvel[3:]


def test_a_driven_object_accelerates_through_the_step_as_commanded(robot) -> None:
    """v' = v + a dt, p' = p + v' dt (and ω' = ω + α dt, in the body axes of the step's start:
    MuJoCo integrates a free joint's angular velocity in body axes), on a tilted object spinning
    about a non-principal axis (the gyroscopic term counts). The linear part is exact; the angular
    one to the plant's ``implicitfast`` integrator, which takes velocity-dependent forces (the
    gyroscopic torque the wrench cancels) implicitly: O(dt² |ω|³)."""
    platform = SceneObject("platform", "box", (0.3, 0.2, 0.05), (1.5, 0.0, 0.5), mobility="mocap")
    plant = MujocoPlant(robot, [platform])
    dt = plant.timestep
    position, velocity, acceleration = np.array([1.5, 0.1, 0.6]), np.array([0.2, -0.1, 0.3]), np.array([1.0, 2.0, -3.0])
    omega, alpha = np.array([0.3, -0.2, 0.5]), np.array([0.1, -0.2, 4.0])
    quat = np.array([math.cos(0.2), math.sin(0.2) * 0.6, 0.0, math.sin(0.2) * 0.8])
    plant.set_mocap_pose("platform", position, quat, velocity, omega, acceleration, alpha)
    plant.step(ZERO_TORQUES)
    linear, angular = _free_velocity(plant, "platform", quat_wxyz_to_matrix(*quat))
    np.testing.assert_allclose(linear, velocity + acceleration * dt, atol=1e-9)
    np.testing.assert_allclose(angular, omega + alpha * dt, atol=2e-6)  # measured 1.0e-6
    assert np.linalg.norm(angular - omega) > 1e-3  # it did accelerate: 4.0e-3 rad/s in a step
    address = plant.model.jnt_qposadr[plant.model.joint("platform").id]
    integrated = position + (velocity + acceleration * dt) * dt
    np.testing.assert_allclose(plant.data.qpos[address : address + 3], integrated, atol=1e-12)
    # what the object is asked after the step is where it is next: its commanded pose, not the integrated one
    np.testing.assert_allclose(plant.object_pose("platform")[0], position)


def _box_on_platform(robot, accelerations: bool) -> tuple[np.ndarray, np.ndarray]:
    """A 2 kg box resting on a platform that moves ±3 cm at 1 Hz vertically (1.18 m/s² peak); per
    step after it settled, MuJoCo's normal force on the box and m (g + a) at that step."""
    platform = SceneObject("platform", "box", (0.4, 0.4, 0.05), (1.5, 0.0, 0.5), mobility="mocap")
    box = SceneObject("box", "box", (0.1, 0.1, 0.1), (1.5, 0.0, 0.576), mobility="free", mass=2.0)
    plant = MujocoPlant(robot, [platform, box])
    amplitude, omega = 0.03, 2.0 * math.pi * 1.0
    box_geom = mujoco.mj_name2id(plant.model, mujoco.mjtObj.mjOBJ_GEOM, "box")
    gravity = -plant.model.opt.gravity[2]
    sensed, expected = [], []
    wrench = np.zeros(6)
    while plant.time < 3.0:
        t = plant.time
        z, v, a = amplitude * math.sin(omega * t), amplitude * omega * math.cos(omega * t), \
            -amplitude * omega**2 * math.sin(omega * t)
        plant.set_mocap_pose("platform", np.array([1.5, 0.0, 0.5 + z]), None, np.array([0.0, 0.0, v]), None,
                             np.array([0.0, 0.0, a]) if accelerations else None)
        plant.step(ZERO_TORQUES)
        if t < 1.0:
            continue
        normal = 0.0
        for i in range(plant.data.ncon):
            contact = plant.data.contact[i]
            if box_geom in (contact.geom1, contact.geom2):
                mujoco.mj_contactForce(plant.model, plant.data, i, wrench)
                normal += wrench[0]  # along the contact normal, in the contact frame
        sensed.append(normal)
        expected.append(2.0 * (gravity + a))  # the box rides the platform: m (g + a)
    return np.array(sensed), np.array(expected)


def test_a_box_on_a_driven_platform_feels_its_acceleration(robot) -> None:
    """The box's contact force is m (g + a) within 1 % of its weight at every step; with the
    platform moving at constant velocity through each step (its acceleration not commanded) the
    same box is kicked every step: an ablation that shows what the test catches."""
    sensed, expected = _box_on_platform(robot, accelerations=True)
    weight = 2.0 * 9.81
    error = np.max(np.abs(sensed - expected))
    print(f"box on a driven platform: contact force within {error:.3f} N of m (g + a)")
    assert error < 0.01 * weight
    kicked, expected = _box_on_platform(robot, accelerations=False)
    assert np.max(np.abs(kicked - expected)) > 0.2 * weight
