"""The servo loop: run an action primitive on the engine and the plant, one tick at a time.

It is also the tasks' ``WorldView``: object poses and contact forces come from the plant, object
velocities and accelerations from differentiating the poses the plant reports, one estimator per
object sampled every tick once asked for (supports of contacts and obstacles alike:
:class:`~wbosc.controller.contact_supports.SupportMotionEstimator`).

One tick = read the plant state, update the model (Pinocchio), evaluate the primitive's tasks,
compute the torques (engine) and step the physics. The loop times the control part (state read
to torques) and, inside it, the model update, the task evaluation and the engine, so benchmarks
can report all of them from the same ticks.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from wbosc.controller.contact_supports import SupportMotion, SupportMotionEstimator
from wbosc.controller.engine import WholeBodyController
from wbosc.controller.plant import Plant
from wbosc.controller.robot_model import RobotModel
from wbosc.controller.rotations import quat_wxyz_to_matrix
from wbosc.controller.torque_command import TorqueCommand
from wbosc.primitives.action_primitive import ActionPrimitive
from wbosc.primitives.safe_mode import safe_torques


@dataclass
class TickTiming:
    control_us: float = 0.0  # state read to safe torques
    model_us: float = 0.0  # the model update (Pinocchio kinematics, dynamics, frame Jacobians)
    tasks_us: float = 0.0  # task errors, Jacobians and references, stacked into levels
    engine_us: float = 0.0  # contact space, prioritized recursion, internal forces, estimates
    model_tick: bool = True  # the dynamic model and operators were updated this tick
    step_us: float = 0.0  # the physics step after it (``tick``)


def model_period(servo_rate: float, model_rate: float | None) -> int:
    """Servo ticks per model update; ``model_rate`` must divide ``servo_rate``."""
    if model_rate is None:
        return 1
    ratio = servo_rate / model_rate if model_rate > 0 else 0.0
    period = round(ratio)
    if period < 1 or abs(ratio - period) > 1e-9 * ratio:
        raise ValueError(f"model rate {model_rate:g} Hz must divide the servo rate {servo_rate:g} Hz "
                         f"(e.g. {servo_rate:g}, {servo_rate / 2:g}, {servo_rate / 4:g})")
    return period


class ServoLoop:
    """Couples a plant, the robot model and the controller.

    ``model_rate`` (Hz, default: the servo rate) is how often the dynamic model and the
    operators are updated (seed section 5: a fast servo process, a slower model process). On the
    other ticks the servo reads the state, updates positions and velocities only
    (``RobotModel.update_kinematics``: fresh task errors) and computes torques with the latest
    operators (``WholeBodyController.compute(..., reuse_model=True)``). It must divide the servo
    rate, ``1 / plant.timestep``.
    """

    def __init__(self, plant: Plant, robot: RobotModel | None = None,
                 controller: WholeBodyController | None = None, model_rate: float | None = None) -> None:
        self.plant = plant
        self.robot = robot or RobotModel(plant.robot)
        self.controller = controller or WholeBodyController(self.robot)
        if list(self.robot.joint_names) != list(plant.joint_names):
            raise ValueError("plant and model joint orders differ: build the plant with "
                             "joint_order=model.joint_names")
        self.model_period = model_period(1.0 / plant.timestep, model_rate)
        self.controller.keep_model_operators = self.model_period > 1  # the servo ticks reuse them
        self._ticks = 0
        self.last_command: TorqueCommand | None = None
        self.last_timing = TickTiming()
        self._supports: dict[str, SupportMotionEstimator] = {}
        self._support_motion: dict[str, SupportMotion] = {}
        self._sampled_at = -1.0  # plant time of the last sample of the tracked objects

    def track_supports(self, names: Sequence[str]) -> None:
        """Sample these scene objects' poses every tick from now on, so that a contact made on one
        later finds its velocity and acceleration already estimated (an object asked for by
        :meth:`support_motion`, e.g. an obstacle, is tracked from then on too)."""
        for name in names:
            self._supports.setdefault(name, SupportMotionEstimator())

    @property
    def time(self) -> float:
        return self.plant.time

    def sense(self) -> None:
        """Read the plant state into the model (what a tick starts with)."""
        q, v = self.plant.state()
        self.robot.update(q, v)

    def control(self, primitive: ActionPrimitive) -> TorqueCommand:
        """Sense, then compute torques for ``primitive``; timed."""
        clock = time.perf_counter
        start = clock()
        q, v = self.plant.state()
        model_tick = self._ticks % self.model_period == 0
        self._ticks += 1
        model_start = clock()
        if model_tick:
            self.robot.update(q, v)
        else:
            self.robot.update_kinematics(q, v)
        model_end = clock()
        if primitive.supports:
            self.track_supports(primitive.support_objects)
        if self._supports:
            self._sample_supports()
        primitive.sense(self, self.robot)
        tasks_start = clock()
        levels, posture_reference = primitive.evaluate(self.robot)
        engine_start = clock()
        command = primitive.compute_torques(self.controller, levels, posture_reference, reuse_model=not model_tick)
        end = clock()
        self.last_timing = TickTiming((end - start) * 1e6, (model_end - model_start) * 1e6,
                                      (engine_start - tasks_start) * 1e6, (end - engine_start) * 1e6, model_tick)
        self.last_command = command
        return command

    # -- WorldView: what sensing tasks read, from the simulation ------------------------------
    def object_position(self, name: str) -> np.ndarray:
        return self.plant.object_pose(name)[0]

    def object_velocity(self, name: str) -> np.ndarray:
        return self.support_motion(name).velocity

    def object_acceleration(self, name: str) -> np.ndarray:
        return self.support_motion(name).acceleration

    def object_radius(self, name: str) -> float:
        return self.plant.object_radius(name)

    def contact_wrenches(self, links: Sequence[str], points: Sequence[np.ndarray]) -> np.ndarray:
        return self.plant.contact_wrenches(links, points)

    def support_motion(self, name: str) -> SupportMotion:
        """The object's pose and motion at the plant's time (sampled now if it was not yet)."""
        if name not in self._support_motion or self._sampled_at != self.plant.time:
            self.track_supports([name])
            self._sample_supports()
        return self._support_motion[name]

    def _sample_supports(self) -> None:
        self._sampled_at = self.plant.time
        for name, estimator in self._supports.items():
            position, quat = self.plant.object_pose(name)
            self._support_motion[name] = estimator.add(self.plant.time, position, quat_wxyz_to_matrix(*quat))

    def tick(self, primitive: ActionPrimitive) -> TorqueCommand:
        """One servo tick: control then one physics step with the safe torques."""
        command = self.control(primitive)
        start = time.perf_counter()
        self.plant.step(command.torques)
        self.last_timing.step_us = (time.perf_counter() - start) * 1e6
        return command

    def tick_safe(self, mode: str) -> np.ndarray | None:
        """One tick in safe mode (:func:`safe_torques`, no model, no tasks); returns the torques
        sent, or None when the plant state is not finite (then nothing is stepped)."""
        q, v = self.plant.state()
        if not (np.all(np.isfinite(q)) and np.all(np.isfinite(v))):
            return None
        torques = safe_torques(v[6:], self.robot.effort_limits, mode)
        self.plant.step(torques)
        return torques

    def hold_all(self, primitive: ActionPrimitive) -> None:
        """Set every task's goal to its current value (start without a jump)."""
        self.sense()
        for task in primitive.tasks():
            task.hold(self.robot)
