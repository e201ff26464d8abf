"""A sinusoidal internal tension (seed Fig. 12) written in YAML is tracked in MuJoCo."""

from __future__ import annotations

import numpy as np

from wbosc.behaviors.format.loader import load_skill
from wbosc.behaviors.runtime.runner import BehaviorRunner

SKILL = """\
name: squeeze_the_floor
robot: g1
initial_state: stand
states:
  stand:
    contacts: [left_foot, right_foot]
    tasks:
      - {name: com, type: com, kp: 400.0}
      - {name: pelvis, type: orientation, frame: pelvis, goal: [0, 0, 0], kp: 400.0}
    posture: {goal: home, kp: 50.0}
    internal_forces:           # the legs squeeze the floor between the feet, in and out
      tensions: {left_foot-right_foot: {sinusoid: {center: 0.0, amplitude: 20.0, frequency: 0.5, fade_in: 0.5}}}
"""


def test_sinusoidal_tension_between_the_feet(tmp_path) -> None:
    path = tmp_path / "squeeze.yaml"
    path.write_text(SKILL)
    runner = BehaviorRunner(load_skill(path))
    feet = ["left_foot", "right_foot"]
    bodies = [runner.robot.robot.contacts[c].body for c in feet]
    errors, references = [], []
    while runner.time < 3.0:
        command = runner.tick()
        reference = runner.tension_references()["left_foot-right_foot"]
        anchors = [runner.robot.frame_placement(f"contact:{c}").translation for c in feet]
        measured = runner.plant.contact_wrenches(bodies, anchors)  # environment on robot
        direction = (anchors[1] - anchors[0]) / np.linalg.norm(anchors[1] - anchors[0])
        tension = 0.5 * direction @ (measured[1, :3] - measured[0, :3])  # t = ½ eᵀ(f_j - f_i)
        label = command.internal_labels.index("tension:left_foot-right_foot")
        assert abs(command.internal_forces[label] - command.internal_reference[label]) < 1e-6  # model (Eq 58)
        if runner.time > 1.0:
            errors.append(tension - reference)
            references.append(reference)
    assert not runner.plant.fallen()
    assert max(references) > 19.0 and min(references) < -19.0  # the reference really oscillates
    print(f"tension tracking error max {np.max(np.abs(errors)):.3f} N")
    assert np.max(np.abs(errors)) < 0.05  # N, measured by MuJoCo: 0.012 N (the seed reports ~0.3 N)
