"""The MuJoCo model of a robot description and a scene, as a :class:`mujoco.MjSpec` (what
:class:`~wbosc.controller.mujoco_plant.MujocoPlant` compiles; its module docstring says what the
model holds): the URDF (or MJCF) robot with a free root joint and a motor per hinge, sole boxes
where a description asks for them, the floor and the scene objects; and where each URDF link
ended up once fixed joints were fused (:func:`reference_frames`, :func:`link_offsets`).
"""

from __future__ import annotations

from collections.abc import Sequence

import mujoco
import numpy as np

from wbosc.controller.mesh_cache import readable_mesh
from wbosc.controller.robot_description import ContactSurface, RobotDescription, RobotDescriptionError
from wbosc.controller.scene import (
    ENVIRONMENT_COLLISION_BIT,
    ROBOT_COLLISION_BIT,
    SceneObject,
    add_scene_objects,
)

#: MuJoCo's options for a URDF (its ``<mujoco><compiler .../></mujoco>`` element).
_MUJOCO_COMPILER = {"strippath": "false", "discardvisual": "false", "fusestatic": "true"}

FLOOR_NAME = "floor"
#: Thickness of the sole boxes a description may ask for (m).
SOLE_BOX_THICKNESS = 0.01


def _matrix_to_quat(rotation: np.ndarray) -> np.ndarray:
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, np.ascontiguousarray(rotation).reshape(9))
    return quat


def _robot_spec(robot: RobotDescription) -> mujoco.MjSpec:
    """The robot alone, with a free joint on its root body and an effort limit on every hinge
    (``actfrcrange``): a URDF compiled by MuJoCo, or an MJCF robot reduced to the same
    (:func:`wbosc.controller.mjcf_robot.robot_spec`)."""
    if robot.is_mjcf:
        from wbosc.controller.mjcf_robot import robot_spec  # noqa: PLC0415 (MJCF robots only)

        return robot_spec(robot.robot_file, robot.root_body, robot.armature, str(robot.source))
    # the mesh paths absolute, so compiling from the string resolves them; meshes in formats
    # MuJoCo cannot read replaced by cached conversions
    text = robot.urdf_text(mesh_file=readable_mesh, mujoco_compiler=_MUJOCO_COMPILER)
    try:
        spec = mujoco.MjSpec.from_string(text)
    except ValueError as exc:  # MuJoCo's parser on the URDF the description names
        raise RobotDescriptionError(f"{robot.source}: MuJoCo cannot read the URDF {robot.robot_file}: {exc}") from exc
    root = spec.body(robot.root_body)
    if root is None:
        raise RobotDescriptionError(f"{robot.source}: root_body '{robot.root_body}' is not a URDF link")
    root.add_freejoint(name=f"{robot.root_body}_freejoint")
    for joint in spec.joints:
        if joint.type == mujoco.mjtJoint.mjJNT_HINGE:
            joint.armature = robot.armature or 0.0
            joint.damping = np.zeros(3)  # the controller's model has no joint damping or friction
            joint.frictionloss = 0.0
    return spec


def build_spec(robot: RobotDescription, scene: Sequence[SceneObject], timestep: float) -> mujoco.MjSpec:
    """The complete MuJoCo spec: the robot (free joint) + motors + floor + light + scene."""
    spec = _robot_spec(robot)
    spec.option.timestep = timestep
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    spec.option.cone = mujoco.mjtCone.mjCONE_ELLIPTIC

    friction = [robot.friction_coefficient, 0.005, 0.0001]
    for contact in robot.contacts.values():
        if contact.sole_box:
            _replace_with_sole_box(spec, robot, contact)
    for geom in spec.geoms:  # only the URDF's geoms exist at this point
        if geom.contype or geom.conaffinity:  # collision geom; URDF visual geoms have 0/0
            geom.contype = ROBOT_COLLISION_BIT
            geom.conaffinity = ENVIRONMENT_COLLISION_BIT
            geom.condim = 3
            geom.friction = friction
    for box in robot.collision_boxes:  # links the URDF gives visual meshes only
        body = spec.body(box.link)
        if body is None:
            raise RobotDescriptionError(f"{robot.source}: collision_boxes: '{box.link}' is not a URDF link")
        body.add_geom(
            name=f"{box.link}_collision_box",
            type=mujoco.mjtGeom.mjGEOM_BOX,
            pos=box.center,
            quat=_matrix_to_quat(box.rotation),
            size=0.5 * box.size,
            contype=ROBOT_COLLISION_BIT,
            conaffinity=ENVIRONMENT_COLLISION_BIT,
            condim=3,
            friction=friction,
            rgba=[0.0, 0.0, 0.0, 0.0],
            mass=0.0,
            density=0.0,
        )
    for joint in spec.joints:
        if joint.type != mujoco.mjtJoint.mjJNT_HINGE:
            continue
        effort = float(joint.actfrcrange[1])  # the URDF <limit effort=...>, an MJCF's actuatorfrcrange
        if not effort > 0:
            raise RobotDescriptionError(f"{robot.robot_file}: joint '{joint.name}' has no effort limit")
        spec.add_actuator(
            name=joint.name,
            target=joint.name,
            trntype=mujoco.mjtTrn.mjTRN_JOINT,
            ctrllimited=mujoco.mjtLimited.mjLIMITED_TRUE,
            ctrlrange=[-effort, effort],
        )

    spec.worldbody.add_geom(
        name=FLOOR_NAME,
        type=mujoco.mjtGeom.mjGEOM_PLANE,
        size=[0.0, 0.0, 0.05],
        rgba=[0.8, 0.8, 0.8, 1.0],
        friction=friction,
        contype=ENVIRONMENT_COLLISION_BIT,
        conaffinity=ENVIRONMENT_COLLISION_BIT | ROBOT_COLLISION_BIT,
    )
    spec.worldbody.add_light(
        pos=[0.0, 0.0, 4.0], dir=[0.0, 0.0, -1.0], type=mujoco.mjtLightType.mjLIGHT_DIRECTIONAL
    )
    add_scene_objects(spec, scene)
    return spec


