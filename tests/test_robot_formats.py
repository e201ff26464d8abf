"""Robots as xacro files and as MJCF files, next to the URDFs.

xacro: the small biped of ``urdf_samples`` written as a xacro file (a macro per leg from an
included file, a property, an argument the description sets), expanded with the xacro package.
MJCF: the G1 written out by MuJoCo itself (``MjSpec.to_xml`` of its URDF import, as a MuJoCo user
would have it: a free joint, one motor per hinge, joint damping, a floor and a light of its own);
the plant and the Pinocchio model built from it agree (mass matrix, bias forces, CoM to 1e-10)
and the G1 stands and reaches on it.
"""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np
import pytest
from urdf_samples import LEG, reach_skill, run_reach, write_biped

from wbosc.controller.model_agreement import dynamics_disagreement
from wbosc.controller.mujoco_plant import MujocoPlant
from wbosc.controller.robot_description import ROBOTS_DIR, RobotDescriptionError, load_robot
from wbosc.controller.robot_model import RobotModel

LEG_MACRO = """<?xml version="1.0"?>
<robot xmlns:xacro="http://www.ros.org/wiki/xacro">
  <xacro:macro name="leg" params="side y">{leg}
  </xacro:macro>
</robot>
""".format(leg=LEG.format(side="${side}", y="${y}").replace('size="0.16 0.07 0.02"', 'size="${foot_length} 0.07 0.02"'))

XACRO = """<?xml version="1.0"?>
<robot name="biped" xmlns:xacro="http://www.ros.org/wiki/xacro">
  <xacro:arg name="foot_length" default="0.16"/>
  <xacro:property name="foot_length" value="$(arg foot_length)"/>
  <xacro:property name="body_mass" value="6.0"/>
  <xacro:include filename="macros/leg.xacro"/>
  <link name="base">
    <inertial><mass value="${body_mass}"/><inertia ixx="0.04" ixy="0" ixz="0" iyy="0.04" iyz="0" izz="0.04"/></inertial>
    <visual><geometry><mesh filename="meshes/base.stl"/></geometry></visual>
    <collision><geometry><box size="0.2 0.25 0.2"/></geometry></collision>
  </link>
  <xacro:leg side="left" y="0.08"/>
  <xacro:leg side="right" y="-0.08"/>
  <gazebo><plugin filename="libgazebo_ros2_control.so" name="control"/></gazebo>
</robot>
"""


def write_xacro_biped(folder: Path, args: str) -> Path:
    (folder / "macros").mkdir(parents=True)
    (folder / "macros" / "leg.xacro").write_text(LEG_MACRO)
    description = write_biped(folder, XACRO, name="biped.urdf.xacro")
    text = description.read_text().replace("urdf: biped.urdf.xacro", f"urdf: {{path: biped.urdf.xacro, args: {args}}}")
    description.write_text(text)
    return description


def test_a_xacro_robot_expands_with_its_arguments_and_loads(tmp_path: Path) -> None:
    robot = load_robot(write_xacro_biped(tmp_path, "{foot_length: 0.2}"))
    assert robot.robot_file == tmp_path / "biped.urdf.xacro"
    assert robot.urdf.path.suffix == ".urdf" and robot.urdf.path.is_file()  # the expansion, where messages point
    assert set(robot.urdf.joints) == {"left_hip", "left_ankle", "right_hip", "right_ankle"}
    assert robot.urdf.meshes[0][0] == "meshes/base.stl"  # relative to the xacro file's folder
    plant = MujocoPlant(robot)
    foot = mujoco.mj_name2id(plant.model, mujoco.mjtObj.mjOBJ_BODY, "left_foot")
    sizes = [plant.model.geom_size[g] for g in range(plant.model.ngeom) if plant.model.geom_bodyid[g] == foot]
    assert [2 * s[0] for s in sizes] == [pytest.approx(0.2)]  # the argument's foot length
    model = RobotModel(robot)
    assert model.total_mass == pytest.approx(9.0)
    assert dynamics_disagreement(plant, model).largest() < 1e-10


def test_a_xacro_error_names_the_file_and_the_argument(tmp_path: Path) -> None:
    description = write_xacro_biped(tmp_path, "{foot_length: 0.2}")
    (tmp_path / "biped.urdf.xacro").write_text(XACRO.replace("$(arg foot_length)", "$(arg foot_lenght)"))
    with pytest.raises(RobotDescriptionError, match=r"biped\.urdf\.xacro: xacro cannot expand it: .*foot_lenght"):
        load_robot(description)
    args_on_a_urdf = tmp_path / "urdf_args.yaml"
    (tmp_path / "plain.urdf").write_text("<robot name='r'><link name='base'/></robot>")
    args_on_a_urdf.write_text(description.read_text().replace("path: biped.urdf.xacro", "path: plain.urdf"))
    with pytest.raises(RobotDescriptionError, match=r"urdf_args\.yaml:2:\d+: urdf\.args: arguments are for xacro"):
        load_robot(args_on_a_urdf)


