"""`wbosc bench --scenario four-contacts --amplitude M --frequency HZ`: the table top's stroke.

The runs themselves are measured by tests/test_experiments.py (fig12, the same probe); here the
options: the stroke they put in the skill, its peak acceleration, and the usage errors.
"""

from __future__ import annotations

import math
import subprocess

import numpy as np
import pytest
from console import WBOSC

from wbosc.behaviors.format.loader import load_skill
from wbosc.behaviors.tools.four_contacts_bench import SKILL, TABLE, measured_skill, table_motion


def table(skill) -> object:
    return next(entry for entry in skill.scene if entry.name == TABLE)


def test_the_stroke_replaces_the_skills_and_reports_its_peak_acceleration() -> None:
    skill = load_skill(SKILL)
    default = table_motion(skill)
    assert default == pytest.approx({"amplitude_m": 0.02, "frequency_hz": 0.6,
                                     "peak_acceleration_m_s2": 0.02 * (2 * math.pi * 0.6) ** 2})
    faster = measured_skill(skill, 2.0, True, amplitude=0.03, frequency=0.919)
    motion = table(faster).motion
    assert np.allclose(motion.amplitude, [0.0, 0.0, 0.03]) and motion.frequency == 0.919
    assert motion.fade_in == table(skill).motion.fade_in  # the rest of the skill's motion is kept
    assert table_motion(skill, 0.03, 0.919)["peak_acceleration_m_s2"] == pytest.approx(1.0, abs=1e-3)
    assert table(measured_skill(skill, 2.0, False, amplitude=0.03)).motion is None  # the static run stays static


@pytest.mark.parametrize("arguments", [["--amplitude", "0.03"], ["--frequency", "-1", "--scenario", "four-contacts"]])
def test_the_stroke_options_are_checked(arguments: list[str]) -> None:
    run = subprocess.run([*WBOSC, "bench", *arguments], capture_output=True, text=True, timeout=120)
    assert run.returncode == 2
    assert "four-contacts scenario only" in run.stderr or "expected a positive finite number" in run.stderr
