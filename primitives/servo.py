"""The servo loop: run an action primitive on the engine and the plant, one tick at a time.

It is also the tasks' ``WorldView``: object poses and contact forces come from the plant.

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

from wbosc.controller.engine import TorqueCommand, WholeBodyController
from wbosc.controller.plant import Plant
from wbosc.controller.robot_model import RobotModel
from wbosc.primitives.action_primitive import ActionPrimitive


@dataclass
class TickTiming:
    control_us: float = 0.0  # state read to safe torques
    model_us: float = 0.0  # the model update (Pinocchio kinematics, dynamics, frame Jacobians)
    tasks_us: float = 0.0  # task errors, Jacobians and references, stacked into levels
    engine_us: float = 0.0  # contact space, prioritized recursion, internal forces, estimates


class ServoLoop:
    """Couples a plant, the robot model and the controller."""

    def __init__(self, plant: Plant, robot: RobotModel | None = None,
                 controller: WholeBodyController | None = None) -> None:
        self.plant = plant
        self.robot = robot or RobotModel(plant.robot)
        self.controller = controller or WholeBodyController(self.robot)
        if list(self.robot.joint_names) != list(plant.joint_names):
            raise ValueError("plant and model joint orders differ")
        self.last_command: TorqueCommand | None = None
        self.last_timing = TickTiming()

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
        model_start = clock()
        self.robot.update(q, v)
        model_end = clock()
        for task in primitive.sensing_tasks:
            task.sense(self, self.robot)
        tasks_start = clock()
        levels, posture_reference = primitive.evaluate(self.robot)
        engine_start = clock()
        command = self.controller.compute(levels, posture_reference, primitive.contacts, primitive.internal)
        end = clock()
        self.last_timing = TickTiming((end - start) * 1e6, (model_end - model_start) * 1e6,
                                      (engine_start - tasks_start) * 1e6, (end - engine_start) * 1e6)
        self.last_command = command
        return command

    # -- WorldView: what sensing tasks read, from the simulation ------------------------------
    def object_position(self, name: str) -> np.ndarray:
        return self.plant.object_pose(name)[0]

    def object_radius(self, name: str) -> float:
        return self.plant.object_radius(name)

    def contact_wrenches(self, links: Sequence[str], points: Sequence[np.ndarray]) -> np.ndarray:
        return self.plant.contact_wrenches(links, points)

    def tick(self, primitive: ActionPrimitive) -> TorqueCommand:
        """One servo tick: control then one physics step with the safe torques."""
        command = self.control(primitive)
        self.plant.step(command.torques)
        return command

    def hold_all(self, primitive: ActionPrimitive) -> None:
        """Set every task's goal to its current value (start without a jump)."""
        self.sense()
        for task in primitive.tasks():
            task.hold(self.robot)
