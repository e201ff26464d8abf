"""A user's own robot from a URDF and one YAML file, next to their skills.

The robot is the G1 rewritten as a user might have it: a plain URDF file (not inside a pip
package) whose ``<joint>`` elements come in another order than Pinocchio's traversal (so MuJoCo
numbers the hinges differently from the controller's model), mesh paths that mix
``package://NAME/...`` and ``package:///...``, and a description YAML that names the URDF
relative to itself; a skill in the same folder names the description relative to itself and runs
from another working folder. Real MuJoCo and Pinocchio throughout.
"""

from __future__ import annotations

import json
import os
import subprocess
import xml.etree.ElementTree as ET
from pathlib import Path

import mujoco
import numpy as np
import pytest
from console import WBOSC
from robot_states import random_state
from urdf_samples import reach_skill

from wbosc.behaviors.format.loader import load_skill
from wbosc.behaviors.runtime.runner import BehaviorRunner
from wbosc.controller.description_yaml import read_description_yaml
from wbosc.controller.mujoco_plant import MujocoPlant
from wbosc.controller.robot_description import ROBOTS_DIR, RobotDescriptionError, load_robot
from wbosc.controller.robot_model import RobotModel

SKILL = reach_skill("robots/my_g1.yaml", name="user_stand")


@pytest.fixture(scope="module")
def user_folder(tmp_path_factory) -> Path:
    """skills/user_stand.yaml, skills/robots/my_g1.yaml and the robot's files as a user copies them:
    skills/robots/g1_description/urdf/g1_reordered.urdf, skills/robots/g1_description/meshes/."""
    g1 = load_robot("g1")
    folder = tmp_path_factory.mktemp("user") / "skills"
    (folder / "robots" / "g1_description" / "urdf").mkdir(parents=True)
    (folder / "robots" / "g1_description" / "meshes").symlink_to(g1.urdf_path.parents[1] / "meshes")
    tree = ET.parse(g1.urdf_path)
    root = tree.getroot()
    joints = root.findall("joint")
    for joint in joints:
        root.remove(joint)
    root.extend(reversed(joints))  # MuJoCo follows this order, Pinocchio its own traversal
    for index, mesh in enumerate(root.iter("mesh")):  # every other mesh as package:///robots/...
        if index % 2:
            mesh.set("filename", mesh.get("filename").replace("package://example-robot-data/", "package:///"))
    tree.write(folder / "robots" / "g1_description" / "urdf" / "g1_reordered.urdf")
    description = (ROBOTS_DIR / "g1.yaml").read_text()
    description = description.replace("name: g1", "name: my_g1").replace(
        "  package: example-robot-data          # a cmeel package installed by pip\n", "").replace(
        "path: robots/g1_description/urdf/g1_29dof_rev_1_0.urdf", "path: g1_description/urdf/g1_reordered.urdf")
    (folder / "robots" / "my_g1.yaml").write_text(description)
    (folder / "user_stand.yaml").write_text(SKILL)
    return folder


@pytest.fixture(scope="module")
def plant(user_folder: Path) -> MujocoPlant:
    return MujocoPlant(load_robot(user_folder / "robots" / "my_g1.yaml"))


def test_the_plain_file_urdf_loads_with_mixed_mesh_paths(user_folder: Path, plant: MujocoPlant) -> None:
    robot = plant.robot
    urdf = user_folder / "robots" / "g1_description" / "urdf" / "g1_reordered.urdf"
    assert robot.package == "" and robot.urdf_path == urdf
    assert "package:///" in urdf.read_text() and "package://example-robot-data/" in urdf.read_text()
    text = robot.urdf_text()
    assert "package://" not in text
    g1 = MujocoPlant(load_robot("g1")).model
    assert plant.model.nmesh == g1.nmesh and np.allclose(plant.model.mesh_vert, g1.mesh_vert)


def test_a_missing_mesh_is_named(tmp_path: Path, user_folder: Path) -> None:
    urdf = user_folder / "robots" / "g1_description" / "urdf"
    (urdf / "bad.urdf").write_text((urdf / "g1_reordered.urdf").read_text().replace(
        "left_knee_link.STL", "no_such_knee.STL", 1))
    (tmp_path / "bad.yaml").write_text((user_folder / "robots" / "my_g1.yaml").read_text().replace(
        "g1_description/urdf/g1_reordered.urdf", str(urdf / "bad.urdf")))
    with pytest.raises(RobotDescriptionError, match="mesh '.*no_such_knee.STL' not found"):
        load_robot(tmp_path / "bad.yaml").urdf_text()


