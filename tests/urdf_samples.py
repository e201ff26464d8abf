"""Robot files written by tests: a small two-legged robot's URDF and description, and a skill that
stands and reaches on any robot.

The biped: a 6 kg box body (``base``) on two legs, each a hip hinge about y and a flat foot box
(``left_foot``, ``right_foot``), a visual STL mesh on the body. Tests add to the URDF what real
files carry (Gazebo plugins, comments, transmissions, ros2_control, mimic joints) through
``extra`` and ``leg_extra``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import trimesh

from wbosc.behaviors.format.loader import load_skill
from wbosc.behaviors.runtime.runner import BehaviorRunner

REACH_SKILL = """\
name: {name}
robot: {robot}
initial_state: stand
terminal: [stand]
states:
  stand:
    contacts: [left_foot, right_foot]
    tasks:
      - {{name: com, type: com, kp: 400.0}}
      - {{name: pelvis, type: orientation, frame: pelvis, goal: [0, 0, 0], kp: 400.0}}
      - {{name: hand, type: position, frame: right_hand, goal: {{ramp: {{to: {{frame: right_hand, offset: [0.1, 0, 0.1]}}, duration: 0.5}}}}}}
    posture: {{goal: home, kp: 50.0}}
"""  # noqa: E501 (YAML fixture written verbatim)


def reach_skill(robot: str, name: str = "user_reach") -> str:
    """A skill on ``robot`` that stands on both feet and moves the right hand 10 cm forward and up."""
    return REACH_SKILL.format(name=name, robot=robot)


def run_reach(skill: Path, ticks: int = 800) -> tuple[BehaviorRunner, np.ndarray]:
    """Run a :func:`reach_skill` for ``ticks``; the runner and how far the hand frame moved, as
    MuJoCo has it (its link's pose in the plant)."""
    runner = BehaviorRunner(load_skill(skill))
    hand = runner.plant.robot.frames["right_hand"]

    def hand_in_mujoco() -> np.ndarray:
        position, rotation = runner.plant.link_pose(hand.body)
        return position + rotation @ hand.position

    start = hand_in_mujoco()
    for _ in range(ticks):
        runner.tick()
    return runner, hand_in_mujoco() - start

LEG = """
  <joint name="{side}_hip" type="revolute">
    <parent link="base"/>
    <child link="{side}_leg"/>
    <origin xyz="0 {y} -0.1" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.0" upper="1.0" effort="80" velocity="10"/>
  </joint>
  <link name="{side}_leg">
    <inertial><origin xyz="0 0 -0.15"/><mass value="1.0"/><inertia ixx="0.008" ixy="0" ixz="0" iyy="0.008" iyz="0" izz="0.001"/></inertial>
    <collision><origin xyz="0 0 -0.15"/><geometry><box size="0.05 0.05 0.25"/></geometry></collision>
  </link>
  <joint name="{side}_ankle" type="revolute">
    <parent link="{side}_leg"/>
    <child link="{side}_foot"/>
    <origin xyz="0 0 -0.3"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.8" upper="0.8" effort="40" velocity="10"/>
  </joint>
  <link name="{side}_foot">
    <inertial><origin xyz="0.02 0 -0.01"/><mass value="0.5"/><inertia ixx="0.0002" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/></inertial>
    <collision><origin xyz="0.02 0 -0.01"/><geometry><box size="0.16 0.07 0.02"/></geometry></collision>
  </link>"""  # noqa: E501 (URDF fixture written verbatim)

URDF = """<?xml version="1.0"?>
<robot name="biped">
  <link name="base">
    <inertial><mass value="6.0"/><inertia ixx="0.04" ixy="0" ixz="0" iyy="0.04" iyz="0" izz="0.04"/></inertial>
    <visual><geometry><mesh filename="meshes/base.stl"/></geometry></visual>
    <collision><geometry><box size="0.2 0.25 0.2"/></geometry></collision>
  </link>{legs}{extra}
</robot>
"""

DESCRIPTION = """\
name: biped
{robot_key}: {robot_file}
root_body: base
armature: 0.01
contacts:
  left_foot: {{body: left_foot, type: flat, center: [0.02, 0.0, -0.02], size: [0.16, 0.07]}}
  right_foot: {{body: right_foot, type: flat, center: [0.02, 0.0, -0.02], size: [0.16, 0.07]}}
frames:
  pelvis: {{body: base}}
  left_foot: {{body: left_foot, position: [0.02, 0.0, -0.02]}}
  right_foot: {{body: right_foot, position: [0.02, 0.0, -0.02]}}
{more}"""


def biped_urdf(extra: str = "", leg_extra: str = "") -> str:
    """The biped's URDF with ``extra`` before ``</robot>`` and ``leg_extra`` after each leg
    (``{side}`` in it is ``left`` or ``right``)."""
    legs = "".join(LEG.format(side=side, y=y) + leg_extra.format(side=side)
                   for side, y in (("left", 0.08), ("right", -0.08)))
    return URDF.format(legs=legs, extra=extra)


def write_biped(folder: Path, urdf: str, more: str = "", name: str = "biped.urdf", robot_key: str = "urdf") -> Path:
    """``folder/name`` holding ``urdf``, its mesh, and ``folder/biped.yaml`` naming it; returns the YAML."""
    (folder / "meshes").mkdir(parents=True, exist_ok=True)
    trimesh.creation.box(extents=(0.2, 0.25, 0.2)).export(folder / "meshes" / "base.stl")
    (folder / name).write_text(urdf)
    description = folder / "biped.yaml"
    description.write_text(DESCRIPTION.format(robot_key=robot_key, robot_file=name, more=more))
    return description
