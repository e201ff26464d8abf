"""The dual-arm carry skill (seed Sec. 4.3) holds and lifts a free box in MuJoCo."""

from __future__ import annotations

from pathlib import Path

from wbosc.behaviors.format.loader import load_skill
from wbosc.behaviors.runtime.runner import BehaviorRunner

SKILL = Path(__file__).resolve().parent.parent / "yaml_skills" / "carry.yaml"


def test_carry_squeezes_lifts_and_holds_the_box() -> None:
    runner = BehaviorRunner(load_skill(SKILL))
    start_height = runner.plant.object_pose("box")[0][2]
    while not runner.completed and runner.time < 8.0:
        runner.tick()
        assert not runner.plant.fallen()
    assert runner.current_state == "holding"
    for _ in range(1000):  # hold for a second
        runner.tick()
    squeeze = runner.task("squeeze")
    assert abs(float(squeeze.measured[0]) - 10.0) < 0.5  # N, measured between the palms
    lifted = runner.plant.object_pose("box")[0][2] - start_height
    assert 0.035 < lifted < 0.06  # the goal rose 5 cm; the box came along (a little slip allowed)
    assert runner.task("object").error_norm < 0.005
    assert not runner.plant.fallen()
