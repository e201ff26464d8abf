"""The plant interface: what the layers above the controller may know about the robot's world.

A :class:`Plant` is the robot being controlled plus the objects around it, seen through its
sensors and driven through its actuators: state in, torques out, time, the poses of scene
objects, sensed contact wrenches, whether the robot has fallen, and the shapes a viewer draws.
The behaviors (runner, goals, live service, bench) use nothing else, so a simulated plant
(:class:`~wbosc.controller.mujoco_plant.MujocoPlant`, built by :func:`simulated_plant`) and a
real robot's driver are interchangeable.

Conventions: state in Pinocchio's order and conventions (``q`` (nq,), ``v`` (nv,), free-flyer
base first, then the actuated joints in the controller model's order, :attr:`Plant.joint_names`);
torques per actuated joint in the same order; world quantities in world axes, quaternions
``(w, x, y, z)``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Protocol, runtime_checkable

import numpy as np

from wbosc.controller.robot_description import RobotDescription

if TYPE_CHECKING:
    from wbosc.controller.scene import SceneObject


@dataclass(frozen=True)
class PhysicsOptions:
    """Contact solver settings a scene may need beyond the defaults.

    A sustained grasp creeps under MuJoCo's soft friction: a larger ``impratio`` (elliptic cones)
    and a few ``noslip_iterations`` hold it; both cost time, so they are off unless asked for.
    """

    impratio: float = 1.0
    noslip_iterations: int = 0

    def __post_init__(self) -> None:
        if not (self.impratio >= 1.0 and np.isfinite(self.impratio)):
            raise ValueError(f"impratio must be a finite number >= 1, got {self.impratio!r}")
        if not (isinstance(self.noslip_iterations, int) and 0 <= self.noslip_iterations <= 50):
            raise ValueError(f"noslip_iterations must be an integer in [0, 50], got {self.noslip_iterations!r}")


@dataclass
class BodyMesh:
    """Merged visual mesh of one plant body, vertices in the body frame (what a viewer draws)."""

    name: str
    body_id: int
    vertices: np.ndarray  # (n, 3) float32
    faces: np.ndarray  # (m, 3) uint32
    rgba: tuple[float, float, float, float]


class Plant(Protocol):
    """The robot and its world, as the controller's users see it."""

    #: The robot description the plant was built from.
    robot: RobotDescription
    #: Actuated joints, in the order of ``q[7:]``, ``v[6:]`` and the torques.
    joint_names: list[str]

    @property
    def timestep(self) -> float:
        """Duration of one :meth:`step` (s)."""

    @property
    def time(self) -> float:
        """Plant time (s), 0 after :meth:`reset`."""

    def home_configuration(self) -> np.ndarray:
        """``q`` of the description's home posture with the soles on the floor."""

    def reset(self, q: np.ndarray | None = None) -> None:
        """Back to time 0, scene objects at their start, the robot at rest at ``q`` (default home)."""

    def state(self) -> tuple[np.ndarray, np.ndarray]:
        """The robot's current ``(q, v)`` (fresh arrays)."""

    def step(self, tau: np.ndarray) -> None:
        """Apply joint torques ``tau`` for one time step; raises ValueError for a bad vector."""

    def contact_wrenches(self, links: Sequence[str], points: Sequence[np.ndarray]) -> np.ndarray:
        """(k, 6) sensed wrenches ``[force; moment]`` of the environment on each link, world
        axes, moments about the given world points."""

    def fallen(self) -> bool:
        """True when the robot has fallen (base too low, or a body other than a foot on the floor)."""

    def link_pose(self, link: str) -> tuple[np.ndarray, np.ndarray]:
        """World position (3,) and rotation (3, 3) of a robot link's frame as measured (the
        simulation's own pose; on a robot, motion capture), independent of the controller's model."""

    def object_names(self) -> list[str]:
        """Names of the scene objects, in declaration order."""

    def object_pose(self, name: str) -> tuple[np.ndarray, np.ndarray]:
        """World position and wxyz quaternion of a scene object; KeyError for an unknown name."""

    def object_radius(self, name: str) -> float:
        """Radius of the sphere enclosing a scene object."""

    def set_mocap_pose(self, name: str, position: np.ndarray, quat_wxyz: np.ndarray | None = None,
                       velocity: np.ndarray | None = None, angular_velocity: np.ndarray | None = None,
                       acceleration: np.ndarray | None = None,
                       angular_acceleration: np.ndarray | None = None) -> None:
        """Move a scripted (mocap) scene object; takes effect at the next step, moving with the given
        velocity and angular velocity and accelerating with the given accelerations through that
        step (world axes; default at rest), which is what contacts with it feel."""

    def visual_meshes(self, cell: float) -> list[BodyMesh]:
        """One merged mesh per drawn body (robot visuals and scene objects), simplified on a
        ``cell`` metre grid (0: full detail)."""

    def physics_state(self) -> np.ndarray:
        """The simulation's complete state as a vector (a simulated plant; what continuing it bit for
        bit needs): recordings store it as checkpoints and a fork compares against them."""

    def drawn_body_ids(self) -> np.ndarray:
        """The ``body_id`` of each mesh :meth:`visual_meshes` gives, in its order, without building
        the meshes."""

    def body_poses(self, body_ids: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """World positions (k, 3) and wxyz quaternions (k, 4) of the bodies of :meth:`visual_meshes`."""


@runtime_checkable
class ExternalForces(Protocol):
    """A plant that can push the robot: a force on a link, unknown to the controller (the simulated
    plant; on a real robot, a push rig). Robustness sweeps use it
    (:class:`~wbosc.controller.disturbances.DisturbedPlant`)."""

    def apply_external_force(self, link: str, force: np.ndarray, point: np.ndarray | None = None) -> None:
        """Apply the world ``force`` (N) on robot link ``link`` at the world ``point`` (default the
        link frame's origin) from the next step on, until set again (zero: none); ``reset`` clears it."""


def simulated_plant(robot: RobotDescription, scene: Sequence[SceneObject] = (), timestep: float = 0.001,
                    physics: PhysicsOptions = PhysicsOptions(), joint_order: Sequence[str] | None = None) -> Plant:
    """The simulated plant (MuJoCo) for ``robot`` and ``scene``: the factory the behaviors use.

    ``joint_order``: the order of the joint coordinates, default the controller model's. Imported
    here, not at module level, so that this interface module does not need MuJoCo.
    """
    from wbosc.controller.mujoco_plant import MujocoPlant  # noqa: PLC0415 (see the docstring)

    return MujocoPlant(robot, scene, timestep, physics, joint_order)