def _replace_with_sole_box(spec: mujoco.MjSpec, robot: RobotDescription, contact: ContactSurface) -> None:
    """The flat contact's rigid body collides through a 1 cm box of its sole rectangle only, bottom
    face through the nominal CoP (a domed foot mesh would touch the floor at a few points), oriented
    by the contact frame (its z the inward normal). The rigid body: every link that moves with the
    contact's link (:func:`_rigid_links`; a sole frame link's foot mesh is on its parent)."""
    body = spec.body(contact.body)
    if body is None:
        raise RobotDescriptionError(f"{robot.source}: contacts.{contact.name}: '{contact.body}' is not a URDF link")
    for link in _rigid_links(spec, body):
        for geom in list(link.geoms):
            if geom.contype or geom.conaffinity:  # collision geoms only; visuals stay
                spec.delete(geom)
    assert contact.size is not None  # sole boxes are flat contacts only, and a flat contact has a size
    thickness = SOLE_BOX_THICKNESS
    body.add_geom(
        name=f"{contact.name}_sole_box",
        type=mujoco.mjtGeom.mjGEOM_BOX,
        pos=contact.center + contact.rotation[:, 2] * (0.5 * thickness),
        quat=_matrix_to_quat(contact.rotation),
        size=[0.5 * contact.size[0], 0.5 * contact.size[1], 0.5 * thickness],
        contype=ROBOT_COLLISION_BIT,
        conaffinity=ENVIRONMENT_COLLISION_BIT,
        rgba=[0.0, 0.0, 0.0, 0.0],
        mass=0.0,
        density=0.0,
    )


def _rigid_links(spec: mujoco.MjSpec, body: mujoco.MjsBody) -> list[mujoco.MjsBody]:
    """The spec bodies rigidly attached to ``body`` (what ``fusestatic`` makes one body): up
    through bodies without joints to the first one with a joint, then every descendant reached
    without crossing a joint."""
    while not len(body.joints) and body.parent.name != spec.worldbody.name:
        body = body.parent
    rigid, stack = [], [body]
    while stack:
        rigid.append(stack.pop())
        stack.extend(child for child in rigid[-1].bodies if not len(child.joints))
    return rigid


def reference_frames(spec: mujoco.MjSpec) -> dict[str, tuple[str, np.ndarray, np.ndarray]]:
    """Every spec body -> (parent name, world position, world wxyz quaternion) at ``qpos0``.

    Computed before compiling, because compiling with ``fusestatic`` removes the fused bodies
    from the spec. ``spec.bodies`` lists parents before children.
    """
    frames = {spec.worldbody.name: ("", np.zeros(3), np.array([1.0, 0.0, 0.0, 0.0]))}
    for body in spec.bodies:
        if body.name == spec.worldbody.name:
            continue
        _, parent_pos, parent_quat = frames[body.parent.name]
        pos, quat = np.empty(3), np.empty(4)
        mujoco.mju_rotVecQuat(pos, np.asarray(body.pos, dtype=float), parent_quat)
        local_quat = np.asarray(body.quat, dtype=float)
        mujoco.mju_mulQuat(quat, parent_quat, local_quat / np.linalg.norm(local_quat))
        frames[body.name] = (body.parent.name, parent_pos + pos, quat)
    return frames


def link_offsets(
    frames: dict[str, tuple[str, np.ndarray, np.ndarray]], model: mujoco.MjModel
) -> dict[str, tuple[int, np.ndarray, np.ndarray]]:
    """Every spec body -> (compiled body id, its position and rotation in that body's frame).

    Bodies that survived compilation map to themselves with an identity offset, fused ones to
    their nearest surviving ancestor.
    """
    offsets = {}
    for name, (_, pos, quat) in frames.items():
        holder = name
        while (holder_id := mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, holder)) < 0:
            holder = frames[holder][0]
        _, holder_pos, holder_quat = frames[holder]
        inverse, relative, rotation = np.empty(4), np.empty(4), np.empty(9)
        mujoco.mju_negQuat(inverse, holder_quat)
        mujoco.mju_mulQuat(relative, inverse, quat)
        mujoco.mju_quat2Mat(rotation, relative)
        offset = np.empty(3)
        mujoco.mju_rotVecQuat(offset, pos - holder_pos, inverse)
        offsets[name] = (holder_id, offset, rotation.reshape(3, 3))
    return offsets
