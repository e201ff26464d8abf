"""Disturbances and model errors on the real MuJoCo plant, checked by what the plant measures.

* A push is a real force: an upward push on the pelvis of the standing G1 takes its magnitude off
  the floor's reaction (sensed at the soles), and ends when it should.
* A mass error or a payload changes the simulated robot, not the controller's model: the floor
  carries the plant's weight (model mass / (1 + e), plus the payload), and the robot still stands.
* Low friction lets the same sideways push slide the feet that the default friction holds.
* Sensor noise is seeded white noise on what the controller reads, with the asked spread; what the
  plant measures itself (falls, link poses) stays true.
"""

from __future__ import annotations

import numpy as np
import pytest
from standing_skills import standing_skill

from wbosc.behaviors.format.loader import load_skill
from wbosc.behaviors.runtime.runner import BehaviorRunner
from wbosc.controller.disturbances import DisturbedPlant, Push, SensorNoise
from wbosc.controller.plant import ExternalForces, simulated_plant
from wbosc.controller.robot_description import load_robot
from wbosc.controller.simulated_variations import SimulatedVariation, vary_simulated_plant

GRAVITY = 9.81
STAND = standing_skill("stand", after=None)
FEET = ("left_ankle_roll_link", "right_ankle_roll_link")


@pytest.fixture(scope="module")
def skill(tmp_path_factory: pytest.TempPathFactory):
    path = tmp_path_factory.mktemp("stand") / "stand.yaml"
    path.write_text(STAND)
    return load_skill(path)


def _floor_force(plant) -> float:
    """Vertical force the floor puts on both soles, as the plant senses it (N)."""
    points = [plant.link_pose(link)[0] for link in FEET]
    return float(plant.contact_wrenches(list(FEET), points)[:, 2].sum())


def _run(runner: BehaviorRunner, until: float) -> None:
    while runner.time < until - 1e-9:
        runner.tick()


def _mean_floor_force(runner: BehaviorRunner, start: float, end: float) -> float:
    _run(runner, start)
    forces = []
    while runner.time < end - 1e-9:
        runner.tick()
        forces.append(_floor_force(runner.plant))
    return float(np.mean(forces))


def test_an_upward_push_takes_its_force_off_the_floor(skill) -> None:
    robot = load_robot("g1")
    plant = simulated_plant(robot)
    assert isinstance(plant, ExternalForces)
    disturbed = DisturbedPlant(plant, [Push("pelvis", 100.0, (0.0, 0.0, 1.0), start=0.3, duration=0.5)])
    runner = BehaviorRunner(skill, plant=disturbed)
    weight = robot_mass(plant) * GRAVITY
    before = _mean_floor_force(runner, 0.1, 0.3)
    during = _mean_floor_force(runner, 0.5, 0.8)
    after = _mean_floor_force(runner, 1.1, 1.3)
    assert before == pytest.approx(weight, rel=0.02)
    assert during == pytest.approx(weight - 100.0, abs=5.0)
    assert after == pytest.approx(weight, rel=0.02)
    assert not runner.fallen


def robot_mass(plant) -> float:
    """Total mass of the simulated robot (kg): the bodies under the root, as MuJoCo has them."""
    model = plant.model
    root = plant.link_body(plant.robot.root_body)[0]
    return float(model.body_mass[model.body_rootid == root].sum())


def test_a_mass_error_and_a_payload_change_the_plant_not_the_model(skill) -> None:
    robot = load_robot("g1")
    plant = simulated_plant(robot)
    nominal = robot_mass(plant)
    vary_simulated_plant(plant, SimulatedVariation(mass_error=0.1, payload_body="torso_link", payload_mass=3.0))
    assert robot_mass(plant) == pytest.approx(nominal / 1.1 + 3.0, rel=1e-9)
    runner = BehaviorRunner(skill, plant=plant)
    assert runner.robot.total_mass == pytest.approx(nominal, rel=1e-6)  # the controller's model keeps its masses
    assert _mean_floor_force(runner, 0.4, 0.6) == pytest.approx((nominal / 1.1 + 3.0) * GRAVITY, rel=0.02)
    assert not runner.fallen
    with pytest.raises(ValueError, match="mass_error must be > -1"):
        SimulatedVariation(mass_error=-1.0)
    with pytest.raises(TypeError, match="only the simulated plant"):
        vary_simulated_plant(DisturbedPlant(plant), SimulatedVariation(friction=0.5))


def _feet_slide(skill, friction: float | None) -> float:
    """How far (m) the left sole moves while the standing robot is pushed sideways (25 N for 0.3 s)."""
    plant = simulated_plant(load_robot("g1"))
    vary_simulated_plant(plant, SimulatedVariation(friction=friction))
    runner = BehaviorRunner(skill, plant=DisturbedPlant(plant, [Push("pelvis", 25.0, (0.0, 1.0, 0.0), 0.1, 0.3)]))
    start = plant.link_pose(FEET[0])[0]
    _run(runner, 0.6)
    return float(np.linalg.norm((plant.link_pose(FEET[0])[0] - start)[:2]))


def test_low_friction_lets_a_push_slide_the_feet(skill) -> None:
    assert _feet_slide(skill, None) < 0.002
    assert _feet_slide(skill, 0.05) > 0.01


def test_sensor_noise_is_seeded_and_leaves_the_plant_true() -> None:
    plant = simulated_plant(load_robot("g1"))
    noise = SensorNoise(joint_position=0.01, joint_velocity=0.1, base_position=0.002, base_orientation=0.01,
                        force=2.0, moment=0.5)
    disturbed = DisturbedPlant(plant, noise=noise, seed=3)
    q, v = plant.state()
    samples = [disturbed.state() for _ in range(2000)]
    joint_noise = np.array([s[0][7:] - q[7:] for s in samples])
    assert joint_noise.std() == pytest.approx(0.01, rel=0.05) and abs(joint_noise.mean()) < 1e-3
    assert np.array([s[1][6:] - v[6:] for s in samples]).std() == pytest.approx(0.1, rel=0.05)
    assert np.array([s[0][:3] - q[:3] for s in samples]).std() == pytest.approx(0.002, rel=0.05)
    norms = np.array([np.linalg.norm(s[0][3:7]) for s in samples])
    assert np.allclose(norms, 1.0)  # the orientation stays a unit quaternion
    tilt = np.array([2 * np.arccos(min(1.0, abs(float(np.dot(s[0][3:7], q[3:7]))))) for s in samples])
    assert np.sqrt(np.mean(tilt**2)) == pytest.approx(0.01 * np.sqrt(3), rel=0.1)  # |N(0, σ² I₃)|
    points = [plant.link_pose(link)[0] for link in FEET]
    true = plant.contact_wrenches(list(FEET), points)
    sensed = np.array([disturbed.contact_wrenches(list(FEET), points) - true for _ in range(1000)])
    assert sensed[:, :, :3].std() == pytest.approx(2.0, rel=0.05)
    assert sensed[:, :, 3:].std() == pytest.approx(0.5, rel=0.05)

    disturbed.reset()
    first = [disturbed.state()[0] for _ in range(3)]
    disturbed.reset()
    assert all(np.array_equal(a, disturbed.state()[0]) for a in first)  # same seed, same noise
    assert np.array_equal(plant.state()[0], disturbed.plant.state()[0])
    assert disturbed.link_pose("pelvis")[0] == pytest.approx(plant.link_pose("pelvis")[0])
    with pytest.raises(TypeError, match="cannot apply external forces"):
        DisturbedPlant(DisturbedPlant(plant), [Push("pelvis", 1.0, (1.0, 0.0, 0.0), 0.0, 1.0)])
