"""Scene objects the run moves: scripted motions of mocap objects and the operator's teleop steps.

Every driven (mocap) object of a skill's scene has an :class:`ObjectDrive`; :class:`SceneDrives`
holds them, sets their poses and velocities on the plant before each tick, starts the scripted
motions a state names in ``start_motion``, and applies teleop steps (checked first: a target that
exists, is teleoperable and stays in the robot's workspace).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from wbosc.behaviors.format.skill import Skill
from wbosc.behaviors.runtime.goals import GoalTrack, value_track
from wbosc.controller.plant import Plant
from wbosc.controller.robot_model import RobotModel
from wbosc.controller.rotations import rpy_to_quat_wxyz
from wbosc.primitives.goal_limits import check_point
from wbosc.primitives.trajectories import Ramp

#: Seconds over which a teleop step moves an object that contacts rest on (a table): smoothly, so
#: what rests on it can follow. Other objects jump.
TELEOP_STEP_DURATION = 0.3


class ObjectDrive:
    """Where a driven (mocap) scene object is: its scripted motion (started at ``start``, None while
    it waits for a state's ``start_motion``) plus a teleop offset (x, y, z, yaw) that reaches each
    new operator step over ``glide`` seconds, with pose and velocity continuous (0: at once)."""

    def __init__(self, position: np.ndarray, quat: np.ndarray, motion: GoalTrack | None, start: float | None,
                 glide: float) -> None:
        self.position, self.quat = np.asarray(position, dtype=float), np.asarray(quat, dtype=float)
        self.motion, self.start, self.glide = motion, start, glide
        self._offset = Ramp(np.zeros(4), np.zeros(4), 0.0)
        self._offset_since = 0.0

    def continue_from(self, previous: ObjectDrive) -> None:
        """Take over ``previous``'s teleop offset and, if this drive waits for a state to start
        it, its start time (the same object in an edited skill)."""
        if self.start is None:
            self.start = previous.start
        self._offset, self._offset_since = previous._offset, previous._offset_since

    def resting(self, now: float) -> bool:
        """Whether the object stays where it is from ``now`` on, until a teleop step or a state
        starts its motion: no scripted motion running, the last teleop step reached."""
        return (self.motion is None or self.start is None) and now - self._offset_since >= self._offset.duration

    def nudge(self, now: float, delta: np.ndarray) -> None:
        """Add an operator step (dx, dy, dz, dyaw), reached over ``glide`` seconds."""
        p, v, a = self._offset.sample(now - self._offset_since)
        self._offset = Ramp(p, self._offset.end + delta, self.glide, v, a)
        self._offset_since = now

    def sample(self, now: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Position, wxyz quaternion, linear and angular velocity, linear and angular acceleration
        (world) at ``now``."""
        position, velocity, acceleration = self.position, np.zeros(3), np.zeros(3)
        if self.motion is not None:
            p, v, a = self.motion.sample(0.0 if self.start is None else max(now - self.start, 0.0))
            position = p
            if self.start is not None:
                velocity, acceleration = v, a
        offset, rate, rate_change = self._offset.sample(now - self._offset_since)
        quat = self.quat
        if offset[3] != 0.0:
            half = 0.5 * offset[3]
            yaw = pin.Quaternion(np.cos(half), 0.0, 0.0, np.sin(half)) * pin.Quaternion(*self.quat)
            quat = np.array([yaw.w, yaw.x, yaw.y, yaw.z])
        return (position + offset[:3], quat, velocity + rate[:3], np.array([0.0, 0.0, rate[3]]),
                acceleration + rate_change[:3], np.array([0.0, 0.0, rate_change[3]]))

    def destination(self, now: float, delta: np.ndarray) -> np.ndarray:
        """Where the object ends up once its teleop steps and one more step ``delta`` (x, y, z) are
        reached (its scripted motion as at ``now``)."""
        offset = self._offset.sample(now - self._offset_since)[0]
        return self.sample(now)[0] + self._offset.end[:3] - offset[:3] + delta


class SceneDrives:
    """The drives of a skill's mocap objects and its teleoperable targets."""

    def __init__(self, skill: Skill, previous: SceneDrives | None = None) -> None:
        """How each driven object moves: its scripted motion (from its scene position; waiting for a
        state's ``start_motion`` if one names it) and teleop. ``previous`` (a reload) hands over the
        start times and teleop offsets of the objects that stay; it is left as it is."""
        self.teleop = frozenset(entry.name for entry in skill.scene if entry.teleop)
        started_by_states = {name for state in skill.states.values() for name in state.start_motion}
        supports = {decl.on for state in skill.states.values() for decl in state.supports.values()}
        self._drives: dict[str, ObjectDrive] = {}
        for spec in skill.scene:
            if spec.object.mobility != "mocap" or (spec.motion is None and not spec.teleop):
                continue
            position = np.asarray(spec.object.position, dtype=float)
            motion = value_track(spec.motion, position) if spec.motion is not None else None
            drive = ObjectDrive(position, rpy_to_quat_wxyz(spec.object.rpy), motion,
                                None if spec.name in started_by_states else 0.0,
                                TELEOP_STEP_DURATION if spec.name in supports else 0.0)
            if previous is not None and spec.name in previous._drives:
                drive.continue_from(previous._drives[spec.name])
            self._drives[spec.name] = drive
        self._placed: set[str] = set()  # resting objects whose pose the plant has already (a step or start: again)

    def targets(self) -> list[str]:
        """The teleoperable objects, sorted."""
        return sorted(self.teleop)

    def apply(self, plant: Plant, now: float) -> None:
        """Scripted and teleoperated objects to where they are at ``now``, with their velocity. A
        resting object is placed once (the plant keeps a mocap pose until it is set again)."""
        for name, drive in self._drives.items():
            if drive.resting(now):
                if name in self._placed:
                    continue
                self._placed.add(name)
            else:
                self._placed.discard(name)
            plant.set_mocap_pose(name, *drive.sample(now))

    def start(self, names: tuple[str, ...], now: float) -> None:
        """Start the scripted motions of ``names`` (a state's ``start_motion``) at ``now``."""
        for name in names:
            self._drives[name].start = now
            self._placed.discard(name)

    def move(self, target: str, delta_xyz: object, delta_yaw: float, now: float, robot: RobotModel) -> None:
        """A teleop step of ``target`` by (x, y, z) and yaw; checked before anything moves."""
        if target not in self.teleop:
            raise ValueError(f"'{target}' is not teleoperable; teleoperable: {', '.join(self.targets()) or 'none'}")
        delta = np.asarray(delta_xyz, dtype=float).reshape(3)
        if not (np.all(np.isfinite(delta)) and np.isfinite(delta_yaw)):
            raise ValueError("teleop step must be finite")
        drive = self._drives.get(target)
        if drive is None:
            raise ValueError(f"'{target}' is not a mocap object: it cannot be moved")
        check_point(target, drive.destination(now, delta), robot)  # it stays in the robot's workspace
        drive.nudge(now, np.append(delta, float(delta_yaw)))
        self._placed.discard(target)  # placed again at the next tick, even if the step is at once
