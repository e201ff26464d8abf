"""``log.csv``'s goal and actual columns: a foot lifted 5 cm is checked from the log alone, and
the log's value agrees with MuJoCo's foot at the end of the run."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
import pytest

from wbosc.behaviors.format.loader import load_skill
from wbosc.behaviors.headless.run import HeadlessOptions, HeadlessRun, run_skill
from wbosc.behaviors.tools.plant_probe import frame_pose

ONE_FOOT = Path(__file__).parent.parent / "yaml_skills" / "one_foot.yaml"
LIFT = 0.05  # m


@pytest.fixture(scope="module")
def lifted(tmp_path_factory: pytest.TempPathFactory) -> tuple[HeadlessRun, np.ndarray]:
    """one_foot.yaml lifting its right foot 5 cm and ending in `hold` (foot up)."""
    folder = tmp_path_factory.mktemp("lift")
    text = ONE_FOOT.read_text().replace("offset: [0.0, 0.0, 0.04]", f"offset: [0.0, 0.0, {LIFT}]")
    text = text.replace("terminal: [done]", "terminal: [hold]").split("\nexpect:")[0] + "\n"
    path = folder / "lift.yaml"
    path.write_text(text)
    foot: list[np.ndarray] = []
    options = HeadlessOptions(path, duration=12.0, out=folder / "out", quiet=True, record=False, settle=0.2)
    run = run_skill(load_skill(path), options, on_end=lambda r: foot.append(frame_pose(r, "right_foot")[0]))
    return run, foot[0]


def test_a_foot_lifted_5_cm_shows_in_log_csv(lifted: tuple[HeadlessRun, np.ndarray]) -> None:
    run, plant_foot = lifted
    assert run.metrics["completed"] and not run.metrics["fell"]
    with open(run.out / "log.csv", newline="") as handle:
        rows = list(csv.DictReader(handle))
    before = next(r for r in rows if r["state"] == "lift")
    up = [r for r in rows if r["state"] == "hold"]
    assert up
    rise = np.array([float(r["actual_z:right_foot"]) for r in up]) - float(before["actual_z:right_foot"])
    assert rise == pytest.approx(LIFT, abs=3e-3)  # every logged row of `hold`
    assert float(up[-1]["goal_z:right_foot"]) - float(before["goal_z:right_foot"]) == pytest.approx(LIFT, abs=1e-3)
    # the log's value is the foot as MuJoCo has it (the last row: the last recorded tick)
    assert float(rows[-1]["actual_z:right_foot"]) == pytest.approx(plant_foot[2], abs=1e-3)
