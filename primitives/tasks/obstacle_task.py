"""Obstacle avoidance by a repulsion field (seed Sec. 3.3, Fig. 9, Sec. 4.2, Fig. 13).

The obstacle is a sphere (centre, radius: a bounding sphere of a scene object's geom) that
moves; the robot body is one sphere or a set of candidate spheres fixed to robot frames. The
coordinate is the surface distance ``d`` along the line from the obstacle centre to the closest
candidate's centre (:mod:`distance_task`; Fig. 9: "a repulsion field is applied to the closest
point on the robot's body"): one row ``J_d = nᵀ J_p`` while ``d`` is inside the influence
distance, no row otherwise; reference: the one-sided :class:`~wbosc.primitives.policies.RepulsionPolicy`.

The task does not read the simulation: with ``object`` configured it senses the obstacle's
position, velocity and acceleration from its world view every tick (the servo loop tracks the
plant's poses), or whoever runs it passes them with :meth:`ObstacleTask.set_obstacle`; velocity
and acceleration enter ``ḋ`` and the drift. Until then there is no obstacle and the task has no
rows.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from wbosc.controller.robot_model import RobotModel
from wbosc.primitives.task import WorldView
from wbosc.primitives.tasks.distance_task import (
    DISTANCE_SCHEMA,
    OFFSET_SCHEMA,
    RADIUS_SCHEMA,
    DistanceState,
    DistanceTask,
    RobotSphere,
    point_kinematics,
    sphere_distance,
)
from wbosc.primitives.tasks.position_task import FRAME_SCHEMA


class ObstacleTask(DistanceTask):
    SENSES_WORLD = True  # follows its scene object, when it names one
    TYPE = "obstacle"
    CONFIG_SCHEMA = {
        "properties": {
            "frame": {**FRAME_SCHEMA, "description": "Robot frame carrying the guarded sphere (or use 'spheres')"},
            "offset": OFFSET_SCHEMA,
            "radius": RADIUS_SCHEMA,
            "spheres": {"type": "array", "minItems": 1,
                        "items": {"type": "object", "required": ["frame"],
                                  "properties": {"frame": FRAME_SCHEMA, "offset": OFFSET_SCHEMA,
                                                 "radius": RADIUS_SCHEMA}},
                        "description": "Candidate robot spheres; the closest to the obstacle is repelled"},
            "object": {"type": "string",
                       "description": "Scene object to keep away from; its live pose is sensed every tick"},
            "obstacle_radius": {"type": "number", "minimum": 0,
                                "description": "Radius of the obstacle's bounding sphere (m); default from the object"},
            **DISTANCE_SCHEMA,
        },
        "required": [],
    }

    def __init__(self, name: str, spheres: list[RobotSphere], safety_distance: float = 0.05,
                 influence_distance: float = 0.15, obstacle_object: str | None = None, **gains: Any) -> None:
        if not spheres:
            raise ValueError("an obstacle task needs at least one robot sphere")
        super().__init__(name, safety_distance, influence_distance, **gains)
        self.spheres = list(spheres)
        self.obstacle_object = obstacle_object
        self.configured_radius: float | None = None  # overrides the object's enclosing radius
        self.obstacle_position: np.ndarray | None = None
        self.obstacle_radius = 0.0
        self.obstacle_velocity = np.zeros(3)
        self.obstacle_acceleration = np.zeros(3)
        self.closest: RobotSphere | None = None

    def set_obstacle(self, position: np.ndarray, radius: float, velocity: np.ndarray | None = None,
                     acceleration: np.ndarray | None = None) -> None:
        """Obstacle sphere for this tick (world centre, radius, optional world velocity and
        acceleration, which enter ``ḋ`` and the drift)."""
        self.obstacle_position = np.asarray(position, dtype=float).reshape(3).copy()
        self.obstacle_radius = float(radius)
        self.obstacle_velocity = (np.zeros(3) if velocity is None
                                  else np.asarray(velocity, dtype=float).reshape(3).copy())
        self.obstacle_acceleration = (np.zeros(3) if acceleration is None
                                      else np.asarray(acceleration, dtype=float).reshape(3).copy())

    def sense(self, world: WorldView, robot: RobotModel) -> None:
        """Follow the scene object named in the configuration, if any: its position, velocity
        and acceleration as the world reports them."""
        name = self.obstacle_object
        if name is not None:
            radius = self.configured_radius if self.configured_radius is not None else world.object_radius(name)
            self.set_obstacle(world.object_position(name), radius, world.object_velocity(name),
                              world.object_acceleration(name))

    def distance_state(self, robot: RobotModel) -> DistanceState:
        if self.obstacle_position is None:
            return DistanceState(math.inf, 0.0, np.zeros(3), np.zeros((1, robot.nv)), np.zeros(1))
        best: DistanceState | None = None
        for sphere in self.spheres:
            p, J, a, v = point_kinematics(robot, sphere)
            state = sphere_distance(p, J, a, v, sphere.radius, self.obstacle_position, None, self.obstacle_acceleration,
                                    self.obstacle_velocity, self.obstacle_radius)
            if best is None or state.distance < best.distance:
                best, self.closest = state, sphere
        assert best is not None
        return best

    @classmethod
    def from_config(cls, name: str, config: dict[str, Any], robot: RobotModel) -> ObstacleTask:
        if "spheres" in config:
            spheres = [RobotSphere.from_config(s, robot) for s in config["spheres"]]
        elif "frame" in config:
            spheres = [RobotSphere.from_config(config, robot)]
        else:
            raise ValueError("an obstacle task needs 'frame' or 'spheres'")
        task = cls(name, spheres, obstacle_object=config.get("object"), **cls.distance_config(config))
        if "obstacle_radius" in config:
            task.obstacle_radius = task.configured_radius = float(config["obstacle_radius"])
        return task