def test_joint_orders_differ_and_the_plant_maps_them_by_name(plant: MujocoPlant) -> None:
    model = RobotModel(plant.robot)
    mujoco_order = [plant.model.joint(j).name for j in range(1, 1 + len(plant.joint_names))]
    assert mujoco_order != model.joint_names  # the case this robot is here for
    assert plant.joint_names == model.joint_names
    g1 = RobotModel(load_robot("g1"))
    by_name = dict(zip(g1.joint_names, g1.effort_limits))
    assert np.array_equal(plant.effort_limit, [by_name[name] for name in plant.joint_names])
    assert np.array_equal(model.effort_limits, plant.effort_limit)


def test_state_reset_and_dynamics_agree_through_the_mapping(plant: MujocoPlant) -> None:
    """At a random state set with reset/qvel, the plant's state reads back, and MuJoCo's mass
    matrix and bias forces, permuted to the model's order, equal Pinocchio's."""
    model = RobotModel(plant.robot)
    q, v = random_state(model, np.random.default_rng(7))
    q[2] = 2.0  # away from the floor: no contact forces
    plant.reset(q)
    plant.data.qvel[:] = 0.0
    q_read, _ = plant.state()
    assert np.allclose(q_read, q, atol=1e-12)
    knee = model.joint_index("left_knee_joint")
    assert plant.data.qpos[plant.model.jnt_qposadr[mujoco.mj_name2id(
        plant.model, mujoco.mjtObj.mjOBJ_JOINT, "left_knee_joint")]] == pytest.approx(q[7 + knee])
    model.update(q, np.zeros(model.nv))
    full = np.zeros((plant.model.nv, plant.model.nv))
    mujoco.mj_forward(plant.model, plant.data)
    mujoco.mj_fullM(plant.model, plant.data, full)
    joints = plant._qvel_index  # the mapping under test
    # the joint blocks (the base's linear rows differ by convention: world vs base axes)
    assert np.allclose(full[np.ix_(joints, joints)], model.mass_matrix[6:, 6:], atol=1e-9)
    assert np.allclose(plant.data.qfrc_bias[plant._qvel_index], model.bias[6:], atol=1e-9)


def test_a_torque_reaches_the_named_joint(plant: MujocoPlant) -> None:
    plant.reset()
    tau = np.zeros(len(plant.joint_names))
    tau[plant.joint_names.index("right_elbow_joint")] = 5.0
    plant.step(tau)
    actuator = mujoco.mj_name2id(plant.model, mujoco.mjtObj.mjOBJ_ACTUATOR, "right_elbow_joint")
    assert plant.data.ctrl[actuator] == 5.0 and np.count_nonzero(plant.data.ctrl) == 1


def test_the_home_posture_is_set_by_name(plant: MujocoPlant) -> None:
    q = plant.home_configuration()
    for name, angle in plant.robot.home.items():
        assert q[7 + plant.joint_names.index(name)] == angle


def test_a_skill_names_its_robot_relative_to_itself(user_folder: Path, tmp_path: Path) -> None:
    cwd = os.getcwd()
    os.chdir(tmp_path)  # anywhere but the skill's folder
    try:
        skill = load_skill(user_folder / "user_stand.yaml")
    finally:
        os.chdir(cwd)
    assert skill.robot == str(user_folder / "robots" / "my_g1.yaml")
    runner = BehaviorRunner(skill)
    for _ in range(600):
        runner.tick()
    assert not runner.fallen and runner.time == pytest.approx(0.6)
    assert runner.task("hand").error_norm < 0.02


