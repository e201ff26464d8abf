"""Scripted moving obstacles (scene `motion:`) and the one-sided repulsion field in a skill."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from wbosc.behaviors.loader import check_skill, load_skill
from wbosc.behaviors.runner import BehaviorRunner

SKILL = Path(__file__).resolve().parent.parent / "yaml_skills" / "dodge.yaml"


def test_the_swinging_ball_pushes_the_hand_aside_and_lets_it_return() -> None:
    runner = BehaviorRunner(load_skill(SKILL))
    gaps, errors = [], []
    while runner.time < 4.0:
        runner.tick()
        hand = runner.robot.frame_placement("right_hand").translation
        ball = runner.plant.object_pose("ball")[0]
        gaps.append(np.linalg.norm(hand - ball) - 0.12)  # ball radius + hand sphere radius
        errors.append(runner.task("right_hand").error_norm if runner.current_state == "hold" else 0.0)
    assert not runner.plant.fallen() and runner.failed is None
    assert min(gaps) > 0.015  # the safety distance is 0.03; a fast approach dents it a little
    assert max(errors) > 0.03  # the hand was pushed off its goal (it has the lower priority)
    assert errors[-1] < 0.005  # and went back once the ball had gone


def test_motion_needs_a_mocap_object(tmp_path) -> None:
    text = SKILL.read_text().replace("    mobility: mocap\n", "    mobility: free\n")
    path = tmp_path / "dodge.yaml"
    path.write_text(text)
    skill, problems = check_skill(path)
    assert skill is None
    assert any("only a mocap object can follow a scripted motion" in str(p) for p in problems)
