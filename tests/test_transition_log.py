"""The bounded transition log: what it holds, what it counts, and a force_transition flood on a
real runner that used to grow the log without bound."""

from __future__ import annotations

import gc
from pathlib import Path

import pytest
from standing_skills import standing_skill

from wbosc.behaviors.format.loader import load_skill
from wbosc.behaviors.runtime.runner import BehaviorRunner
from wbosc.behaviors.runtime.state_machine import TransitionRecord
from wbosc.behaviors.runtime.transition_log import CAPACITY, TransitionLog


def records(count: int) -> list[TransitionRecord]:
    return [TransitionRecord(float(i), None if i == 0 else f"s{i - 1}", f"s{i}", f"cause {i}") for i in range(count)]


def test_a_full_log_gives_the_garbage_collector_next_to_nothing_to_walk() -> None:
    """Its entries are plain tuples, which the collector stops tracking: a full collection in a
    live engine changing state every tick walked 9,900 objects, 9,700 of them log entries."""
    made = records(CAPACITY)
    gc.collect()
    before = len(gc.get_objects())
    log = TransitionLog(made)
    del made
    gc.collect()
    assert len(log) == CAPACITY and len(gc.get_objects()) - before < 10 - CAPACITY
    assert log[-1] == TransitionRecord(float(CAPACITY - 1), f"s{CAPACITY - 2}", f"s{CAPACITY - 1}",
                                       f"cause {CAPACITY - 1}")


def test_a_log_holds_the_start_and_the_newest_and_counts_all() -> None:
    made = records(12)
    log = TransitionLog(made, capacity=5)
    assert log.total == 12 and len(log) == 5 and log.dropped == 7
    assert list(log) == [made[0], *made[8:]] and log == [made[0], *made[8:]]
    assert log[0] == made[0] and log[1] == made[8] and log[-1] == made[11] and log[-5] == made[0]
    assert log[1:3] == made[8:10]
    with pytest.raises(IndexError):
        log[5]
    assert log.tail(2) == made[10:] and log.tail(5) == [made[0], *made[8:]] and log.tail(50) == list(log)
    assert log.tail(0) == []


def test_a_copy_holds_the_same_and_goes_on_alone() -> None:
    made = records(9)
    log = TransitionLog(made[:7], capacity=5)
    copied = log.copy()
    assert copied == log and copied.total == 7 and copied.since(5) == made[5:7]
    copied.append(made[7])
    assert log.total == 7 and list(log) == [made[0], *made[3:7]]
    assert copied.total == 8 and list(copied) == [made[0], *made[4:8]]


def test_a_reader_follows_the_log_by_its_count() -> None:
    made = records(20)
    log = TransitionLog(made[:3], capacity=5)
    assert log.since(0) == made[:3] and log.since(1) == made[1:3] and log.since(3) == [] and log.since(9) == []
    cursor = log.total
    for record in made[3:5]:
        log.append(record)
    assert log.since(cursor) == made[3:5]
    cursor = log.total
    for record in made[5:20]:  # more than the log holds since the reader looked: it gets what is left
        log.append(record)
    assert log.since(cursor) == made[16:20]
    assert log.since(0) == [made[0], *made[16:20]]


def test_a_force_transition_flood_keeps_the_log_bounded(tmp_path: Path) -> None:
    """A client sending ``force_transition`` in a loop: the log keeps CAPACITY entries (the start
    and the newest), counts every one, and the run goes on."""
    path = tmp_path / "flood.yaml"
    path.write_text(standing_skill("flood", after=None))
    runner = BehaviorRunner(load_skill(path))
    runner.tick()
    start = runner.log[0]
    for _ in range(CAPACITY + 2_000):
        runner.force_transition("stand")
    log = runner.log
    assert len(log) == CAPACITY and log.total == CAPACITY + 2_001 and log.dropped == 2_001
    assert log[0] == start and log[-1].cause == "forced by operator"
    assert runner.snapshot()["log"][-1][3] == "forced by operator"
    for _ in range(50):
        runner.tick()
    assert runner.current_state == "stand" and not runner.fallen and runner.trip is None
