"""Disturbances between a controller and its plant: pushes on the robot and noise on its sensors.

:class:`DisturbedPlant` is a :class:`~wbosc.controller.plant.Plant` wrapped around another: the
controller above it sees the same interface, but

* each :class:`Push` applies a force on a robot link for a while (an unmodelled disturbance: the
  controller is not told; on the plant through
  :meth:`~wbosc.controller.plant.ExternalForces.apply_external_force`);
* :class:`SensorNoise` adds white Gaussian noise, drawn from a seeded generator (same seed, same
  noise), to the state the controller reads (:meth:`state`: joint angles and velocities, base
  position, orientation and velocity) and to the sensed contact wrenches (:meth:`contact_wrenches`).

What the plant itself measures stays true: :meth:`fallen`, :meth:`link_pose` and the scene's poses
are the simulation's own, so a figure that claims a physical outcome (a fall avoided, a force
held) is still measured on the plant. Used by robustness sweeps (``wbosc sweep``).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from wbosc.controller.plant import BodyMesh, ExternalForces, Plant
from wbosc.controller.robot_description import RobotDescription

#: Push directions by name, world axes (the robot faces +x at home: forward is +x, left is +y).
DIRECTIONS: dict[str, tuple[float, float, float]] = {
    "forward": (1.0, 0.0, 0.0), "backward": (-1.0, 0.0, 0.0), "left": (0.0, 1.0, 0.0),
    "right": (0.0, -1.0, 0.0), "up": (0.0, 0.0, 1.0), "down": (0.0, 0.0, -1.0),
}


@dataclass(frozen=True)
class Push:
    """A force of ``magnitude`` N along ``direction`` (world axes, normalised here) on robot link
    ``body``, at its frame's origin, from plant time ``start`` for ``duration`` seconds."""

    body: str
    magnitude: float
    direction: tuple[float, float, float]
    start: float
    duration: float

    def force(self, time: float) -> np.ndarray | None:
        """The force at plant ``time`` (None outside the push)."""
        if not self.start <= time < self.start + self.duration:
            return None
        direction = np.asarray(self.direction, dtype=float)
        return self.magnitude * direction / np.linalg.norm(direction)


@dataclass(frozen=True)
class SensorNoise:
    """Standard deviations of white noise on what the controller senses, each tick.

    ``joint_position`` (rad) and ``joint_velocity`` (rad/s) on every actuated joint;
    ``base_position`` (m), ``base_orientation`` (rad, a rotation about a random axis) and
    ``base_velocity`` (m/s and rad/s) on the floating base; ``force`` (N) and ``moment`` (N m)
    on each component of every sensed contact wrench."""

    joint_position: float = 0.0
    joint_velocity: float = 0.0
    base_position: float = 0.0
    base_orientation: float = 0.0
    base_velocity: float = 0.0
    force: float = 0.0
    moment: float = 0.0

    @property
    def on_state(self) -> bool:
        return any((self.joint_position, self.joint_velocity, self.base_position, self.base_orientation,
                    self.base_velocity))

    @property
    def on_wrenches(self) -> bool:
        return bool(self.force or self.moment)


