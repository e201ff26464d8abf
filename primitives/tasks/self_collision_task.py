"""Self-collision avoidance between two robot bodies (seed Table 1 "Self Collisions: distances,
repulsion field", Sec. 3.3, Prop. 1 priority 2).

Each body is a sphere fixed to a robot frame (e.g. the two hands, or a hand and the torso). The
coordinate is their surface distance ``d = |p_a - p_b| - r_a - r_b``; the task has one row
``J_d = nᵀ (J_a - J_b)`` while ``d`` is inside the influence distance, so the field produces
dual repulsion forces on the pair ("creating dual repulsion forces on link pairs"), and none
otherwise. Reference: the one-sided :class:`~wbosc.primitives.policies.RepulsionPolicy`. Several pairs
= several tasks in one level (rows stacked, each present only when active).
"""

from __future__ import annotations

from typing import Any

from wbosc.controller.robot_model import RobotModel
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


class SelfCollisionTask(DistanceTask):
    TYPE = "self_collision"
    CONFIG_SCHEMA = {
        "properties": {
            "frame_a": FRAME_SCHEMA, "offset_a": OFFSET_SCHEMA, "radius_a": RADIUS_SCHEMA,
            "frame_b": FRAME_SCHEMA, "offset_b": OFFSET_SCHEMA, "radius_b": RADIUS_SCHEMA,
            **DISTANCE_SCHEMA,
        },
        "required": ["frame_a", "frame_b"],
    }

    def __init__(self, name: str, sphere_a: RobotSphere, sphere_b: RobotSphere, safety_distance: float = 0.05,
                 influence_distance: float = 0.15, **gains: Any) -> None:
        super().__init__(name, safety_distance, influence_distance, **gains)
        self.sphere_a = sphere_a
        self.sphere_b = sphere_b

    def distance_state(self, robot: RobotModel) -> DistanceState:
        pa, Ja, aa, va = point_kinematics(robot, self.sphere_a)
        pb, Jb, ab, vb = point_kinematics(robot, self.sphere_b)
        return sphere_distance(pa, Ja, aa, va, self.sphere_a.radius, pb, Jb, ab, vb, self.sphere_b.radius)

    @classmethod
    def from_config(cls, name: str, config: dict[str, Any], robot: RobotModel) -> SelfCollisionTask:
        def sphere(suffix: str) -> RobotSphere:
            return RobotSphere.from_config({"frame": config[f"frame_{suffix}"],
                                            "offset": config.get(f"offset_{suffix}", (0.0, 0.0, 0.0)),
                                            "radius": config.get(f"radius_{suffix}", 0.0)}, robot)
        return cls(name, sphere("a"), sphere("b"), **cls.distance_config(config))
