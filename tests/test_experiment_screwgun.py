"""Seed Fig. 4 (``wbosc experiments --only fig4``): three screws pressed on a step with a screwgun,
run once on real MuJoCo. The tip, the axis and the force are read from the simulation (the
tool's pose as simulated, the contact force MuJoCo applies between the tool's link and the step),
and the figures are checked against what was measured, with a margin, not only against the
issue's targets."""

from __future__ import annotations

import json
import re

import numpy as np
import pytest

from wbosc.behaviors.tools.experiments import screwgun
from wbosc.behaviors.tools.experiments.report import as_json, write_report


@pytest.fixture(scope="module")
def screws(tmp_path_factory):
    out = tmp_path_factory.mktemp("fig4")
    run, probe = screwgun.measure(out)
    return run, probe, screwgun.figures_of(run, probe)


def test_each_screw_is_pressed_at_its_point_along_the_normal_with_its_force(screws) -> None:
    run, _, figures = screws
    assert figures["completed"] and not figures["fell"], run.runner.failed
    assert figures["screws_pressed"] == figures["screws_planned"] == 3
    for number, screw in figures["screws"].items():
        assert screw["set_force_n"] == 10.0
        assert screw["pressed_s"] == pytest.approx(1.5 - screwgun.SETTLE_S, abs=0.002)  # the measured window
        assert screw["tip_err_max_mm"] < 4.5, number  # measured 3.3, 1.8, 1.8
        assert screw["axis_err_max_deg"] < 0.6, number  # measured 0.13, 0.40, 0.34
        assert screw["force_err_max_n"] < 0.6, number  # measured 0.05, 0.34, 0.39
        assert screw["force_mean_n"] == pytest.approx(10.0, abs=0.1)
        assert 10.0 < screw["touchdown_force_max_n"] < 35.0, number  # the impact: measured 26.7, 19.5, 18.0
    assert figures["com_err_max_mm"] < 1.4  # measured 0.91, over the whole run


def test_the_force_is_the_contacts_and_the_tip_rests_on_the_step(screws) -> None:
    """Between presses the tool is off the step: MuJoCo reports no force on it; while pressing,
    the simulated tip is on the step's top (its height, within the contact's penetration)."""
    _, probe, _ = screws
    s = probe.series
    lifted = (s["approaching"] > 0.5) & (s["in_state"] >= 0.2)
    assert lifted.sum() > 1000 and np.abs(s["force"][lifted]).max() == 0.0
    pressing = (s["screw"] > 0) & (s["in_state"] >= screwgun.SETTLE_S)
    step_top = 0.62
    heights = np.array([probe.screw_points[int(n)][2] for n in s["screw"][pressing]])
    assert np.all(heights == step_top)
    assert np.all(s["force"][pressing] > 9.0)
    tip_heights = s["tip_height"][pressing]
    assert np.abs(tip_heights - step_top).max() < 0.002  # resting on it, not hovering or sunk


def test_the_report_and_json_carry_fig4_with_the_seed_beside_ours(screws) -> None:
    run, probe, figures = screws
    result = screwgun.result_of(run, probe)
    assert result.passed and result.figures == figures
    report = write_report([result], run.out.parent).read_text()
    assert re.search(r"\| fig4: screws on a stair with a screwgun \| Fig\. 4 \| .+ \| 3/3 screws pressed; worst tip "
                     r"error \d\.\d\d mm, axis \d\.\d\d °, force \d\.\d\d N .+ touch-down peak \d+\.\d\d N.+ "
                     r"\| \*\*PASS\*\* \|", report)
    assert (run.out / "fig4.png").stat().st_size > 10_000 and f"({run.out.name}/fig4.png)" in report
    data = json.loads(as_json([result]))["fig4"]
    assert data["passed"] and all(data["targets"].values())
    assert data["screws"]["2"]["point"] == [0.30, -0.18, 0.62]
