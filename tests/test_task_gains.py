"""A task shows and takes the gains it really has: kp/kd for motion tasks, ki/kp/kv for the
integral force task (seed Eq 69), in telemetry, through the operator API and into the file."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from wbosc.behaviors.format.loader import load_skill
from wbosc.behaviors.runtime.runner import BehaviorRunner
from wbosc.behaviors.runtime.save_gains import TunedGains, render

SKILL = Path(__file__).resolve().parents[1] / "yaml_skills" / "box_teleop.yaml"


@pytest.fixture(scope="module")
def runner() -> BehaviorRunner:
    runner = BehaviorRunner(load_skill(SKILL))
    runner.force_transition("grasp")
    return runner


def _gains(runner: BehaviorRunner, task: str) -> dict:
    return next(t for t in runner.snapshot()["tasks"] if t["name"] == task)["gains"]


def test_telemetry_lists_each_tasks_own_gains(runner: BehaviorRunner) -> None:
    assert _gains(runner, "squeeze") == {"ki": [20.0], "kp": [0.0], "kv": [0.0]}  # purely integral (Eq 69)
    assert _gains(runner, "object") == {"kp": [1000.0] * 3, "kd": [pytest.approx(2 * np.sqrt(1000.0))] * 3}


def test_an_integral_gain_is_set_remembered_per_state_and_a_missing_one_refused(runner: BehaviorRunner) -> None:
    runner.set_gains("squeeze", ki=35.0)
    assert runner.task("squeeze").policy.ki[0] == 35.0 and _gains(runner, "squeeze")["ki"] == [35.0]
    with pytest.raises(ValueError, match="has no gain 'kd'; its gains: ki, kp, kv"):
        runner.set_gains("squeeze", kd=1.0, ki=99.0)
    assert runner.task("squeeze").policy.ki[0] == 35.0  # nothing changed
    runner.force_transition("lift")  # the same task object, this state's own gains
    assert runner.task("squeeze").policy.ki[0] == 20.0
    runner.force_transition("grasp")
    assert runner.task("squeeze").policy.ki[0] == 35.0
    assert set(runner.tuned_gains()[("grasp", "squeeze")]) == {"ki", "kp", "kv"}


TENSION_SKILL = """\
name: squeeze
robot: g1
initial_state: hold
states:
  hold:
    contacts: [left_foot, right_foot]
    tasks:
      - {name: com, type: com, kp: 400.0}
      - {name: squeeze, type: dual_hand_tension, goal: 5.0, ki: 20.0}   # N
      - {name: pinch, type: dual_hand_tension, goal: 5.0}
    posture: {goal: home, kp: 50.0}
"""


def test_save_gains_writes_an_integral_gain_where_the_file_has_it_or_inserts_it(tmp_path) -> None:
    path = tmp_path / "squeeze.yaml"
    path.write_text(TENSION_SKILL)
    tuned = {("hold", "squeeze"): TunedGains(ki=np.array([35.0]), kp=np.zeros(1), kv=np.zeros(1)),
             ("hold", "pinch"): TunedGains(ki=np.array([20.0]), kp=np.zeros(1), kv=np.array([0.01]))}
    text, changes = render(path, tuned)
    old, new = TENSION_SKILL.splitlines(), text.splitlines()
    assert [line for line in new if line not in old] == [
        "      - {name: squeeze, type: dual_hand_tension, goal: 5.0, ki: 35.0}   # N",  # only the value's digits change
        "      - {name: pinch, type: dual_hand_tension, kv: 0.01, goal: 5.0}"]
    assert changes == ["hold/pinch: kv = 0.01 (inserted near line 10)", "hold/squeeze: ki = 35.0 (line 9)"]


SHIPPED = sorted((Path(__file__).resolve().parents[1] / "yaml_skills").glob("*.yaml"))


@pytest.mark.parametrize("path", SHIPPED, ids=lambda p: p.name)
def test_a_task_built_from_its_spec_has_the_spec_s_gains(path: Path) -> None:
    """Entering a state builds a new task from its spec and sets no gains on it (only a kept task
    gets its gains set again): so the build must give every gain its policy has (GAINS) and the
    velocity cap as the spec says, for every task of every shipped skill and every task type in them."""
    from wbosc.behaviors.runtime.state_runtime import spec_gains, state_task_specs
    from wbosc.primitives.registry import TASK_TYPES

    skill = load_skill(path)
    robot = skill.loaded_robot.robot_model()
    for state in skill.states.values():
        for spec in state_task_specs(state):
            policy = TASK_TYPES[spec.type].from_config(spec.name, spec.full_config(), robot).policy
            built = policy.gains()
            assert set(built) == set(policy.GAINS)
            for name, value in spec_gains(spec, policy.GAINS).items():
                expected = np.broadcast_to(np.asarray(value, dtype=float), built[name].shape)
                assert np.array_equal(built[name], expected), (state.name, spec.name, name)
            assert getattr(policy, "max_velocity", None) == spec.max_velocity, (state.name, spec.name)
