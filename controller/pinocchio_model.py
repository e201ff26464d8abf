"""Build the Pinocchio model the controller reasons with, from a robot description.

The model is a free-flyer (Definition 1: 6 unactuated base DOFs plus n actuated joints), with the
description's named frames added as operational frames and the same rotor armature the plant
uses, so that the model-based torques match the simulated dynamics exactly. A URDF robot's model
is read from the very URDF text the plant compiles; an MJCF robot's from the reduced robot the
plant is built from (:mod:`wbosc.controller.mjcf_robot`).
"""

from __future__ import annotations

from functools import lru_cache

import pinocchio as pin

from wbosc.controller.robot_description import RobotDescription, RobotDescriptionError


def body_frame_id(model: pin.Model, body: str) -> int:
    """Frame id of a URDF link (a BODY frame in Pinocchio)."""
    if not model.existFrame(body):
        raise RobotDescriptionError(f"body '{body}' is not a link of the robot model")
    return model.getFrameId(body)


@lru_cache(maxsize=16)
def _urdf_joint_names(urdf_text: str) -> tuple[str, ...]:
    return tuple(pin.buildModelFromXML(urdf_text).names[1:])


def model_joint_names(robot: RobotDescription) -> tuple[str, ...]:
    """The actuated joints in the controller model's order (Pinocchio's depth-first traversal of
    the robot's tree), what ``q[7:]``, ``v[6:]`` and the torques follow everywhere."""
    if robot.is_mjcf:
        return tuple(_mjcf_model(robot).names[2:])
    # the kinematic tree needs no meshes: the text with its mesh references as written
    return _urdf_joint_names(robot.urdf_document().robot_text(mimic=robot.mimic_joints))


def _mjcf_model(robot: RobotDescription) -> pin.Model:
    from wbosc.controller.mjcf_robot import mjcf_pinocchio_model  # noqa: PLC0415 (MuJoCo: MJCF robots only)

    return mjcf_pinocchio_model(robot.robot_file, robot.root_body, robot.armature)


def build_pinocchio_model(robot: RobotDescription) -> pin.Model:
    """Free-flyer Pinocchio model with armature and the description's operational frames.

    Named frames are added as ``OP_FRAME``s called after their description key (``right_hand``,
    ``head``, ...); contact surfaces get one frame each at their nominal CoP, oriented as the
    description says (z along a flat contact's inward normal), called ``contact:<name>``.
    """
    if robot.is_mjcf:  # the plant's reduced MJCF robot, as MuJoCo writes it
        model = _mjcf_model(robot)
    else:
        model = pin.buildModelFromXML(robot.urdf_text(), pin.JointModelFreeFlyer())  # the plant's URDF too
        if model.nq != model.nv + 1:
            raise RobotDescriptionError(f"{robot.robot_file}: continuous (unbounded) joints are not supported; "
                                        "give them limits in the URDF")
        model.armature[6:] = robot.armature or 0.0

    def add_frame(name: str, body: str, placement: pin.SE3) -> None:
        parent = model.frames[body_frame_id(model, body)]
        model.addFrame(
            pin.Frame(
                name,
                parent.parentJoint,
                parent.placement * placement,
                pin.FrameType.OP_FRAME,
            )
        )

    for frame in robot.frames.values():
        if model.existFrame(frame.name):
            if frame.name != frame.body:
                raise RobotDescriptionError(
                    f"{robot.source}: frames.{frame.name}: name clashes with a link of the URDF"
                )
            continue
        add_frame(frame.name, frame.body, pin.SE3(frame.rotation, frame.position))
    for contact in robot.contacts.values():
        add_frame(f"contact:{contact.name}", contact.body, pin.SE3(contact.rotation, contact.center))
    return model