# -- MJCF ---------------------------------------------------------------------------------------
def g1_as_mujoco_writes_it() -> str:
    """The G1 compiled from its URDF by MuJoCo and written back as MJCF, as a MuJoCo user has it:
    free joint, motors (effort limits as their control ranges, none on the joints), joint damping,
    its own floor and light (links joined by fixed joints kept as bodies)."""
    g1 = load_robot("g1")
    spec = mujoco.MjSpec.from_string(g1.urdf_text(mujoco_compiler={"strippath": "false", "fusestatic": "false"}))
    spec.body("pelvis").add_freejoint(name="floating_base")
    for joint in spec.joints:
        if joint.type == mujoco.mjtJoint.mjJNT_HINGE:
            effort = float(joint.actfrcrange[1])
            joint.actfrclimited = mujoco.mjtLimited.mjLIMITED_FALSE
            joint.damping = [0.5, 0.0, 0.0]
            spec.add_actuator(name=f"{joint.name}_motor", target=joint.name, trntype=mujoco.mjtTrn.mjTRN_JOINT,
                              ctrllimited=mujoco.mjtLimited.mjLIMITED_TRUE, ctrlrange=[-effort, effort])
    spec.worldbody.add_geom(name="ground", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[5, 5, 0.1])
    spec.worldbody.add_light(pos=[0, 0, 3])
    spec.compile()
    return spec.to_xml()


@pytest.fixture(scope="module")
def g1_mjcf(tmp_path_factory) -> Path:
    """g1.xml as MuJoCo wrote it and g1_mjcf.yaml: g1.yaml with ``mjcf: g1.xml`` for its URDF."""
    folder = tmp_path_factory.mktemp("mjcf")
    (folder / "g1.xml").write_text(g1_as_mujoco_writes_it())
    text = (ROBOTS_DIR / "g1.yaml").read_text()
    start, end = text.index("urdf:\n"), text.index("root_body:")
    (folder / "g1_mjcf.yaml").write_text(text[:start] + "mjcf: g1.xml\n" + text[end:])
    return folder / "g1_mjcf.yaml"


def test_the_g1_from_mjcf_matches_its_urdf_and_plant_and_model_agree(g1_mjcf: Path) -> None:
    robot = load_robot(g1_mjcf)
    assert robot.is_mjcf and robot.urdf is None
    plant, model = MujocoPlant(robot), RobotModel(robot)
    urdf_model = RobotModel(load_robot("g1"))
    assert model.joint_names == urdf_model.joint_names == plant.joint_names
    assert np.array_equal(model.effort_limits, urdf_model.effort_limits)
    assert np.array_equal(plant.effort_limit, urdf_model.effort_limits)  # from the motors' control ranges
    assert np.allclose(model.lower_limits, urdf_model.lower_limits) and np.allclose(model.upper_limits,
                                                                                    urdf_model.upper_limits)
    assert model.total_mass == pytest.approx(urdf_model.total_mass, abs=1e-5)  # MuJoCo writes 6 digits
    m = plant.model
    assert m.nu == 29 and [m.actuator(a).name for a in range(m.nu)] == [m.joint(j).name for j in range(1, 30)]
    assert m.dof_damping.max() == 0.0 and np.all(m.dof_armature[6:] == 0.01)
    assert "ground" not in [m.geom(g).name for g in range(m.ngeom)]  # the plant's floor only
    assert dynamics_disagreement(plant, model).largest() < 1e-10


def test_the_g1_from_mjcf_stands_and_reaches(g1_mjcf: Path) -> None:
    skill = g1_mjcf.parent / "reach.yaml"
    skill.write_text(reach_skill("g1_mjcf.yaml"))
    runner, moved = run_reach(skill)
    assert not runner.fallen and runner.task("hand").error_norm < 0.02
    assert moved[0] == pytest.approx(0.1, abs=0.02) and moved[2] == pytest.approx(0.1, abs=0.02)


@pytest.mark.parametrize(("change", "says"), [
    (lambda xml: xml.replace("</worldbody>", "</worldbody>\n  <equality><weld body1='pelvis'/></equality>"),
     "equality constraint '(unnamed)' is not supported"),
    (lambda xml: xml.replace('name="left_knee_joint" range="-0.087267 2.8798"', 'name="left_knee_joint"'),
     "joint 'left_knee_joint' has no range"),
    (lambda xml: xml.replace('ctrlrange="-139 139" ctrllimited="true"', 'ctrlrange="-139 139" ctrllimited="false"', 1),
     "joint 'left_hip_roll_joint' has no effort limit"),
], ids=["a weld", "a hinge without a range", "a motor without a control range"])
def test_what_the_plant_cannot_take_from_an_mjcf_is_refused_naming_it(g1_mjcf: Path, tmp_path: Path, change,
                                                                      says: str) -> None:
    xml = (g1_mjcf.parent / "g1.xml").read_text()
    changed = change(xml)
    assert changed != xml
    (tmp_path / "g1.xml").write_text(changed)
    (tmp_path / "g1.yaml").write_text(g1_mjcf.read_text())
    with pytest.raises(RobotDescriptionError, match=str(tmp_path / "g1.yaml")) as refused:
        MujocoPlant(load_robot(tmp_path / "g1.yaml"))
    assert says in str(refused.value), str(refused.value)
