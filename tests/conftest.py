"""Fixtures shared by the test modules."""

from __future__ import annotations

import pytest

from wbosc.controller.robot_description import load_robot
from wbosc.controller.robot_model import RobotModel


@pytest.fixture(scope="module")
def robot() -> RobotModel:
    """The G1's Pinocchio model (one per test module: tests update its state)."""
    return RobotModel(load_robot("g1"))
