"""The plant behind its interface: behaviors run on any :class:`~wbosc.controller.plant.Plant`.

A real MuJoCo plant is wrapped so that only the members of the ``Plant`` protocol can be reached;
a shipped skill with scene objects (an object goal, a teleoperable object) runs on it through the
runner's whole API, and the viewer's meshes and poses come through it too. Reaching past the
interface (``plant.data``, ``plant.model``, ``plant.link_body``...) raises.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from wbosc.behaviors.format.loader import load_skill
from wbosc.behaviors.runtime.runner import BehaviorRunner
from wbosc.controller.plant import Plant, simulated_plant
from wbosc.controller.robot_description import load_robot

SKILLS = Path(__file__).resolve().parents[1] / "yaml_skills"
#: Everything the protocol declares: methods, properties and annotated attributes.
PLANT_MEMBERS = {name for name in dir(Plant) if not name.startswith("_")} | set(Plant.__annotations__)


class InterfaceOnly:
    """A real plant seen only through the ``Plant`` protocol's members."""

    def __init__(self, plant: Plant) -> None:
        self._plant = plant

    def __getattr__(self, name: str) -> object:
        if name not in PLANT_MEMBERS:
            raise AttributeError(f"'{name}' is not part of the Plant interface")
        return getattr(self._plant, name)


def test_the_wrapper_refuses_what_the_interface_lacks() -> None:
    plant = InterfaceOnly(simulated_plant(load_robot("g1")))
    assert {"state", "step", "time", "timestep", "object_pose", "set_mocap_pose", "contact_wrenches",
            "fallen", "visual_meshes", "body_poses", "link_pose", "joint_names", "robot"} <= PLANT_MEMBERS
    with pytest.raises(AttributeError, match="not part of the Plant interface"):
        plant.data  # noqa: B018 (the attribute access is what raises)
    with pytest.raises(AttributeError):
        plant.link_body("pelvis")


def test_a_skill_runs_on_the_plant_interface_alone() -> None:
    skill = load_skill(SKILLS / "reach.yaml")
    plant = InterfaceOnly(simulated_plant(load_robot(skill.robot), skill.scene_objects(), physics=skill.physics))
    runner = BehaviorRunner(skill, plant=plant)
    assert runner.plant is plant
    for _ in range(300):
        runner.tick()
    assert not runner.fallen
    target = runner.teleop_targets()[0]
    before = plant.object_pose(target)[0]
    runner.teleop_move(target, [0.0, 0.01, 0.0], 0.1)
    runner.teleop_move(target, [0.0, 0.0, 0.02])  # before the next tick: the steps add up
    runner.tick()
    assert plant.object_pose(target)[0] == pytest.approx(before + [0.0, 0.01, 0.02], abs=1e-9)
    snapshot = runner.snapshot()
    assert set(snapshot["objects"]) == set(plant.object_names())
    assert runner.measured_contact_forces()["left_foot"] > 50.0  # the feet carry the robot
    runner.reset()
    assert runner.time == 0.0
    meshes = plant.visual_meshes(0.01)
    positions, quats = plant.body_poses(np.array([mesh.body_id for mesh in meshes]))
    assert positions.shape == (len(meshes), 3) and np.allclose(np.linalg.norm(quats, axis=1), 1.0)
