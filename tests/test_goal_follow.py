"""Goals that follow a frame every tick (``{frame: NAME, follow: true}``) against the read-at-entry
form, and the goal columns of ``log.csv``: measured on a real MuJoCo run.

The run: the right hand rises, then waves (a 0.25 Hz sinusoid, 20 cm side to side, 10 cm up and down)
while the gaze follows it. The gaze error is measured on the plant (MuJoCo's head and hand
poses): the angle between the camera's optical axis and the direction to the hand.
"""

from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np
import pytest
from standing_skills import STANCE

from wbosc.behaviors.format.goal_kinds.frame import FrameGoal
from wbosc.behaviors.format.loader import check_skill, load_skill
from wbosc.behaviors.headless.run import HeadlessOptions, HeadlessRun, run_skill
from wbosc.behaviors.runtime.runner import BehaviorRunner
from wbosc.behaviors.tools.plant_probe import Series, frame_pose

WAVE = """\
name: gaze_follows_hand
robot: g1
states:
  stand:
    abstract: true
""" + STANCE + """\
  raise:                                   # the gaze on where the hand goes
    base: stand
    tasks:
      - {name: gaze, type: gaze, goal: [0.30, -0.15, 0.85], kp: 200.0}
      - {name: right_hand, type: position, frame: right_hand, kp: 200.0,
         goal: {ramp: {to: [0.30, -0.15, 0.85], duration: 1.0}}}
    transitions:
      - {to: wave, when: {after: 1.2}}
  wave:                                    # the gaze on the hand, wherever it is
    base: stand
    tasks:
      - {name: gaze, type: gaze, goal: {frame: right_hand, follow: true}, kp: 300.0}
      - {name: right_hand, type: position, frame: right_hand, kp: 200.0,
         goal: {sinusoid: {amplitude: [0.0, 0.10, 0.05], frequency: 0.25, fade_in: 0.3}}}
    transitions:
      - {to: done, when: {after: 2.5}}
  done:
    base: stand
    tasks:
      - {name: gaze, type: gaze, goal: {frame: right_hand}}
initial_state: raise
terminal: [done]
"""
WAVE_START = 1.2 + 0.3  # s: the wave state, after its fade-in


def angle(a: np.ndarray, b: np.ndarray) -> float:
    """Angle (rad) between two directions."""
    return float(math.acos(np.clip(a @ b / (np.linalg.norm(a) * np.linalg.norm(b)), -1.0, 1.0)))


@pytest.fixture(scope="module")
def wave(tmp_path_factory: pytest.TempPathFactory) -> tuple[HeadlessRun, Series]:
    folder = tmp_path_factory.mktemp("follow")
    path = folder / "wave.yaml"
    path.write_text(WAVE)
    series = Series()
    entry_hand: list[np.ndarray] = []

    def probe(runner: BehaviorRunner) -> None:
        if runner.current_state != "wave":
            return
        hand = frame_pose(runner, "right_hand")[0]
        head, rotation = frame_pose(runner, "head")
        if not entry_hand:
            entry_hand.append(hand)
        series.add(t=runner.time, hand_y=hand[1], hand_z=hand[2],
                   error=angle(rotation @ runner.plant.robot.gaze_axis, hand - head),
                   sweep=angle(entry_hand[0] - head, hand - head))

    options = HeadlessOptions(path, duration=6.0, out=folder / "out", quiet=True, record=False, settle=0.1)
    return run_skill(load_skill(path), options, probe=probe), series


def test_without_follow_a_frame_goal_is_read_once_and_with_it_every_tick(tmp_path: Path) -> None:
    path = tmp_path / "wave.yaml"
    path.write_text(WAVE.replace("follow: true", "follow: false"))
    skill, problems = check_skill(path)
    assert skill is not None and not [p for p in problems if p.severity == "error"]
    goals = {name: next(t.goal for t in skill.states[name].tasks if t.name == "gaze") for name in ("wave", "done")}
    assert isinstance(goals["wave"], FrameGoal) and not goals["wave"].follow
    assert isinstance(goals["done"], FrameGoal) and not goals["done"].follow
    nested = WAVE.replace("goal: {frame: right_hand, follow: true}",
                          "goal: {ramp: {to: {frame: right_hand, follow: true}, duration: 1.0}}")
    path.write_text(nested)
    _, problems = check_skill(path)
    line = next(i for i, text in enumerate(nested.splitlines(), 1) if "follow: true" in text)
    assert any("follow: a trajectory's end points are read once" in str(p) and p.span.line == line for p in problems)


def test_a_gaze_following_the_hand_keeps_on_it_while_it_moves(wave: tuple[HeadlessRun, Series]) -> None:
    run, series = wave
    assert run.metrics["completed"] and not run.metrics["fell"]
    moving = series["t"] >= WAVE_START
    assert np.ptp(series["hand_y"][moving]) > 0.15 and np.ptp(series["hand_z"][moving]) > 0.07  # it waved
    error, sweep = series["error"][moving], series["sweep"][moving]
    # a goal read at wave entry (where the hand was then) would be up to `sweep` off the hand
    assert sweep.max() > 0.15
    # measured 2026-12-23: error max 0.049, rms 0.032 rad (PD lag, no feedforward); sweep 0.21 rad
    assert error.max() < sweep.max() / 3 and np.sqrt(np.mean(error ** 2)) < 0.045


def test_log_csv_holds_each_goal_and_actual_value(wave: tuple[HeadlessRun, Series]) -> None:
    run, _ = wave
    with open(run.out / "log.csv", newline="") as handle:
        rows = [row for row in csv.DictReader(handle) if row["state"] == "wave"]
    hand_goal = np.array([[float(r[f"goal_{c}:right_hand"]) for c in "xyz"] for r in rows])
    hand = np.array([[float(r[f"actual_{c}:right_hand"]) for c in "xyz"] for r in rows])
    gaze_goal = np.array([[float(r[f"goal_{c}:gaze"]) for c in "xyz"] for r in rows])
    assert np.ptp(hand_goal[:, 1]) > 0.15  # the sinusoid, as commanded
    assert np.abs(hand - hand_goal).max() < 0.03  # the hand tracks it
    # the followed goal is the hand, each row (as sensed one tick before: under 1 mm at this speed)
    assert np.abs(gaze_goal - hand).max() < 1e-3
    assert {f"goal_{c}:com" for c in "xyz"} <= set(rows[0]) and "goal_roll:pelvis" in rows[0]
    assert "goal_left_knee_joint:posture" in rows[0]
    assert (run.out / "goals.png").stat().st_size > 10_000
