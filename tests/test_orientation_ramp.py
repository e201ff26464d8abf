"""An orientation ramp on the real MuJoCo plant: the goal turns about one axis with its angular
velocity and acceleration fed forward (Eq 41), so the torso follows it closely instead of lagging
by ``kd / kp`` times the rate as a PD without feedforward does."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin

from wbosc.behaviors.format.loader import load_skill
from wbosc.behaviors.runtime.runner import BehaviorRunner
from wbosc.controller.rotations import rotation_error

TURN = 0.6  # rad of torso yaw, about the waist
DURATION = 1.0
KP = 100.0  # kd = 20: a PD alone would lag (kd / kp) ω = 0.2 s × 1.1 rad/s at the ramp's peak rate

SKILL = f"""\
name: torso_turn
robot: g1
states:
  turn:
    contacts: [left_foot, right_foot]
    tasks:
      - {{name: com, type: com, kp: 400.0}}
      - {{name: pelvis, type: orientation, frame: pelvis, goal: [0, 0, 0], kp: 400.0}}
      - {{name: torso, type: orientation, frame: torso, kp: {KP},
          goal: {{ramp: {{to: [0.0, 0.0, {TURN}], duration: {DURATION}}}}}}}
    posture: {{goal: home, kp: 50.0}}
initial_state: turn
"""


def test_a_torso_yaw_ramp_is_followed_with_its_rates_fed_forward(tmp_path: Path) -> None:
    path = tmp_path / "torso_turn.yaml"
    path.write_text(SKILL)
    runner = BehaviorRunner(load_skill(path))
    torso = runner.task("torso")
    lag, fed_forward = [], []
    while runner.time < DURATION + 0.5:
        runner.tick()
        goal = pin.rpy.rpyToMatrix(*torso.goal_vector())
        sensed = runner.robot.frame_placement("torso").rotation  # the model at MuJoCo's sensed state
        lag.append(np.linalg.norm(rotation_error(goal, sensed)))
        fed_forward.append(torso.goal_velocity.copy())
    fed_forward = np.array(fed_forward)
    print(f"torso lag behind the turning goal: max {max(lag):.4f} rad, final {lag[-1]:.5f} rad")
    peak = np.argmax(np.linalg.norm(fed_forward, axis=1))
    # the feedforward is the goal's angular velocity: about the world's z, peaking at 1.875 TURN / DURATION
    assert np.linalg.norm(fed_forward[peak]) > 0.9 * 1.875 * TURN / DURATION
    assert np.allclose(fed_forward[peak][:2], 0.0, atol=0.05 * np.abs(fed_forward[peak][2]))
    assert not runner.plant.fallen() and runner.trip is None
    assert max(lag) < 0.002  # measured 0.0003 rad; without the feedforward the torso lags 0.20 rad
    assert lag[-1] < 0.0005  # measured 1e-5 rad
