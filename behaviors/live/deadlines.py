"""The servo loop's deadline monitor: how often a loop iteration took longer than the servo
period, the worst one, and what ran in the last late one.

An iteration of :meth:`wbosc.behaviors.live.service.LiveService.run` is everything the servo thread
does for one tick (client inputs applied, a hot reload swapped in, the tick itself, a recording
sample, a telemetry message): when it takes longer than the period ``dt`` the tick is late (a
*deadline miss*). Telemetry carries ``deadline_misses`` (count since start), ``worst_tick_ms``
(the longest iteration since start), ``late`` (the last miss: ``{time, ms, state, ran}``, ``ran``
naming what the iteration did besides the tick) and ``late_with`` (misses counted by what ran
with the tick: ``inputs``, ``hot reload``, ``telemetry``, ``tick only``), so an operator or ``wbosc soak --live``
sees that control ran late and what ran with it. Checking costs a comparison per tick.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from wbosc.behaviors.runtime.runner import BehaviorRunner


class DeadlineMonitor:
    """Counts iterations over the servo period ``dt`` (s) and remembers the worst and the last late one."""

    def __init__(self, dt: float) -> None:
        self.dt = dt
        self.misses = 0
        self.worst = 0.0  # s
        self.late: dict[str, object] | None = None
        self.late_with = {"inputs": 0, "hot reload": 0, "telemetry": 0, "tick only": 0}

    def check(self, seconds: float, runner: BehaviorRunner, inputs: Sequence[object], reloaded: bool,
              published: bool) -> None:
        """One iteration took ``seconds``; ``inputs`` applied, a reload swapped in, telemetry sent."""
        if seconds > self.worst:
            self.worst = seconds
        if seconds <= self.dt:
            return
        self.misses += 1
        ran = [f"{len(inputs)} input(s)"] if inputs else []
        ran += ["hot reload"] * reloaded + ["telemetry"] * published
        for cause, present in (("inputs", bool(inputs)), ("hot reload", reloaded), ("telemetry", published),
                               ("tick only", not (inputs or reloaded or published))):
            self.late_with[cause] += present
        self.late = {"time": round(runner.time, 4), "ms": round(seconds * 1e3, 3), "state": runner.current_state,
                     "ran": ran}

    def telemetry(self) -> dict[str, object]:
        return {"deadline_misses": self.misses, "worst_tick_ms": round(self.worst * 1e3, 3), "late": self.late,
                "late_with": dict(self.late_with)}
