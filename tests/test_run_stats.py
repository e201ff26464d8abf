"""The run statistics' compiled folds against their definitions, tick by tick, and on a real run."""

from __future__ import annotations

import math
import tempfile
from pathlib import Path

import numpy as np
import pytest
from live_helpers import write_demo_skill

from wbosc.behaviors.format.loader import load_skill
from wbosc.behaviors.headless.recorder import Recorder
from wbosc.behaviors.headless.run_stats import (
    CONTACT_INITIAL,
    FORCE_INITIAL,
    TASK_INITIAL,
    StatsRows,
    fold_contacts,
    fold_forces,
    fold_tasks,
)
from wbosc.behaviors.runtime.runner import BehaviorRunner

SPECIAL = [0.0, -0.0, math.inf, -math.inf, math.nan, 1e-300, -2.5]


def _values(rng: np.random.Generator, n: int) -> np.ndarray:
    values = rng.normal(size=n) * 10
    values[rng.random(n) < 0.2] = rng.choice(SPECIAL)
    return values


def _task_definition(row: list[float], error: float, kappa: float) -> list[float]:
    final, largest, sum_sq, count, cond = row
    return [error, max(largest, error), sum_sq + error * error, count + 1, max(cond, kappa)]


def _force_definition(row: list[float], reference: float, sensed: float) -> list[float]:
    sum_sq, largest, count, low, high = row
    error = sensed - reference
    return [sum_sq + error * error, max(largest, abs(error)), count + 1, min(low, reference), max(high, reference)]


def _contact_definition(row: list[float], normal: float, margin: float) -> list[float]:
    ticks, lost, slipping, low, margin_low = row
    return [ticks + 1, lost + (normal <= 0.0), slipping + (normal > 0.0 and margin < 0.0), min(low, normal),
            min(margin_low, margin)]


def test_folds_equal_their_definitions_bit_for_bit_as_names_come_and_go():
    """Each kernel does what the Python expression of its statistic does, in the same order
    (NaN, infinities and signed zeros included), over ticks whose names change: rows added
    for new names keep the others' values."""
    rng = np.random.default_rng(7)
    names = [f"n{i}" for i in range(6)]
    for kernel, initial, definition in ((fold_tasks, TASK_INITIAL, _task_definition),
                                        (fold_forces, FORCE_INITIAL, _force_definition),
                                        (fold_contacts, CONTACT_INITIAL, _contact_definition)):
        table, expected = StatsRows(initial), {}
        for _ in range(300):
            chosen = tuple(rng.choice(names, size=int(rng.integers(1, 5)), replace=False).tolist())
            first, second = _values(rng, len(chosen)), _values(rng, len(chosen))
            table.fold(kernel, chosen, first, second)
            for name, a, b in zip(chosen, first.tolist(), second.tolist()):
                expected[name] = definition(expected.get(name, list(initial)), a, b)
        got = {name: row.tolist() for name, row in table.items()}
        assert list(got) == list(dict.fromkeys(got)) and set(got) == set(expected)
        for name, row in expected.items():
            assert np.array_equal(got[name], row, equal_nan=True), (kernel.__name__, name, got[name], row)


def test_a_recorded_run_has_the_statistics_of_its_ticks():
    """On the simulated robot: the recorder's task and contact statistics are those computed
    from each tick's tasks and sensed contact estimates (``ContactEstimate.friction_margin``):
    the tasks' bit for bit, the contacts' to rounding."""
    with tempfile.TemporaryDirectory() as folder:
        runner = BehaviorRunner(load_skill(write_demo_skill(Path(folder))))
        recorder = Recorder(runner, directory=Path(folder))
        tasks: dict[str, list[float]] = {}
        contacts: dict[str, list[float]] = {}
        for _ in range(400):
            primitive = runner.primitive
            command = runner.tick()
            recorder.record(command)
            for task in primitive.tasks():
                tasks[task.name] = _task_definition(tasks.get(task.name, list(TASK_INITIAL)), task.error_norm,
                                                    runner.condition_numbers.get(task.name, 1.0))
            for estimate in command.sensed_contacts:
                contacts[estimate.name] = _contact_definition(contacts.get(estimate.name, list(CONTACT_INITIAL)),
                                                              estimate.normal_force, estimate.friction_margin)
        recorder.write_log(Path(folder))
    assert len(tasks) >= 3 and len(contacts) == 2
    for name, (final, largest, sum_sq, count, cond) in tasks.items():
        stats = recorder.task_stats[name]
        assert (stats.err_final, stats.err_max, stats.sum_sq, stats.count, stats.cond_max) == (
            final, largest, sum_sq, count, cond), name
    for name, (ticks, lost, slipping, low, margin_low) in contacts.items():
        stats = recorder.contact_stats[name]  # its values by a kernel of its own: equal to rounding
        assert (stats.ticks, stats.lost_ticks, stats.slipping_ticks) == (ticks, lost, slipping), name
        assert stats.normal_force_min == pytest.approx(low, rel=1e-12)
        assert stats.friction_margin_min == pytest.approx(margin_low, rel=1e-12)
        assert ticks == 400 and low > 50.0  # standing on both feet