class DisturbedPlant:
    """``plant`` with ``pushes`` applied and ``noise`` on its sensors (a
    :class:`~wbosc.controller.plant.Plant`); ``seed`` seeds the noise, drawn again from the
    start at each :meth:`reset`."""

    def __init__(self, plant: Plant, pushes: Sequence[Push] = (), noise: SensorNoise = SensorNoise(),
                 seed: int = 0) -> None:
        if pushes and not isinstance(plant, ExternalForces):
            raise TypeError(f"{type(plant).__name__} cannot apply external forces: pushes need a plant with "
                            "apply_external_force (the simulated plant has it)")
        self.plant = plant
        self._pusher: ExternalForces | None = plant if pushes else None  # type: ignore[assignment]  # pushes: the plant applies external forces (checked above)
        self.robot: RobotDescription = plant.robot
        self.joint_names: list[str] = plant.joint_names
        self.pushes = tuple(pushes)
        self.noise = noise
        self.seed = seed
        self._rng = np.random.default_rng(seed)
        self._pushing: set[str] = set()  # links with a force applied now

    # -- what the disturbances change -------------------------------------------------------------
    def reset(self, q: np.ndarray | None = None) -> None:
        self.plant.reset(q)
        self._rng = np.random.default_rng(self.seed)
        self._pushing.clear()

    def step(self, tau: np.ndarray) -> None:
        """Apply the pushes active at the plant's time, then step it."""
        if self._pusher is not None:
            self._apply_pushes(self._pusher, self.plant.time)
        self.plant.step(tau)

    def _apply_pushes(self, pusher: ExternalForces, time: float) -> None:
        forces: dict[str, np.ndarray] = {}
        for push in self.pushes:
            force = push.force(time)
            if force is not None:
                forces[push.body] = forces.get(push.body, np.zeros(3)) + force
        for body in self._pushing - set(forces):  # a push that ended
            pusher.apply_external_force(body, np.zeros(3))
        for body, force in forces.items():  # at the link's origin where it is now
            pusher.apply_external_force(body, force)
        self._pushing = set(forces)

    def state(self) -> tuple[np.ndarray, np.ndarray]:
        """The plant's state as the controller senses it: with noise (Pinocchio's conventions)."""
        q, v = self.plant.state()
        noise = self.noise
        if not noise.on_state:
            return q, v
        normal = self._rng.normal
        q[:3] += normal(0.0, noise.base_position, 3) if noise.base_position else 0.0
        if noise.base_orientation:
            quaternion = pin.Quaternion(q[6], q[3], q[4], q[5])  # Pinocchio's q stores x, y, z, w
            tilted = quaternion * pin.Quaternion(pin.exp3(normal(0.0, noise.base_orientation, 3)))
            q[3:7] = tilted.normalized().coeffs()
        q[7:] += normal(0.0, noise.joint_position, q.size - 7) if noise.joint_position else 0.0
        v[:6] += normal(0.0, noise.base_velocity, 6) if noise.base_velocity else 0.0
        v[6:] += normal(0.0, noise.joint_velocity, v.size - 6) if noise.joint_velocity else 0.0
        return q, v

    def contact_wrenches(self, links: Sequence[str], points: Sequence[np.ndarray]) -> np.ndarray:
        """The sensed contact wrenches, with noise on each force and moment component."""
        wrenches = self.plant.contact_wrenches(links, points)
        if self.noise.on_wrenches and wrenches.size:
            wrenches = wrenches.copy()
            shape = (len(wrenches), 3)
            wrenches[:, :3] += self._rng.normal(0.0, self.noise.force, shape) if self.noise.force else 0.0
            wrenches[:, 3:] += self._rng.normal(0.0, self.noise.moment, shape) if self.noise.moment else 0.0
        return wrenches

    # -- the rest of the interface, as the plant has it -------------------------------------------
    @property
    def timestep(self) -> float:
        return self.plant.timestep

    @property
    def time(self) -> float:
        return self.plant.time

    def home_configuration(self) -> np.ndarray:
        return self.plant.home_configuration()

    def fallen(self) -> bool:
        return self.plant.fallen()

    def link_pose(self, link: str) -> tuple[np.ndarray, np.ndarray]:
        return self.plant.link_pose(link)

    def object_names(self) -> list[str]:
        return self.plant.object_names()

    def object_pose(self, name: str) -> tuple[np.ndarray, np.ndarray]:
        return self.plant.object_pose(name)

    def object_radius(self, name: str) -> float:
        return self.plant.object_radius(name)

    def set_mocap_pose(self, name: str, position: np.ndarray, quat_wxyz: np.ndarray | None = None,
                       velocity: np.ndarray | None = None, angular_velocity: np.ndarray | None = None,
                       acceleration: np.ndarray | None = None,
                       angular_acceleration: np.ndarray | None = None) -> None:
        self.plant.set_mocap_pose(name, position, quat_wxyz, velocity, angular_velocity, acceleration,
                                  angular_acceleration)

    def visual_meshes(self, cell: float) -> list[BodyMesh]:
        return self.plant.visual_meshes(cell)

    def physics_state(self) -> np.ndarray:
        return self.plant.physics_state()

    def drawn_body_ids(self) -> np.ndarray:
        return self.plant.drawn_body_ids()

    def body_poses(self, body_ids: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return self.plant.body_poses(body_ids)
