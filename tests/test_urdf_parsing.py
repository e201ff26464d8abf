"""URDFs as users have them, read with an XML parser (controller/urdf_file.py).

Small URDFs written here carry what real robot files carry around their links and joints:
Gazebo plugins (``<plugin filename="lib...so">``, which a ``filename=`` regular expression took
for a mesh), XML comments holding old elements, ``<transmission>`` and ``<ros2_control>`` blocks,
vendor tags, mimic joints. Each must be ignored (or, for mimic joints, refused naming the joint,
or handled as the description says) and the robot built in MuJoCo and Pinocchio alike. Then the
same on example-robot-data's Talos URDF, which carries Gazebo plugins in tags and comments.
"""

from __future__ import annotations

import pickle
import re
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from urdf_samples import biped_urdf, write_biped

from wbosc.controller.model_agreement import dynamics_disagreement
from wbosc.controller.mujoco_plant import MujocoPlant
from wbosc.controller.robot_description import RobotDescriptionError, load_robot
from wbosc.controller.robot_model import RobotModel

GAZEBO = """
  <gazebo reference="base">
    <sensor type="depth" name="camera"><plugin filename="libgazebo_ros_openni_kinect.so" name="kinect"/></sensor>
  </gazebo>
  <gazebo><plugin filename="libgazebo_ros2_control.so" name="gazebo_ros2_control"><parameters>c.yaml</parameters></plugin></gazebo>"""  # noqa: E501 (URDF fixture written verbatim)
COMMENT = """
  <!-- an old foot, kept as a comment:
  <link name="old_foot"><visual><geometry><mesh filename="package://gone/old_foot.dae"/></geometry></visual></link>
  <gazebo><plugin filename="libold.so"/></gazebo> -->"""
TRANSMISSION = """
  <transmission name="left_hip_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="left_hip"><hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface></joint>
    <actuator name="left_hip_motor"><mechanicalReduction>100</mechanicalReduction></actuator>
  </transmission>"""
ROS2_CONTROL = """
  <ros2_control name="biped_system" type="system">
    <hardware><plugin>mock_components/GenericSystem</plugin><param name="calibration_file">x.yaml</param></hardware>
    <joint name="left_hip"><command_interface name="effort"/><state_interface name="position"/></joint>
  </ros2_control>"""
VENDOR = """
  <vendor:calibration xmlns:vendor="http://example.com/vendor" filename="factory.cal"/>
  <sensor_suite filename="sensors.so"><camera filename="cam.so"/></sensor_suite>"""

CASES = {"gazebo plugins": GAZEBO, "comments": COMMENT, "transmissions": TRANSMISSION,
         "ros2_control": ROS2_CONTROL, "unknown tags": VENDOR}


@pytest.mark.parametrize("extra", CASES.values(), ids=list(CASES))
def test_only_link_geometry_meshes_count_and_the_robot_builds(tmp_path: Path, extra: str) -> None:
    """The block may hold ``filename=`` attributes that are not meshes (a regular expression found
    them); the parser sees only the base's visual mesh, the text MuJoCo and Pinocchio read has
    no trace of the block, and plant and model agree on the robot's dynamics."""
    text = biped_urdf(extra=extra)
    assert len(re.findall(r'filename\s*=\s*"([^"]*)"', text)) == 1 + extra.count("filename=")  # the old scan's "meshes"
    robot = load_robot(write_biped(tmp_path, text))
    line = text.splitlines().index('    <visual><geometry><mesh filename="meshes/base.stl"/></geometry></visual>') + 1
    assert robot.urdf.meshes == [("meshes/base.stl", line)]
    built = robot.urdf_text()
    assert built.count("filename=") == 1 and str(tmp_path / "meshes" / "base.stl") in built
    for word in ("gazebo", "transmission", "ros2_control", "vendor", "sensor_suite", "old_foot", "<!--"):
        assert word not in built
    assert pickle.loads(pickle.dumps(robot)).urdf_text() == built  # a description crosses processes
    plant = MujocoPlant(robot)
    model = RobotModel(robot)
    assert plant.joint_names == model.joint_names == ["left_hip", "left_ankle", "right_hip", "right_ankle"]
    assert model.total_mass == pytest.approx(9.0)
    assert dynamics_disagreement(plant, model).largest() < 1e-10


