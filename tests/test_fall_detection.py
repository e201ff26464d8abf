"""Fall detection from the robot description, on two robots (the G1 and the iCub).

A fall is the root body below a fraction of its home height (``fall: root_height``, default 0.6)
or a robot geom on the floor that is neither a foot nor one of ``fall: ground_links``. It used to
be a fixed 0.45 m pelvis height: 58 % of the G1's standing pelvis height (0.77 m) but 78 % of the
iCub's (0.58 m), so an iCub lowering its hips 13 cm counted as fallen. Everything is measured on
the MuJoCo plant.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from wbosc.controller.mujoco_plant import MujocoPlant
from wbosc.controller.robot_description import ROBOTS_DIR, RobotDescriptionError, load_robot

ROBOTS = ("g1", "icub")


def described(tmp_path: Path, robot: str, fall: str) -> MujocoPlant:
    """The shipped robot with a ``fall:`` entry of its own."""
    path = tmp_path / f"{robot}.yaml"
    path.write_text((ROBOTS_DIR / f"{robot}.yaml").read_text() + f"\nfall:\n{fall}")
    return MujocoPlant(load_robot(path))


@pytest.fixture(scope="module", params=ROBOTS)
def plant(request) -> MujocoPlant:
    return MujocoPlant(load_robot(request.param))


def test_the_default_threshold_is_a_fraction_of_each_robots_home_height(plant: MujocoPlant) -> None:
    home = plant.home_configuration()[2]
    assert plant.fallen_height == pytest.approx(0.6 * home)
    plant.reset()
    assert not plant.fallen()
    tau = np.zeros(len(plant.joint_names))
    while plant.time < 3.0 and not plant.fallen():  # no torque: it collapses
        plant.step(tau)
    assert plant.fallen() and plant.time < 3.0
    if plant.robot.name == "icub":  # the former fixed 0.45 m was above 0.6 of the iCub's home height
        assert plant.fallen_height < 0.45 < 0.8 * home


@pytest.mark.parametrize("robot", ROBOTS)
def test_root_height_is_read_from_the_description(tmp_path: Path, robot: str) -> None:
    """With ``root_height: 0.98``, the robot lowered by 3 % of its home height (only its soles sink
    into the floor) has fallen; with the default it has not."""
    strict = described(tmp_path, robot, "  root_height: 0.98\n")
    default = MujocoPlant(load_robot(robot))
    for plant, fell in ((strict, True), (default, False)):
        q = plant.home_configuration()
        plant.reset(q)
        assert not plant.fallen()
        q[2] *= 0.97
        plant.reset(q)
        assert plant.fallen() is fell, plant.robot.source


@pytest.mark.parametrize("robot", ROBOTS)
def test_ground_links_may_touch_the_floor(tmp_path: Path, robot: str) -> None:
    """Upside down with the root above the threshold, the links on the floor make a fall, unless
    the description lists them as ``ground_links``."""
    plant = MujocoPlant(load_robot(robot))
    q = plant.home_configuration()
    q[2] = 0.65 * q[2]  # above the default 0.6
    q[3:7] = [1.0, 0.0, 0.0, 0.0]  # 180 degrees about x (Pinocchio x, y, z, w)
    plant.reset(q)
    assert plant.data.ncon > 0 and plant.fallen()
    on_floor = set()
    for c in range(plant.data.ncon):
        for geom in (plant.data.contact.geom1[c], plant.data.contact.geom2[c]):
            body = int(plant.model.geom_bodyid[geom])
            on_floor |= {link for link in plant.robot.urdf.links if plant.link_body(link)[0] == body}
    links = "".join(f"    - {link}\n" for link in sorted(on_floor))
    allowed = described(tmp_path, robot, f"  ground_links:\n{links}")
    allowed.reset(q)
    assert allowed.data.ncon > 0 and not allowed.fallen()


@pytest.mark.parametrize(("fall", "says"), [
    ("  root_height: 1.2\n", "fall.root_height: expected a fraction of the home height below 1"),
    ("  root_height: 0\n", "fall.root_height: expected a finite number above 0"),
    ("  ground_links: [left_knee_lnk]\n", "fall.ground_links.0: 'left_knee_lnk' is not a link of the URDF; did you "
                                          "mean 'left_knee_link'?"),
    ("  knees: true\n", "fall.knees: unknown key"),
])
def test_a_wrong_fall_entry_is_refused_naming_the_key(tmp_path: Path, fall: str, says: str) -> None:
    path = tmp_path / "g1.yaml"
    text = (ROBOTS_DIR / "g1.yaml").read_text() + f"\nfall:\n{fall}"
    path.write_text(text)
    with pytest.raises(RobotDescriptionError,
                       match=f"{path}:{text.count(chr(10)) - fall.count(chr(10)) + 1}:") as refused:
        load_robot(path)
    assert says in str(refused.value), str(refused.value)
