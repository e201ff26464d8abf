"""The operator command table (behaviors/runtime/commands.py): the protocol's ops and fields are its,
and each command does to a real runner what its acknowledgement says."""

from __future__ import annotations

import numpy as np
import pytest

from wbosc.behaviors.format.loader import load_skill
from wbosc.behaviors.live import protocol
from wbosc.behaviors.runtime.commands import COMMANDS, TELEOP, ArgumentError, parse_arguments
from wbosc.behaviors.runtime.runner import BehaviorRunner

SKILL = """\
name: commands
robot: g1
scene:
  - {name: box, shape: box, size: [0.06, 0.06, 0.06], position: [0.4, -0.2, 0.8], mobility: mocap, teleop: true}
states:
  first:
    contacts: [left_foot, right_foot]
    tasks:
      - {name: com, type: com, kp: 400.0}
      - {name: pelvis, type: orientation, frame: pelvis, goal: [0, 0, 0], kp: 400.0}
    posture: {goal: home, kp: 50.0}
    transitions:
      - {to: second, when: {after: 0.01}, confirm: true}
  second:
    base: first
    transitions:
      - {to: first, when: {event: back}}
initial_state: first
terminal: [second]
"""


@pytest.fixture(scope="module")
def runner(tmp_path_factory: pytest.TempPathFactory) -> BehaviorRunner:
    path = tmp_path_factory.mktemp("commands") / "commands.yaml"
    path.write_text(SKILL)
    return BehaviorRunner(load_skill(path))


def apply(runner: BehaviorRunner, op: str, **fields: object) -> str:
    """What the live service does with a COMMAND: validate it as the wire does, then apply it."""
    command = protocol.parse_command({"v": 1, "id": "t", "op": op, **fields})
    entry = COMMANDS[command.op]
    assert entry.apply is not None
    return entry.apply(runner, command.args)


def test_the_protocol_ops_are_the_table() -> None:
    assert protocol.OPS == tuple(COMMANDS)
    # the service's own
    assert [op for op, entry in COMMANDS.items() if entry.apply is None] == ["step", "record", "save_gains"]
    for entry in COMMANDS.values():  # each parses with exactly its required fields
        required = {a.name: {"name": "x", "number": 0.0, "vector": [0.0], "gain": 1.0, "flag": True}[a.kind]
                    for a in entry.arguments if a.required}
        if entry.one_of:
            first = next(a for a in entry.arguments if not a.required)
            required[first.name] = 1.0
        assert set(protocol.parse_command({"v": 1, "id": "t", "op": entry.name, **required}).args) == set(required)


def test_arguments_are_checked_in_order_and_optional_ones_may_be_null() -> None:
    gains = COMMANDS["set_gains"]
    with pytest.raises(ArgumentError, match="'task' must be a non-empty string"):
        parse_arguments(gains, {"kp": -1.0})
    with pytest.raises(ArgumentError, match=r"set_gains needs one of 'kp', 'kd', 'ki', 'kv'"):
        parse_arguments(gains, {"task": "com", "kp": None})
    assert parse_arguments(gains, {"task": "com", "kp": None, "kd": [1, 2]}) == {"task": "com", "kd": [1.0, 2.0]}
    assert parse_arguments(TELEOP, {"target": "box", "delta": [0, 0, 0.01]})["yaw"] == 0.0  # absent: the default
    with pytest.raises(ArgumentError, match="'yaw' must be a number"):
        parse_arguments(TELEOP, {"target": "box", "delta": [0, 0, 0.01], "yaw": None})


def test_each_command_does_what_its_acknowledgement_says(runner: BehaviorRunner) -> None:
    assert apply(runner, "ping") == "pong"
    assert apply(runner, "step_by_step", on=True) == "step-by-step on" and runner.step_by_step
    for _ in range(30):
        runner.tick()
    assert runner.pending == "second"
    assert apply(runner, "confirm") == "transition confirmed" and runner.current_state == "second"
    assert apply(runner, "set_gains", task="com", kp=300.0, kd=[30.0, 31.0, 32.0]) == \
        "gains of 'com': kp 300, kd [30, 31, 32]"
    assert np.allclose(runner.task("com").policy.kp, 300.0)
    goal = (runner.task("com").goal + [0.0, 0.0, -0.01]).tolist()
    assert apply(runner, "set_goal", task="com", value=goal) == "goal of 'com' set"
    for _ in range(int(0.5 / runner.dt)):  # a ramp there, 0.31 s
        runner.tick()
    assert np.allclose(runner.task("com").goal, goal)
    assert apply(runner, "set_tension", pair="left_foot-right_foot", value=5.0) == \
        "tension of 'left_foot-right_foot' set to 5 N"
    assert runner.tension_references() == {"left_foot-right_foot": 5.0}
    assert apply(runner, "set_internal_force_gains", ki=12) == "internal-force gains: kp 0, ki 12, limit 20"
    assert runner.internal_force_telemetry()["gains"]["ki"] == 12.0
    box = runner.plant.object_pose("box")[0].copy()
    assert TELEOP.apply is not None
    assert TELEOP.apply(runner, {"target": "box", "delta": [0.0, 0.0, 0.02], "yaw": 0.0}) == "moved 'box'"
    runner.tick()
    assert runner.plant.object_pose("box")[0] == pytest.approx(box + [0.0, 0.0, 0.02])
    for _ in range(3):  # at rest again (placed once, not every tick), then another step
        runner.tick()
    TELEOP.apply(runner, {"target": "box", "delta": [0.01, 0.0, 0.0], "yaw": 0.0})
    runner.tick()
    assert runner.plant.object_pose("box")[0] == pytest.approx(box + [0.01, 0.0, 0.02])
    assert apply(runner, "event", name="back") == "event 'back' posted"
    runner.tick()
    assert runner.current_state == "first"
    assert apply(runner, "force_transition", to="second") == "forced transition to 'second'"
    assert runner.current_state == "second" and runner.log[-1].cause == "forced by operator"
    assert apply(runner, "pause") == "pause done" and runner.tick() is None
    assert apply(runner, "resume") == "resume done" and runner.tick() is not None
    assert apply(runner, "reset") == "reset done"
    assert runner.current_state == "first" and runner.time == 0.0 and not runner.step_by_step


def test_the_gui_takes_labels_and_announcements_from_the_table() -> None:
    from wbosc.gui.app import ANNOUNCED_OPS
    from wbosc.gui.panels import RUN_CONTROLS

    assert ANNOUNCED_OPS == ("reset", "record", "save_gains")
    assert RUN_CONTROLS == {"Pause": "pause", "Step": "step", "Resume": "resume", "Reset": "reset"}
