"""Scripted moving obstacles (scene `motion:`) and the one-sided repulsion field in a skill."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from wbosc.behaviors.format.loader import check_skill, load_skill
from wbosc.behaviors.runtime.runner import BehaviorRunner

SKILL = Path(__file__).resolve().parent.parent / "yaml_skills" / "dodge.yaml"


def test_the_swinging_ball_pushes_the_hand_aside_and_lets_it_return() -> None:
    """Measured on the plant (MuJoCo poses) over the first pass: the gap never goes below 0.0699 m
    (the safety distance is 0.03: the damper, which sees the ball's approach speed, stops the
    approach well before), the hand is pushed 6.0 cm off its goal while its task is infeasible,
    and it is back on the goal once the ball has gone."""
    runner = BehaviorRunner(load_skill(SKILL))
    goal = np.array([0.22, -0.2, 0.85])  # hand_front
    gaps, pushed, infeasible = [], [], False
    while runner.time < 4.0:
        runner.tick()
        hand = runner.robot.frame_placement("right_hand").translation
        ball = runner.plant.object_pose("ball")[0]
        gaps.append(np.linalg.norm(hand - ball) - 0.12)  # ball radius + hand sphere radius
        if runner.time > 1.5:  # the raise ramp has ended: the goal stays at hand_front
            pushed.append(np.linalg.norm(hand - goal))
            infeasible |= not np.isfinite(runner.condition_numbers["right_hand"])
    assert not runner.plant.fallen() and runner.failed is None
    assert min(gaps) > 0.06
    assert max(pushed) > 0.05 and infeasible  # the hand gave way (it has the lower priority)
    assert pushed[-1] < 1e-6 and runner.current_state == "hold"  # and went back once the ball had gone


def test_motion_needs_a_mocap_object(tmp_path) -> None:
    text = SKILL.read_text().replace("    mobility: mocap\n", "    mobility: free\n")
    path = tmp_path / "dodge.yaml"
    path.write_text(text)
    skill, problems = check_skill(path)
    assert skill is None
    assert any("only a mocap object can follow a scripted motion" in str(p) for p in problems)
