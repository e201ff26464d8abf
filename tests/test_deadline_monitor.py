"""The servo loop's deadline monitor (behaviors.live.deadlines) on a real runner: late iterations
counted by what ran in them, the garbage collector's part named, long stalls counted."""

from __future__ import annotations

import gc
import time

from live_helpers import write_demo_skill

from wbosc.behaviors.format.loader import load_skill
from wbosc.behaviors.live.deadlines import DeadlineMonitor
from wbosc.behaviors.runtime.runner import BehaviorRunner


def _iteration(monitor: DeadlineMonitor, runner: BehaviorRunner, work) -> float:
    monitor.begin()
    began = time.perf_counter()
    work()
    seconds = time.perf_counter() - began
    monitor.check(seconds, runner, [], False, False)
    return seconds


def test_a_collection_in_a_late_iteration_is_named_and_stalls_are_counted(tmp_path):
    runner = BehaviorRunner(load_skill(write_demo_skill(tmp_path)), seed=0)
    for _ in range(10):  # the first ticks load what the later ones reuse
        runner.tick()
    monitor = DeadlineMonitor(runner.dt)
    try:
        stalled = _iteration(monitor, runner, lambda: time.sleep(0.15))  # the thread waited, it did not run
        report = monitor.telemetry()
        assert report["long_ticks"] == {"10": 1, "100": 1, "1000": 0}, report["long_ticks"]
        assert report["late"]["ran"] == [] and report["late_with"]["tick only"] == 1
        assert report["late"]["cpu_ms"] < 0.5 * report["late"]["ms"]  # waiting shows as wall time, not CPU
        assert report["worst_late"] is report["late"] and report["worst_tick_ms"] >= 150.0

        garbage = [[i] for i in range(20_000)]  # a full collection has something to walk
        collected = _iteration(monitor, runner, lambda: (runner.tick(), gc.collect()))
        report = monitor.telemetry()
        assert collected > runner.dt and report["deadline_misses"] == 2 and report["late_with"]["gc"] == 1
        assert any(item.startswith("gc up to generation 2") for item in report["late"]["ran"]), report["late"]
        assert report["gc_worst_ms"][2] > 0.0 and 0.0 < report["late"]["cpu_ms"] <= report["late"]["ms"] + 1.0
        assert report["worst_late"]["ms"] == round(max(stalled, collected) * 1e3, 3)  # the longer of the two
        del garbage
    finally:
        callbacks = len(gc.callbacks)
        monitor.collector.close()
    assert len(gc.callbacks) == callbacks - 1
