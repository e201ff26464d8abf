"""Blocked tasks: a low reach to the side stalls with ``waist_roll_joint`` at its stop (κ stays
low, so ``infeasible`` cannot tell); it is reported ``blocked`` with that joint named in
metrics.json, log.csv, telemetry and the GUI's task panel, and ``blocked: {task, for}`` takes the skill on."""

from __future__ import annotations

import csv

import pytest
import viser
from live_helpers import free_port
from standing_skills import STANCE

from wbosc.behaviors.format.loader import load_skill
from wbosc.behaviors.headless.run import HeadlessOptions, HeadlessRun, run_skill
from wbosc.behaviors.runtime.runner import BehaviorRunner
from wbosc.behaviors.runtime.telemetry import task_rows
from wbosc.gui.panels import TaskRow

LOW_REACH = """\
name: low_reach
robot: g1
states:
  stand:
    abstract: true
""" + STANCE + """\
  reach:
    base: stand
    tasks:
      - {name: right_hand, type: position, frame: right_hand, kp: 200.0,
         goal: {ramp: {to: [0.20, -0.50, 0.45], duration: 1.0}}}
    transitions:
      - {to: back, when: {blocked: {task: right_hand, for: 0.05}}}
    timeout: 3.0
  back:                                  # the hand back to where it can be (not dropped: a jolt)
    base: stand
    tasks:
      - {name: right_hand, type: position, frame: right_hand, kp: 200.0,
         goal: {ramp: {to: [0.20, -0.25, 0.75], duration: 1.0}}}
    transitions:
      - {to: done, when: {converged: {task: right_hand, error: 0.01}}}
    timeout: 3.0
  done:
    base: stand
initial_state: reach
terminal: [done]
"""


@pytest.fixture(scope="module")
def low_reach(tmp_path_factory: pytest.TempPathFactory) -> tuple[HeadlessRun, list[list[dict]]]:
    folder = tmp_path_factory.mktemp("blocked")
    path = folder / "low_reach.yaml"
    path.write_text(LOW_REACH)
    telemetry: list[list[dict]] = []

    def probe(runner: BehaviorRunner) -> None:
        if runner.blocked_tasks and not telemetry:
            telemetry.append(task_rows(runner))

    options = HeadlessOptions(path, duration=6.0, out=folder / "out", quiet=True, record=False, settle=0.1)
    return run_skill(load_skill(path), options, probe=probe), telemetry


def test_a_reach_stalled_at_a_joint_stop_is_blocked_by_that_joint(low_reach) -> None:
    run, telemetry = low_reach
    metrics = run.metrics
    assert metrics["completed"] and not metrics["fell"]
    hand = [e for e in metrics["blocked"] if e["task"] == "right_hand"]
    assert hand and hand[0]["state"] == "reach" and "waist_roll_joint" in hand[0]["joints"]
    assert hand[0]["until"] is not None  # over once the goal is reachable again
    assert metrics["tasks_in_state"]["reach"]["right_hand"]["cond_max"] < 100  # κ could not tell
    assert any(h["joint"] == "waist_roll_joint" and h["state"] == "reach" for h in metrics["joint_limit_hits"])
    transitions = [r.to_state for r in run.runner.log]
    assert transitions[:2] == ["reach", "back"]
    assert "right_hand blocked" in run.runner.log[1].cause
    assert run.runner.log[1].time == pytest.approx(hand[0]["since"] + 0.05, abs=0.015)
    rows = {row["name"]: row for row in telemetry[0]}
    assert "waist_roll_joint" in rows["right_hand"]["blocked"] and rows["com"]["blocked"] == []
    with open(run.out / "log.csv", newline="") as handle:
        cells = {row["blocked"] for row in csv.DictReader(handle)}
    assert any(cell.startswith("right_hand:") and "waist_roll_joint" in cell for cell in cells) and "" in cells


def test_tasks_that_converge_are_not_blocked(low_reach) -> None:
    run, _ = low_reach
    assert [e for e in run.metrics["blocked"] if e["state"] == "done" or e["task"] != "right_hand"] == []


def test_the_gui_task_panel_names_the_joints_blocking_a_task(low_reach) -> None:
    _, telemetry = low_reach
    server = viser.ViserServer(host="127.0.0.1", port=free_port(), verbose=False)
    try:
        rows = {row["name"]: TaskRow(server.gui, lambda *a, **k: None, row, False) for row in telemetry[0]}
        for row in telemetry[0]:
            rows[row["name"]].update(row)
        assert "BLOCKED by waist_roll_joint" in rows["right_hand"].status.content
        assert "BLOCKED" not in rows["com"].status.content
    finally:
        server.stop()
