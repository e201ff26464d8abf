"""Robots described in MuJoCo's own format (``mjcf: robot.xml`` in a robot description).

MuJoCo users have MJCF files, not URDFs. The robot is read with :class:`mujoco.MjSpec` and reduced
to what a URDF import gives the plant (:mod:`wbosc.controller.mujoco_plant`), so the rest of the
plant is built the same way whatever the robot's format:

* only the robot stays: the world's other bodies, geoms (a floor), lights, keyframes,
  actuators and sensors go (the plant adds its own floor, light and one motor per hinge);
* the root body (``root_body``, a child of the world) has a free joint, its own or added;
* every hinge keeps an effort limit, ``actuatorfrcrange`` as MuJoCo calls it: the joint's own,
  else the force range of the actuator that drives it (a motor's control range times its gear);
* no joint damping, friction loss, springs or gravity compensation: the controller's model has
  none of them (as for a URDF's ``<dynamics>``); the rotor armature stays, the file's own or the
  description's ``armature`` on every hinge;
* refused, naming the element: equality constraints (welds, couplings: the robot must stand on
  its own), tendons, joints other than hinges (and the root's free joint), hinges without a range.

The controller's Pinocchio model is built from the same reduced robot, written out by MuJoCo
(``MjSpec.to_xml`` with the compiled inertias, ``saveinertial``: Pinocchio then needs neither the
meshes nor MuJoCo's inertia-from-geometry rules) and read with ``pin.buildModelFromMJCF``; so
mass matrix, bias forces and centre of mass agree (``tests/test_mjcf_robot.py``).
"""

from __future__ import annotations

import os
import tempfile
from functools import lru_cache
from pathlib import Path

import mujoco
import numpy as np
import pinocchio as pin
from lxml import etree

from wbosc.controller.description_yaml import RobotDescriptionError

#: Gravity of every plant and model (m/s²); an MJCF file's ``<option gravity>`` is replaced.
GRAVITY = (0.0, 0.0, -9.81)
#: Elements of the written robot that Pinocchio's kinematic and dynamic model does not need.
_NOT_FOR_PINOCCHIO = ("asset", "geom", "contact", "default")


def _read(path: Path, where: str) -> mujoco.MjSpec:
    try:
        return mujoco.MjSpec.from_file(str(path))
    except ValueError as exc:  # MuJoCo's parser: the message names the element and its line
        raise RobotDescriptionError(f"{where}: MuJoCo cannot read {path}: {exc}") from exc


def mjcf_body_names(path: Path, where: str) -> set[str]:
    """Names of the MJCF file's bodies (what contacts, frames and collision boxes attach to)."""
    spec = _read(path, where)
    return {body.name for body in spec.bodies if body.name and body.name != spec.worldbody.name}


def _in_subtree(body: mujoco.MjsBody, root: mujoco.MjsBody) -> bool:
    while body is not None and body.name != root.name:
        body = body.parent
    return body is not None


def robot_spec(robot_file: Path, root_body: str, armature: float | None, where: str) -> mujoco.MjSpec:
    """The MJCF robot reduced as the module says (``where``: the description, for messages)."""
    spec = _read(robot_file, where)
    root = spec.body(root_body)
    if root is None:
        raise RobotDescriptionError(f"{where}: root_body '{root_body}' is not a body of {robot_file}")
    if root.parent.name != spec.worldbody.name:
        raise RobotDescriptionError(f"{where}: root_body '{root_body}' must be a child of the world body "
                                    f"(it is inside '{root.parent.name}')")
    for kind, elements in (("equality constraint", spec.equalities), ("tendon", spec.tendons)):
        if elements:
            element = elements[0]
            raise RobotDescriptionError(
                f"{where}: {robot_file}: {kind} '{element.name or '(unnamed)'}' is not supported: the robot stands "
                "on its joint torques alone (no welds, couplings or tendons); remove it from the file")
    try:
        model = spec.compile()  # effort limits and joint limits as MuJoCo resolves them (defaults, autolimits)
    except ValueError as exc:
        raise RobotDescriptionError(f"{where}: MuJoCo cannot compile {robot_file}: {exc}") from exc
    efforts = _effort_limits(model, robot_file, root_body, where)

    for element in [*spec.actuators, *spec.sensors, *spec.keys, *spec.pairs, *spec.excludes]:
        spec.delete(element)
    world = spec.worldbody
    for element in [*world.geoms, *world.sites, *world.lights, *world.cameras]:
        spec.delete(element)
    for body in [body for body in world.bodies if body.name != root_body]:
        spec.delete(body)
    spec.option.gravity = GRAVITY
    free = [joint for joint in root.joints if joint.type == mujoco.mjtJoint.mjJNT_FREE]
    if not free:
        if len(root.joints):
            raise RobotDescriptionError(f"{where}: root_body '{root_body}' has joints of its own: it needs a free "
                                        "joint or none (one is added)")
        root.add_freejoint(name=f"{root_body}_freejoint")
    for joint in spec.joints:
        if joint.type == mujoco.mjtJoint.mjJNT_FREE:
            continue
        joint.actfrclimited = mujoco.mjtLimited.mjLIMITED_TRUE
        joint.actfrcrange = [-efforts[joint.name], efforts[joint.name]]
        joint.damping = np.zeros_like(joint.damping)
        joint.frictionloss = 0.0
        joint.stiffness = np.zeros_like(joint.stiffness)
        joint.actgravcomp = False
        if armature is not None:
            joint.armature = armature
    for body in spec.bodies:
        body.gravcomp = 0.0
    return spec