MIMIC = """
  <joint name="{side}_toe_joint" type="revolute">
    <parent link="{side}_foot"/>
    <child link="{side}_toe"/>
    <origin xyz="0.1 0 -0.01" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.5" upper="0.5" effort="5" velocity="10"/>
    <mimic joint="{side}_ankle" multiplier="-1.0" offset="0.2"/>
  </joint>
  <link name="{side}_toe">
    <inertial><origin xyz="0.02 0 0"/><mass value="0.1"/><inertia ixx="1e-5" ixy="0" ixz="0" iyy="1e-5" iyz="0" izz="1e-5"/></inertial>
  </link>"""  # noqa: E501 (URDF fixture written verbatim)


def test_a_mimic_joint_is_refused_naming_it_at_its_line(tmp_path: Path) -> None:
    text = biped_urdf(leg_extra=MIMIC)
    urdf = tmp_path / "biped.urdf"
    line = text.splitlines().index('  <joint name="left_toe_joint" type="revolute">') + 1
    with pytest.raises(RobotDescriptionError) as refused:
        load_robot(write_biped(tmp_path, text))
    message = str(refused.value)
    assert message.startswith(f"{urdf}:{line}:3: joint 'left_toe_joint' mimics 'left_ankle'"), message
    assert "mimic_joints: fixed" in message and "mimic_joints: independent" in message


def test_mimic_joints_fixed_or_independent_as_the_description_says(tmp_path: Path) -> None:
    """``fixed``: the toe is locked where the ankle's zero puts it (the mimic offset, 0.2 rad about
    y), which is where the ``independent`` model has it with the toe joint at 0.2; both build in
    MuJoCo and Pinocchio alike."""
    text = biped_urdf(leg_extra=MIMIC)
    robots = {}
    for policy in ("fixed", "independent"):
        folder = tmp_path / policy
        folder.mkdir()
        robots[policy] = load_robot(write_biped(folder, text, more=f"mimic_joints: {policy}\n"))
    fixed, independent = (RobotModel(robots[p]) for p in ("fixed", "independent"))
    assert fixed.joint_names == ["left_hip", "left_ankle", "right_hip", "right_ankle"]
    assert independent.joint_names == ["left_hip", "left_ankle", "left_toe_joint", "right_hip", "right_ankle",
                                       "right_toe_joint"]
    q_fixed = pin.neutral(fixed.model)
    q_independent = pin.neutral(independent.model)
    q_independent[7 + independent.joint_index("left_toe_joint")] = 0.2
    fixed.update(q_fixed, np.zeros(fixed.nv))
    independent.update(q_independent, np.zeros(independent.nv))
    toe_fixed, toe_independent = fixed.frame_placement("left_toe"), independent.frame_placement("left_toe")
    assert np.allclose(toe_fixed.rotation, toe_independent.rotation, atol=1e-12)
    assert np.allclose(toe_fixed.translation, toe_independent.translation, atol=1e-12)
    assert not np.allclose(toe_fixed.rotation, np.eye(3))
    assert fixed.total_mass == pytest.approx(independent.total_mass)
    for policy, model in (("fixed", fixed), ("independent", independent)):
        assert dynamics_disagreement(MujocoPlant(robots[policy]), model).largest() < 1e-10, policy


@pytest.mark.parametrize(("broken", "where", "says"), [
    ('<link name="base">', '<link name="base"', "not a readable URDF"),
    ('<limit lower="-1.0" upper="1.0"', '<limit lower="-1.0" upper="one"', 'upper="one" is not a number'),
    ('<child link="left_leg"/>', '<child link="left_lg"/>', "child link 'left_lg' is not a link of the URDF"),
], ids=["broken XML", "a word for a number", "a joint to a missing link"])
def test_a_broken_urdf_is_refused_at_file_line_col(tmp_path: Path, broken: str, where: str, says: str) -> None:
    text = biped_urdf()
    if broken == '<link name="base">':
        text = text.replace(broken, '<link name="base"', 1)  # an unclosed tag
    else:
        text = text.replace(broken, where, 1)
    line = next(number for number, content in enumerate(text.splitlines(), 1) if where in content)
    with pytest.raises(RobotDescriptionError, match=re.escape(f"{tmp_path / 'biped.urdf'}:")) as refused:
        load_robot(write_biped(tmp_path, text))
    message = str(refused.value)
    assert says in message, message
    assert re.match(rf"{re.escape(str(tmp_path / 'biped.urdf'))}:({line}|{line + 1}):\d+: ", message), message
