"""Margin maps colour a figure on a scale that shows every cell: linear while the values stay
within two decades, logarithmic beyond (a case that fell must not paint the others one colour)."""

from __future__ import annotations

import numpy as np
from matplotlib import colors

from wbosc.behaviors.tools.sweep.maps import figure_norm


def test_values_within_two_decades_keep_a_linear_scale() -> None:
    norm = figure_norm(np.array([0.002, 0.05, 0.12, np.nan]))
    assert type(norm) is colors.Normalize


def test_a_fallen_case_a_thousand_times_the_others_gets_a_log_scale() -> None:
    values = np.array([0.0016, 0.046, 0.33, 2294.0])  # lean_table_motion's tension errors (N), one fall
    norm = figure_norm(values)
    assert isinstance(norm, colors.LogNorm) and norm.vmin == 0.0016 and norm.vmax == 2294.0
    shades = norm(values)
    assert np.all(np.diff(shades) > 0.1)  # each cell its own colour: linear, the first three were within 1.5e-4


def test_negative_values_far_apart_get_a_symmetric_log_scale() -> None:
    values = np.array([-0.0125, -0.0125, 0.036, -990.0])  # friction margins, one fall
    norm = figure_norm(values)
    assert isinstance(norm, colors.SymLogNorm) and norm.vmin == -990.0 and norm.vmax == 0.036
    assert norm(np.array([0.036]))[0] - norm(np.array([-0.0125]))[0] > 0.0
