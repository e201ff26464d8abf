"""Scene objects (tables, boxes, tools, obstacles) declared as data and added to a MuJoCo spec.

Behaviors and tests describe the world around the robot as plain dictionaries (e.g. from YAML);
:meth:`SceneObject.from_dict` validates them and :func:`add_scene_objects` turns them into MuJoCo
bodies. Each object becomes one body and one geom, both called after the object, so the plant
can look it up by name. Collision bits: every scene geom (but markers, ``collide: false``) belongs
to the environment group and collides with the environment and the robot (see
:data:`ENVIRONMENT_COLLISION_BIT`).
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass, fields

import mujoco
import numpy as np

from wbosc.controller.rotations import rpy_to_quat_wxyz

#: contype bit of environment geoms (floor, scene objects).
ENVIRONMENT_COLLISION_BIT = 1
#: Mass (kg) of a ``mocap`` object in the simulation: so heavy that what it touches cannot move
#: it within a time step, after which the plant puts it back on its commanded path.
DRIVEN_MASS = 1.0e4

#: contype bit of robot geoms. Robot geoms only accept contacts from the environment bit, so the
#: robot never collides with itself (its meshes overlap at the joints).
ROBOT_COLLISION_BIT = 2

SHAPES = {"box": 3, "sphere": 1, "cylinder": 2}  # shape -> number of size values
MOBILITIES = ("fixed", "free", "hinged", "mocap")
_GEOM_TYPES = {
    "box": mujoco.mjtGeom.mjGEOM_BOX,
    "sphere": mujoco.mjtGeom.mjGEOM_SPHERE,
    "cylinder": mujoco.mjtGeom.mjGEOM_CYLINDER,
}


def _vector(value: object, size: int, key: str) -> tuple[float, ...]:
    try:
        array = np.asarray(value, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise ValueError(f"scene object '{key}': expected {size} numbers, got {value!r}") from None
    if array.shape != (size,) or not np.all(np.isfinite(array)):
        raise ValueError(f"scene object '{key}': expected {size} finite numbers, got {value!r}")
    return tuple(float(a) for a in array)


@dataclass(frozen=True)
class SceneObject:
    """One rigid object of the scene.

    ``size`` is ``[x, y, z]`` full extents for a box, ``[radius]`` for a sphere and
    ``[radius, height]`` for a cylinder (axis along the object's z). ``position``/``rpy`` place the
    object's centre in the world. ``mobility``: ``fixed`` (static, part of the world),
    ``free`` (6-DOF free joint), ``hinged`` (one hinge about ``hinge_axis`` through
    ``hinge_anchor``, both in the object frame, e.g. a door) or ``mocap`` (kinematically driven by
    :meth:`MujocoPlant.set_mocap_pose`, pushes things but is not pushed). ``mass`` is used by
    ``free`` and ``hinged`` objects (inertia from the shape). ``collide`` False makes the object a
    marker that is seen but touches nothing (e.g. a goal a teleoperator moves).

    A ``mocap`` object is not a MuJoCo mocap body: those have no velocity, so a hand resting on a
    table that moves would see a static table whose surface teleports every step, and the contact
    damping would fight the motion (the hand bounces). It is a free body, gravity-compensated and
    :data:`DRIVEN_MASS` heavy, whose pose and velocity the plant sets before every step, pushed
    through the step by the wrench that gives it its commanded acceleration (so it moves on its
    path within the step too, not at a constant velocity that jumps at the next step), and which
    does not collide with the floor or fixed objects (neither does a MuJoCo mocap body).
    """

    name: str
    shape: str
    size: tuple[float, ...]
    position: tuple[float, float, float]
    rpy: tuple[float, float, float] = (0.0, 0.0, 0.0)
    mobility: str = "fixed"
    hinge_axis: tuple[float, float, float] = (0.0, 0.0, 1.0)
    hinge_anchor: tuple[float, float, float] = (0.0, 0.0, 0.0)
    mass: float = 1.0
    rgba: tuple[float, float, float, float] = (0.6, 0.6, 0.6, 1.0)
    friction: float = 0.8
    collide: bool = True

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name:
            raise ValueError(f"scene object 'name': expected a non-empty string, got {self.name!r}")
        if self.shape not in SHAPES:
            raise ValueError(
                f"scene object '{self.name}' 'shape': expected one of {sorted(SHAPES)}, got {self.shape!r}"
            )
        if self.mobility not in MOBILITIES:
            raise ValueError(
                f"scene object '{self.name}' 'mobility': expected one of {MOBILITIES}, got {self.mobility!r}"
            )
        set_ = object.__setattr__  # frozen dataclass: normalise fields once, here
        set_(self, "size", _vector(self.size, SHAPES[self.shape], "size"))
        vectors = (("position", 3), ("rpy", 3), ("hinge_axis", 3), ("hinge_anchor", 3), ("rgba", 4))
        for key, size in vectors:
            set_(self, key, _vector(getattr(self, key), size, key))
        if min(self.size) <= 0:
            raise ValueError(f"scene object '{self.name}' 'size': must be positive, got {self.size}")
        if not isinstance(self.collide, bool):
            raise ValueError(f"scene object '{self.name}' 'collide': expected true or false, got {self.collide!r}")
        if np.linalg.norm(self.hinge_axis) == 0:
            raise ValueError(f"scene object '{self.name}' 'hinge_axis': must be non-zero")
        for key in ("mass", "friction"):
            value = _vector(getattr(self, key), 1, key)[0]
            if value <= 0:
                raise ValueError(f"scene object '{self.name}' '{key}': must be positive, got {value}")
            set_(self, key, value)

    @classmethod
    def from_dict(cls, data: Mapping[str, object]) -> SceneObject:
        """Build from a mapping with the field names as keys; ValueError names the bad key."""
        if not isinstance(data, Mapping):
            raise ValueError(f"scene object: expected a mapping, got {data!r}")
        known = {f.name for f in fields(cls)}
        for key in data:
            if key not in known:
                raise ValueError(f"scene object: unknown key '{key}'; known keys: {sorted(known)}")
        for key in ("name", "shape", "size", "position"):
            if key not in data:
                raise ValueError(f"scene object: missing key '{key}'")
        return cls(**data)  # type: ignore[arg-type]  # keys checked above, values by the constructor

    def mujoco_size(self) -> list[float]:
        """MuJoCo geom size (half extents for boxes, half height for cylinders)."""
        if self.shape == "box":
            return [0.5 * s for s in self.size]
        if self.shape == "cylinder":
            return [self.size[0], 0.5 * self.size[1], 0.0]
        return [self.size[0], 0.0, 0.0]


def surface_normal(obj: SceneObject, position: np.ndarray, rotation: np.ndarray, point: np.ndarray) -> np.ndarray:
    """Outward unit normal (world) of the object's surface nearest to a world ``point``.

    The object is placed at ``position`` with world ``rotation``. A box gives the normal of the
    face the point is closest to, a sphere the radial direction, a cylinder its top/bottom or its
    side. This is the normal of a contact on the object (seed Eq 22), whatever the touching robot
    link's own axes are.
    """
    local = rotation.T @ (np.asarray(point, dtype=float) - np.asarray(position, dtype=float))
    if obj.shape == "sphere":
        direction = local
    elif obj.shape == "box":
        half = 0.5 * np.asarray(obj.size)
        axis = int(np.argmin(half - np.abs(local)))  # the face with the least depth below it
        direction = np.zeros(3)
        direction[axis] = 1.0 if local[axis] >= 0 else -1.0
    else:  # cylinder, axis along local z
        radius, half_height = obj.size[0], 0.5 * obj.size[1]
        radial = np.array([local[0], local[1], 0.0])
        if half_height - abs(local[2]) < radius - np.linalg.norm(radial):
            direction = np.array([0.0, 0.0, 1.0 if local[2] >= 0 else -1.0])
        else:
            direction = radial
    norm = np.linalg.norm(direction)
    if norm == 0:
        raise ValueError(f"scene object '{obj.name}': no surface normal at its centre")
    return rotation @ (direction / norm)


def add_scene_objects(spec: mujoco.MjSpec, objects: Iterable[SceneObject]) -> None:
    """Add one body (named after the object) with one geom (same name) per object to ``spec``.

    ``fixed`` objects are static bodies: with ``fusestatic`` the compiler merges them into the
    world body, so look them up by geom name, not body name.
    """
    for obj in objects:
        body = spec.worldbody.add_body(
            name=obj.name, pos=list(obj.position), quat=list(rpy_to_quat_wxyz(obj.rpy))
        )
        if obj.mobility == "mocap":  # kinematically driven, yet with a velocity the contacts see
            body.add_freejoint(name=obj.name)
            body.gravcomp = 1.0
            spec.add_exclude(bodyname1=obj.name, bodyname2=spec.worldbody.name)  # as a mocap body: the
            # floor and fixed objects do not push it (through it, whatever else it touches)
        elif obj.mobility == "free":
            body.add_freejoint(name=obj.name)
        elif obj.mobility == "hinged":
            body.add_joint(
                name=obj.name,
                type=mujoco.mjtJoint.mjJNT_HINGE,
                axis=list(obj.hinge_axis),
                pos=list(obj.hinge_anchor),
            )
        body.add_geom(
            name=obj.name,
            type=_GEOM_TYPES[obj.shape],
            size=obj.mujoco_size(),
            mass=DRIVEN_MASS if obj.mobility == "mocap" else obj.mass,
            rgba=list(obj.rgba),
            friction=[obj.friction, 0.005, 0.0001],
            contype=ENVIRONMENT_COLLISION_BIT if obj.collide else 0,
            conaffinity=(ENVIRONMENT_COLLISION_BIT | ROBOT_COLLISION_BIT) if obj.collide else 0,
        )
