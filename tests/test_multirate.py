"""Multi-rate servo/model (seed section 5): the model and operators at a lower rate, the servo
at 1 kHz with the latest operators and fresh task errors."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from wbosc.behaviors.format.loader import load_skill
from wbosc.behaviors.runtime.runner import BehaviorRunner
from wbosc.behaviors.tools.bench import run_benchmark
from wbosc.controller.plant import simulated_plant
from wbosc.controller.robot_description import load_robot
from wbosc.primitives.servo import ServoLoop

REPO = Path(__file__).resolve().parents[1]


def test_a_servo_tick_at_the_model_tick_state_reproduces_its_torques() -> None:
    """Same state: the kept operators are the fresh ones, so the torques agree to round-off."""
    from test_physics_standing import standing_primitive

    loop = ServoLoop(simulated_plant(load_robot("g1")), model_rate=500.0)
    assert loop.controller.keep_model_operators  # a multi-rate loop keeps the model tick's operators
    primitive, _ = standing_primitive(loop)
    q, v = loop.plant.state()
    loop.robot.update(q, v)
    levels, posture = primitive.evaluate(loop.robot)
    fresh = loop.controller.compute(levels, posture, primitive.contacts, primitive.internal).raw_torques.copy()
    loop.robot.update_kinematics(q, v)
    levels, posture = primitive.evaluate(loop.robot)
    kept = loop.controller.compute(levels, posture, primitive.contacts, primitive.internal, reuse_model=True)
    assert np.abs(kept.raw_torques - fresh).max() < 1e-10 * np.abs(fresh).max()


def test_model_rate_must_divide_the_servo_rate() -> None:
    with pytest.raises(ValueError, match="must divide the servo rate 1000 Hz"):
        ServoLoop(simulated_plant(load_robot("g1")), model_rate=300.0)


def test_bench_at_250_hz_updates_the_model_every_fourth_tick_and_still_tracks() -> None:
    result = run_benchmark(1.5, model_rate=250.0)
    single = run_benchmark(1.5)
    assert result["model_rate_hz"] == 250.0 and not result["fell"]
    # tracking cost of the slower model: measured 0.066 vs 0.063 mm (CoM), a small factor above
    assert result["com_err_max_mm"] < 3 * single["com_err_max_mm"] + 0.05
    assert abs(result["hand_err_final_mm"] - single["hand_err_final_mm"]) < 0.5  # mid-reach at 1.5 s


def test_skill_level_model_rate_reaches_the_servo_loop(tmp_path: Path) -> None:
    text = (REPO / "yaml_skills" / "stand.yaml").read_text()
    path = tmp_path / "stand.yaml"
    path.write_text(text.replace("robot: g1", "robot: g1\nmodel_rate: 500", 1))
    skill = load_skill(path)
    assert skill.model_rate == 500.0
    runner = BehaviorRunner(skill)
    assert runner.model_period == 2
    model_ticks = []
    for _ in range(6):
        runner.tick()
        model_ticks.append(runner.last_timing.model_tick)
    assert model_ticks == [True, False] * 3
    assert not runner.fallen