def test_bench_runs_on_a_robot_file(user_folder: Path) -> None:
    run = subprocess.run([*WBOSC, "bench", "--robot", str(user_folder / "robots" / "my_g1.yaml"),
                          "--duration", "0.3", "--json"], capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stderr
    result = json.loads(run.stdout)
    assert result["fell"] is False and result["sim_time_s"] == pytest.approx(0.3)
    unknown = subprocess.run([*WBOSC, "bench", "--robot", "g2", "--duration", "0.1"],
                             capture_output=True, text=True, timeout=120)
    assert unknown.returncode == 2 and "unknown robot 'g2'" in unknown.stderr


def test_sole_boxes_replace_the_foot_collision_meshes(user_folder: Path) -> None:
    """With ``sole_box: true`` the feet touch the floor through a box of the sole rectangle only:
    at home each foot's contacts are the rectangle's corners, flat on the floor."""
    text = (user_folder / "robots" / "my_g1.yaml").read_text().replace(
        "    size: [0.17, 0.05]\n", "    size: [0.17, 0.05]\n    sole_box: true\n")
    (user_folder / "robots" / "boxed.yaml").write_text(text)
    plant = MujocoPlant(load_robot(user_folder / "robots" / "boxed.yaml"))
    names = [plant.model.geom(g).name for g in plant._foot_geoms]
    assert names and all(name.endswith("_sole_box") for name in names)
    plant.reset()
    tau = np.zeros(len(plant.joint_names))
    for _ in range(5):
        plant.step(tau)
    contacts = plant.data.contact
    assert {plant.model.geom(g).name for g in np.concatenate([contacts.geom1, contacts.geom2])} == {
        "floor", "left_foot_sole_box", "right_foot_sole_box"}
    points = contacts.pos[:plant.data.ncon]
    assert plant.data.ncon >= 8 and np.ptp(points[:, 2]) < 1e-3  # flat on the floor
    for side in (points[:, 1] > 0, points[:, 1] < 0):  # each foot: the rectangle's corners
        assert np.ptp(points[side, 0]) == pytest.approx(0.17, abs=0.01)
        assert np.ptp(points[side, 1]) == pytest.approx(0.05, abs=0.01)


def test_icub_plant_and_model_agree() -> None:
    """The shipped iCub: COLLADA meshes converted, the URDF's joint damping not simulated, the
    repaired ankle inertias the same on both sides, so MuJoCo's joint-space mass matrix and bias
    forces equal Pinocchio's at a random state (joints mapped by name)."""
    robot = load_robot("icub")
    assert "damping=" in robot.urdf_path.read_text() and ".dae" in robot.urdf_path.read_text()
    plant = MujocoPlant(robot)
    assert plant.model.nmesh > 40 and plant.model.dof_damping.max() == 0.0
    assert plant.model.dof_frictionloss.max() == 0.0
    model = RobotModel(robot)
    assert plant.joint_names == model.joint_names and len(model.joint_names) == 32
    q, _ = random_state(model, np.random.default_rng(11))
    q[2] = 2.0
    plant.reset(q)
    mujoco.mj_forward(plant.model, plant.data)
    model.update(q, np.zeros(model.nv))
    full = np.zeros((plant.model.nv, plant.model.nv))
    mujoco.mj_fullM(plant.model, plant.data, full)
    joints = plant._qvel_index
    assert np.allclose(full[np.ix_(joints, joints)], model.mass_matrix[6:, 6:], atol=1e-9)
    assert np.allclose(plant.data.qfrc_bias[joints], model.bias[6:], atol=1e-9)
    assert model.total_mass == pytest.approx(28.35, abs=0.01)


# (name, text in g1.yaml, replacement, what the error names)
BROKEN_DESCRIPTIONS = [  # what is broken, text replaced, its replacement, key named, line the message gives
    ("a contact without its body", "    body: left_ankle_roll_link\n", "", "contacts.left_foot.body", "  left_foot:"),
    ("a word in a vector", "center: [0.035, 0.0, -0.035]", "center: [0.035, 0.0&6, -0.035]",
     "contacts.left_foot.center", "    center: [0.035, 0.0&6"),
    ("contacts as a list", "contacts:\n  left_foot:", "contacts: [left_foot]\nunused:\n  left_foot:",
     "contacts: expected a mapping", "contacts: [left_foot]"),
    ("a frame that is not a mapping", "  pelvis:      {body: pelvis}", "  pelvis:      pelvis", "frames.pelvis",
     "  pelvis:      pelvis"),
    ("a negative friction coefficient", "friction_coefficient: 0.8", "friction_coefficient: -0.8",
     "friction_coefficient", "friction_coefficient: -0.8"),
    ("an armature that is not a number", "armature: 0.01", "armature: small", "armature", "armature: small"),
    ("a zero gaze axis", "gaze_axis: [1.0, 0.0, 0.0]", "gaze_axis: [0, 0, 0]", "gaze_axis", "gaze_axis: [0, 0, 0]"),
    ("a misspelt link", "    body: left_ankle_roll_link\n", "    body: left_ankle_rol_link\n",
     "contacts.left_foot.body: 'left_ankle_rol_link' is not a link of the URDF; did you mean 'left_ankle_roll_link'?",
     "    body: left_ankle_rol_link"),
    ("a missing package", "package: example-robot-data", "package: example-robot-dat", "urdf.package: package",
     "  package: example-robot-dat"),
    ("a list as a key", "name: g1\n", "name: g1\n? [a, b]\n: 1\n", "found unhashable key", "? [a, b]"),
    ("a key given twice", "name: g1\n", "name: g1\nname: g2\n", "key 'name' is given twice", "name: g2"),
    ("a home angle that is not finite", "  left_knee_joint: 0.5", "  left_knee_joint: .nan", "home.left_knee_joint",
     "  left_knee_joint: .nan"),
]


@pytest.mark.parametrize(("name", "old", "new", "named", "line_of"), BROKEN_DESCRIPTIONS,
                         ids=[case[0] for case in BROKEN_DESCRIPTIONS])
def test_a_broken_description_is_refused_naming_file_line_and_key(tmp_path: Path, name: str, old: str, new: str,
                                                                  named: str, line_of: str) -> None:
    """Whatever is wrong in a robot description, ``load_robot`` raises RobotDescriptionError naming
    the file, the line (of the key, or of the entry that lacks it) and the key (it used to let
    KeyError, ValueError or a NaN home through, and gave no line)."""
    text = (ROBOTS_DIR / "g1.yaml").read_text()
    assert old in text
    broken = text.replace(old, new, 1)
    start = broken.index("\n" + line_of) + 1
    line = broken[:start].count("\n") + 1
    path = tmp_path / "broken.yaml"
    path.write_text(broken)
    with pytest.raises(RobotDescriptionError) as refused:
        load_robot(path)
    assert f"{path}:{line}:" in str(refused.value), str(refused.value)
    assert str(path) in str(refused.value) and named in str(refused.value), str(refused.value)


def test_a_description_that_is_not_utf8_is_refused_naming_the_file(tmp_path: Path) -> None:
    """Bytes that are not UTF-8 are a RobotDescriptionError naming the file (a UnicodeDecodeError
    escaped before)."""
    path = tmp_path / "latin1.yaml"
    path.write_bytes((ROBOTS_DIR / "g1.yaml").read_text().replace("# Unitree", "# Unitree \u00e9").encode("latin-1"))
    with pytest.raises(RobotDescriptionError, match=f"{path}: cannot read robot description: 'utf-8' codec"):
        load_robot(path)


ALIAS_BOMB = "a: &a [1, 1, 1, 1, 1, 1, 1, 1, 1]\n" + "".join(
    f"{name}: &{name} [{', '.join(['*' + previous] * 9)}]\n" for previous, name in zip("abcdefgh", "bcdefghi"))


@pytest.mark.parametrize(("text", "message"), [
    ("name: &a [*a]\n", "missing key 'urdf'"),  # a recursive anchor
    (ALIAS_BOMB, "missing key 'urdf'"),  # 9^9 items once expanded
    ("a: " + "[" * 5000 + "]" * 5000 + "\n", "nested too deeply"),
], ids=["recursive anchor", "alias bomb", "deep nesting"])
def test_hostile_yaml_in_a_description_is_refused_at_once(tmp_path: Path, text: str, message: str) -> None:
    """Anchors that refer to themselves or multiply, and nesting deeper than the YAML composer
    takes, are RobotDescriptionErrors within seconds. The key positions are walked once per node:
    a first, recursive walk raised RecursionError on a recursive anchor and grew with the expanded
    size (8 s for 9^7 items). Deep nesting let PyYAML's RecursionError escape before."""
    path = tmp_path / "hostile.yaml"
    path.write_text(text)
    with pytest.raises(RobotDescriptionError, match=message):
        load_robot(path)


def test_key_positions_walk_each_node_once(tmp_path: Path) -> None:
    """The alias bomb's key positions are those of its text: 9 keys and the 9 items of each of
    their 9 sequences (90), not of its expansion (9^9 items), whatever the time it takes."""
    path = tmp_path / "bomb.yaml"
    path.write_text(ALIAS_BOMB)
    _, positions = read_description_yaml(path)
    assert len(positions.positions) == 9 + 9 * 9
    assert positions.at("a", 8) == f"{path}:1:{ALIAS_BOMB.splitlines()[0].rindex('1') + 1}: a.8"


def test_a_key_under_an_anchor_is_placed_where_it_is_written(tmp_path: Path) -> None:
    """A mapping reused by an alias keeps its keys' own positions (a walk that met the alias first
    placed ``frames.pelvis`` at ``frames:``); through the alias the key is at the alias."""
    path = tmp_path / "aliased.yaml"
    path.write_text("frames: &f\n  pelvis: {body: pelvis}\nother: *f\n")
    _, positions = read_description_yaml(path)
    assert positions.at("frames", "pelvis") == f"{path}:2:3: frames.pelvis"
    assert positions.at("other", "pelvis") == f"{path}:3:1: other.pelvis"
