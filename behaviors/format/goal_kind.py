"""What a goal kind is, and what a goal becomes when a state is entered.

A goal (of a task, of an internal tension, of a scene object's scripted motion) is written in one
of the goal kinds: the constant (the value itself), a reference (``{object: ...}``,
``{frame: ...}``) or a trajectory (``{ramp: ...}``, ``{sinusoid: ...}``, from end points that are
constants or references). Each kind is a frozen dataclass defined in one module of
``behaviors/format/goal_kinds`` (found by :mod:`wbosc.behaviors.format.registry`); the class says
how it is written (``KEY``, :meth:`GoalKind.schema`), read from YAML (``parse``) and what it
becomes when a state is entered (:meth:`GoalKind.track`): a :class:`GoalTrack`, a function of time
in state giving (value, velocity, acceleration) goal vectors. The loader, the JSON Schema and the
runner reach goal kinds through this interface only.

Goal vectors are the task's own parameterisation of its goal (:mod:`wbosc.primitives.task`); a
:class:`GoalSource` turns constants and placements into them, so nothing here knows task types.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, ClassVar

import numpy as np

from wbosc.controller.problems import Span
from wbosc.controller.yaml_source import YNode
from wbosc.primitives.trajectories import Ramp, Sample, Trajectory

if TYPE_CHECKING:
    from wbosc.behaviors.format.loading.goals import GoalReader
    from wbosc.controller.plant import Plant
    from wbosc.controller.robot_model import RobotModel


@dataclass
class GoalTrack:
    """A goal as a function of time in state."""

    sample: Callable[[float], Sample]
    moving: bool  # False for a fixed goal: set once at entry
    settles_at: float = 0.0  # time in state after which the goal stops moving (inf: never)


def static_track(vector: np.ndarray) -> GoalTrack:
    """A goal that stays at ``vector`` (no feedforward)."""
    zero = np.zeros_like(vector)
    return GoalTrack(lambda t: (vector, zero, zero), moving=False)


def either(words: list[str]) -> str:
    """``a, b or c`` (for messages and descriptions that name goal kinds)."""
    return ", ".join(words[:-1]) + " or " + words[-1] if len(words) > 1 else "".join(words)


class GoalSource(ABC):
    """What goals are read from when a state is entered: the robot model (frames), the plant (scene
    objects, read every tick), the value there is now and, for a goal that takes over from another,
    the sample that goal was at (``previous``: value, velocity, acceleration; None if none)."""

    robot: RobotModel | None
    plant: Plant | None
    previous: Sample | None

    @abstractmethod
    def current(self) -> np.ndarray:
        """The value at state entry, as a goal vector (where a trajectory without a start begins)."""

    @abstractmethod
    def from_value(self, value: object) -> np.ndarray:
        """A constant (as loaded) as a goal vector."""

    @abstractmethod
    def from_placement(self, position: np.ndarray, rotation: np.ndarray) -> np.ndarray:
        """A placement (world position, rotation matrix) as a goal vector."""

    def ramp(self, start: np.ndarray, end: np.ndarray, duration: float, start_velocity: np.ndarray | None = None,
             start_acceleration: np.ndarray | None = None) -> Trajectory:
        """The smooth move between two goal vectors (a quintic per coordinate; a task's own
        :meth:`~wbosc.primitives.task.Task.goal_ramp`, which turns orientations along SO(3))."""
        return Ramp(start, end, duration, start_velocity, start_acceleration)


class GoalKind(ABC):
    """A goal kind: subclasses are frozen dataclasses with a ``span`` field (where the goal is
    written) and these class attributes:

    * ``KEY``: the YAML key (``{KEY: ...}``); the names a task type's ``x-wbosc-goal-forms`` lists;
    * ``NOUN``: the kind in messages (``"a ramp"``);
    * ``DESCRIPTION``: one line for the JSON Schema;
    * ``PLAIN``: written as the value itself, not under ``KEY`` (the constant: exactly one kind);
    * ``TRAJECTORY``: a function of time between end points (ramp, sinusoid); its end points are
      the other kinds, never a trajectory. A trajectory can also drive a plain value (an internal
      tension, a scene object's position: :meth:`track` with a value source).
    """

    KEY: ClassVar[str]
    NOUN: ClassVar[str]
    DESCRIPTION: ClassVar[str]
    PLAIN: ClassVar[bool] = False
    TRAJECTORY: ClassVar[bool] = False
    span: Span

    @classmethod
    @abstractmethod
    def parse(cls, reader: GoalReader, node: YNode) -> GoalKind | None:
        """The goal written at ``node`` (for a keyed kind, the mapping holding ``KEY``); None once
        ``reader`` reported why not."""

    @classmethod
    @abstractmethod
    def schema(cls, endpoint: dict, constant: dict) -> dict:
        """JSON Schema of a goal of this kind, for a goal whose end points have schema ``endpoint``
        (what a trajectory's ``from`` / ``to`` / ``center`` take) and whose constants have schema
        ``constant`` (the task type's constant goal)."""

    @abstractmethod
    def track(self, source: GoalSource) -> GoalTrack:
        """What the goal is from state entry on."""

    def endpoint(self, source: GoalSource) -> Callable[[], np.ndarray]:
        """A reader of the goal vector, for a goal used as a trajectory's end point."""
        raise TypeError(f"{self.NOUN} goal cannot be an end point")