def _effort_limits(model: mujoco.MjModel, robot_file: Path, root_body: str, where: str) -> dict[str, float]:
    """Each hinge's effort limit (N m): its ``actuatorfrcrange``, else its actuator's force range
    (``forcerange``, or a motor's ``ctrlrange`` times its gear). Refuses joints other than hinges
    and hinges without a range or an effort limit, naming them."""
    root = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, root_body)
    efforts = {}
    for j in range(model.njnt):
        if model.body_rootid[model.jnt_bodyid[j]] != root:
            continue
        name = model.joint(j).name
        kind = model.jnt_type[j]
        if kind == mujoco.mjtJoint.mjJNT_FREE and model.jnt_bodyid[j] == root:
            continue
        if kind != mujoco.mjtJoint.mjJNT_HINGE:
            raise RobotDescriptionError(f"{where}: {robot_file}: joint '{name}' is a "
                                        f"{mujoco.mjtJoint(kind).name[6:].lower()} "
                                        "joint: only hinges are supported (and the root's free joint)")
        if not model.jnt_limited[j]:
            raise RobotDescriptionError(f"{where}: {robot_file}: joint '{name}' has no range: give it one "
                                        "(range=\"lower upper\"), the controller keeps joints within their limits")
        effort = float(np.max(np.abs(model.jnt_actfrcrange[j]))) if model.jnt_actfrclimited[j] else 0.0
        for a in range(model.nu):
            if effort > 0:
                break
            if model.actuator_trntype[a] != mujoco.mjtTrn.mjTRN_JOINT or model.actuator_trnid[a, 0] != j:
                continue
            gear = abs(float(model.actuator_gear[a, 0]))
            if model.actuator_forcelimited[a]:
                effort = float(np.max(np.abs(model.actuator_forcerange[a])))
            elif model.actuator_ctrllimited[a] and model.actuator_biastype[a] == mujoco.mjtBias.mjBIAS_NONE:
                effort = gear * float(np.max(np.abs(model.actuator_ctrlrange[a])))
        if not effort > 0:
            raise RobotDescriptionError(
                f"{where}: {robot_file}: joint '{name}' has no effort limit: give it actuatorfrcrange=\"-e e\" (N m), "
                "or a motor actuator with a ctrlrange")
        efforts[name] = effort
    return efforts


def pinocchio_text(spec: mujoco.MjSpec) -> str:
    """The reduced robot as MJCF for Pinocchio: written by MuJoCo with every body's compiled
    inertia (``saveinertial``), without the assets, geoms and defaults it does not need."""
    spec.compiler.saveinertial = True
    try:
        spec.compile()
    except ValueError as exc:
        raise RobotDescriptionError(f"MuJoCo cannot compile the robot: {exc}") from exc
    root = etree.fromstring(spec.to_xml().encode())
    for element in root.xpath(" | ".join(f"//{tag}" for tag in _NOT_FOR_PINOCCHIO)):
        element.getparent().remove(element)
    for element in root.xpath("//*[@class or @childclass]"):  # the defaults they name are gone
        element.attrib.pop("class", None)
        element.attrib.pop("childclass", None)
    return etree.tostring(root, encoding="unicode")


@lru_cache(maxsize=8)
def _pinocchio_model(robot_file: str, modified: int, root_body: str, armature: float | None) -> pin.Model:
    spec = robot_spec(Path(robot_file), root_body, armature, robot_file)
    text = pinocchio_text(spec)
    handle, path = tempfile.mkstemp(suffix=".xml", prefix="wbosc-mjcf-")
    try:
        with os.fdopen(handle, "w", encoding="utf-8") as stream:
            stream.write(text)
        try:
            model = pin.buildModelFromMJCF(path)
        except (RuntimeError, ValueError) as exc:
            raise RobotDescriptionError(f"{robot_file}: Pinocchio cannot read the robot: {exc}") from exc
    finally:
        os.unlink(path)
    if model.nq != model.nv + 1 or model.joints[1].shortname() != "JointModelFreeFlyer":
        raise RobotDescriptionError(f"{robot_file}: Pinocchio's model of the robot is not a free-flyer with hinges")
    model.gravity = pin.Motion(np.array(GRAVITY), np.zeros(3))
    return model


def mjcf_pinocchio_model(robot_file: Path, root_body: str, armature: float | None) -> pin.Model:
    """A fresh copy of the Pinocchio model of an MJCF robot (cached by file and modification time)."""
    return pin.Model(_pinocchio_model(str(robot_file), robot_file.stat().st_mtime_ns, root_body, armature))
