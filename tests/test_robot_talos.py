"""Talos from example-robot-data, shipped as controller/robots/talos.yaml with no code of its own.

Its URDF is a robot file as they come: Gazebo blocks with sensor plugins (also inside comments),
transmissions, a leftover ``<mimic>`` on fixed finger joints. The stand and reach skills
(yaml_skills/talos_*.yaml) run headless in tests/test_behavior_headless.py with every shipped
skill; here: the URDF reading, plant and model agreement, and the feet touching through their sole
boxes only (for the iCub too: the foot meshes live on the links the sole frames are fused into).
"""

from __future__ import annotations

import re

import mujoco
import numpy as np
import pytest
from urdf_samples import reach_skill, run_reach

from wbosc.controller.model_agreement import dynamics_disagreement
from wbosc.controller.mujoco_plant import MujocoPlant
from wbosc.controller.robot_description import load_robot
from wbosc.controller.robot_model import RobotModel
from wbosc.controller.urdf_file import UrdfDocument


def test_talos_urdf_with_its_gazebo_plugins() -> None:
    """Plugin filenames in Gazebo tags and in comments (a ``filename=`` scan took
    ``libgazebo_ros_openni_kinect.so`` for a mesh); the parser's meshes are the links' visual and
    collision meshes, every one a file that exists."""
    talos = load_robot("talos")
    raw = talos.urdf_path.read_text()
    assert 'filename="libgazebo_ros_openni_kinect.so"' in raw and "<!--" in raw and "<transmission" in raw
    document = UrdfDocument.read(talos.urdf_path)
    names = [name for name, _ in document.meshes]
    assert names and not any(name.endswith(".so") for name in names)
    assert len(names) == re.sub(r"<!--.*?-->", "", raw, flags=re.S).count("<mesh ")
    assert all(talos.mesh_path(name).is_file() for name in names)
    assert "<mimic" in raw and not any(joint.mimic for joint in document.joints.values())  # on fixed joints only


def test_talos_plant_and_model_agree() -> None:
    robot = load_robot("talos")
    plant, model = MujocoPlant(robot), RobotModel(robot)
    assert plant.joint_names == model.joint_names and len(model.joint_names) == 32
    assert plant.model.neq == 0  # no equality constraint from the fingers' leftover <mimic>
    assert model.total_mass == pytest.approx(90.27, abs=0.01)
    assert dynamics_disagreement(plant, model).largest() < 1e-10


@pytest.mark.parametrize("name", ["talos", "icub"])
def test_the_feet_touch_the_floor_through_their_sole_boxes_only(name: str) -> None:
    """The sole frames (``left_sole_link``, ``l_sole``) are fused into the ankle links that carry
    the foot meshes: ``sole_box`` removes the collision geometry of that whole rigid body, so at
    home each foot touches at its sole rectangle's four corners."""
    plant = MujocoPlant(load_robot(name))
    plant.reset()
    plant.step(np.zeros(len(plant.joint_names)))
    data, model = plant.data, plant.model
    touching = {model.geom(g).name for c in range(data.ncon) for g in (data.contact.geom1[c], data.contact.geom2[c])}
    assert touching == {"floor", "left_foot_sole_box", "right_foot_sole_box"}
    assert data.ncon == 8
    for contact in plant.robot.contacts.values():
        body = plant.link_body(contact.body)[0]
        collision = [g for g in range(model.ngeom) if model.geom_bodyid[g] == body and model.geom_contype[g]]
        assert [model.geom(g).name for g in collision] == [f"{contact.name}_sole_box"]
        assert any(model.geom_bodyid[g] == body and model.geom_type[g] == mujoco.mjtGeom.mjGEOM_MESH
                   for g in range(model.ngeom))  # the visual mesh stays


def test_talos_from_a_users_folder_stands_and_reaches(tmp_path) -> None:
    """The Talos URDF as a user has it (a plain file with its Gazebo tags, the meshes beside it,
    ``package://`` references resolved from the folder), described in one YAML next to the skill:
    it stands and moves its hand 10 cm forward and up (measured in MuJoCo), with no code of its own."""
    shipped = load_robot("talos")
    folder = tmp_path / "robots" / "talos_data"
    (folder / "robots").mkdir(parents=True)
    (folder / "meshes").symlink_to(shipped.urdf_path.parents[1] / "meshes")
    (folder / "robots" / "talos.urdf").write_text(shipped.urdf_path.read_text())
    description = (shipped.source.read_text()
                   .replace("  package: example-robot-data\n", "")
                   .replace("path: robots/talos_data/robots/talos_reduced.urdf", "path: talos_data/robots/talos.urdf"))
    (tmp_path / "robots" / "my_talos.yaml").write_text(description)
    (tmp_path / "reach.yaml").write_text(reach_skill("robots/my_talos.yaml"))
    runner, moved = run_reach(tmp_path / "reach.yaml")
    assert runner.plant.robot.robot_file == folder / "robots" / "talos.urdf"
    assert not runner.fallen and runner.task("hand").error_norm < 0.02
    assert moved[0] == pytest.approx(0.1, abs=0.02) and moved[2] == pytest.approx(0.1, abs=0.02)
