"""Names a skill may refer to on a robot: frames, URDF links, joints, contacts.

Built once per robot from the real description and Pinocchio model (cached), so validation checks
names against exactly what the controller will use.
"""

from __future__ import annotations

import fnmatch
from dataclasses import dataclass
from functools import lru_cache

import pinocchio as pin

from wbosc.controller.problems import RankedNames
from wbosc.controller.robot_description import RobotDescription, load_robot
from wbosc.controller.robot_model import RobotModel


@dataclass(frozen=True)
class RobotNames:
    description: RobotDescription
    model: RobotModel
    frames: tuple[str, ...]  # description frames, then contact:<name>
    links: frozenset[str]  # every Pinocchio frame name (URDF links, joints, ...)
    joints: tuple[str, ...]
    contacts: dict[str, str]  # name -> kind ("flat" | "point")

    @property
    def loaded(self) -> LoadedRobot:
        return LoadedRobot(self.description, self.model.model)

    def has_frame(self, name: str) -> bool:
        return name in self.frames or name in self.links

    def frame_candidates(self) -> RankedNames:
        """Names suggested for a typo: a close named frame first, else a close URDF link."""
        return RankedNames(self.frames, sorted(n for n in self.links if n not in self.frames))

    def expand_joints(self, pattern: str) -> list[str]:
        """Joint names matching ``pattern`` (shell-style ``*``/``?`` wildcards, or an exact name)."""
        if any(c in pattern for c in "*?["):
            return [j for j in self.joints if fnmatch.fnmatchcase(j, pattern)]
        return [pattern] if pattern in self.joints else []


@dataclass(frozen=True)
class LoadedRobot:
    """A skill's robot as its loader loaded it: the description and its Pinocchio model (constant).
    A run builds its one :class:`RobotModel` from them (model data of its own) instead of loading
    the robot again; a skill sent between processes carries them along (both pickle)."""

    description: RobotDescription
    model: pin.Model

    def robot_model(self) -> RobotModel:
        """A new model of the robot's state (its own Pinocchio data) on the loaded Pinocchio model."""
        return RobotModel(self.description, self.model)


@lru_cache(maxsize=8)
def robot_names(name: str) -> RobotNames:
    """Names of robot ``name`` (shipped name or path); raises RobotDescriptionError."""
    description = load_robot(name)
    model = RobotModel(description)
    links = frozenset(frame.name for frame in model.model.frames)
    frames = tuple(description.frames) + tuple(f"contact:{c}" for c in description.contacts)
    return RobotNames(
        description=description,
        model=model,
        frames=frames,
        links=links,
        joints=tuple(model.joint_names),
        contacts={c: s.kind for c, s in description.contacts.items()},
    )
