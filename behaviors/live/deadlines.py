"""The servo loop's deadline monitor: how often a loop iteration took longer than the servo
period, the worst one, what ran in it, and the garbage collector's part.

An iteration of :meth:`wbosc.behaviors.live.service.LiveService.run` is everything the servo thread
does for one tick (client inputs applied, a hot reload swapped in, the tick itself, a recording
sample, a telemetry message): when it takes longer than the period ``dt`` the tick is late (a
*deadline miss*). Telemetry carries ``deadline_misses`` (count since start), ``worst_tick_ms``
(the longest iteration since start), ``long_ticks`` (iterations over 10, 100 and 1000 ms since
start), ``late`` (the last miss: ``{time, ms, cpu_ms, state, ran}``: ``cpu_ms`` the servo thread's
own CPU time in it, far below ``ms`` when it waited for the GIL or the OS; ``ran`` naming what the
iteration did besides the tick), ``worst_late`` (the longest miss, same fields),
``late_with`` (misses counted by what ran with the tick: ``inputs``, ``hot reload``, ``telemetry``,
``gc``, ``tick only``) and ``gc_worst_ms`` (the longest garbage collection of each generation since
start, on any thread: a collection holds the GIL, so wherever it runs the servo thread waits for
it), so an operator or ``wbosc soak --live`` sees that control ran late and what ran with it.
Checking costs a comparison per tick; timing the collector, two clock reads per collection.
"""

from __future__ import annotations

import gc
import time
from collections.abc import Sequence
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from wbosc.behaviors.runtime.runner import BehaviorRunner


class CollectorClock:
    """The time the garbage collector takes, through :data:`gc.callbacks` (installed until :meth:`close`)."""

    def __init__(self) -> None:
        self.total = 0.0  # s spent collecting since start
        self.worst = [0.0, 0.0, 0.0]  # s, the longest collection of each generation
        self.oldest = -1  # the oldest generation collected since :meth:`since_mark` was last called
        self._began = 0.0
        gc.callbacks.append(self._on_collection)

    def forget(self) -> None:
        """Forget the collections so far (the deliberate one before serving)."""
        self.total, self.worst, self.oldest = 0.0, [0.0, 0.0, 0.0], -1

    def _on_collection(self, phase: str, info: dict[str, int]) -> None:
        if phase == "start":
            self._began = time.perf_counter()
            return
        took, generation = time.perf_counter() - self._began, info["generation"]
        self.total += took
        self.worst[generation] = max(self.worst[generation], took)
        self.oldest = max(self.oldest, generation)

    def since_mark(self) -> int:
        """The oldest generation collected since the last call (-1: none), and a new mark."""
        oldest, self.oldest = self.oldest, -1
        return oldest

    def close(self) -> None:
        if self._on_collection in gc.callbacks:
            gc.callbacks.remove(self._on_collection)


#: Thresholds (ms) of the long iterations counted in ``long_ticks``.
LONG_TICK_MS = (10, 100, 1000)


class DeadlineMonitor:
    """Counts iterations over the servo period ``dt`` (s) and remembers the worst, the worst late
    one and the last late one."""

    def __init__(self, dt: float) -> None:
        self.dt = dt
        self.misses = 0
        self.worst = 0.0  # s
        self.late: dict[str, object] | None = None
        self.worst_late: dict[str, object] | None = None
        self.late_with = {"inputs": 0, "hot reload": 0, "telemetry": 0, "gc": 0, "tick only": 0}
        self.long_ticks = dict.fromkeys(LONG_TICK_MS, 0)
        self.collector = CollectorClock()
        self._collecting_before = 0.0
        self._cpu_before = 0.0

    def begin(self) -> None:
        """An iteration begins: collections from here on count as ran in it."""
        self._collecting_before = self.collector.total
        self._cpu_before = time.thread_time()
        self.collector.since_mark()

    def check(self, seconds: float, runner: BehaviorRunner, inputs: Sequence[object], reloaded: bool,
              published: bool) -> None:
        """One iteration took ``seconds``; ``inputs`` applied, a reload swapped in, telemetry sent."""
        collected = self.collector.since_mark()
        if seconds > self.worst:
            self.worst = seconds
        if seconds <= self.dt:
            return
        self.misses += 1
        for threshold in LONG_TICK_MS:
            self.long_ticks[threshold] += seconds * 1e3 > threshold
        ran = [f"{len(inputs)} input(s)"] if inputs else []
        ran += ["hot reload"] * reloaded + ["telemetry"] * published
        if collected >= 0:
            collecting = self.collector.total - self._collecting_before
            ran.append(f"gc up to generation {collected} ({collecting * 1e3:.1f} ms)")
        for cause, present in (("inputs", bool(inputs)), ("hot reload", reloaded), ("telemetry", published),
                               ("gc", collected >= 0),
                               ("tick only", not (inputs or reloaded or published or collected >= 0))):
            self.late_with[cause] += present
        self.late = {"time": round(runner.time, 4), "ms": round(seconds * 1e3, 3),
                     "cpu_ms": round((time.thread_time() - self._cpu_before) * 1e3, 3), "state": runner.current_state,
                     "ran": ran}
        if seconds >= self.worst:
            self.worst_late = self.late

    def telemetry(self) -> dict[str, object]:
        return {"deadline_misses": self.misses, "worst_tick_ms": round(self.worst * 1e3, 3), "late": self.late,
                "worst_late": self.worst_late, "late_with": dict(self.late_with),
                "long_ticks": {str(threshold): count for threshold, count in self.long_ticks.items()},
                "gc_worst_ms": [round(s * 1e3, 3) for s in self.collector.worst]}
