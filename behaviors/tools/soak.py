"""``wbosc soak SKILL --minutes N``: a long headless run that reports the engine's own health.

The skill runs exactly as ``wbosc run --headless`` does (``log.csv`` streamed to disk, metrics and
plots at the end, :mod:`wbosc.behaviors.headless.run`) for ``N`` simulated minutes, except that a
completed skill keeps running in its terminal state. Every ``--window`` simulated seconds
(default 60) one line is reported:

* ``rss_mb``: the resident memory of the process (``/proc/self/statm``);
* ``tick_us_median``, ``tick_us_p99``: control time per tick (state read to torques) in the window;
* ``rtf``: simulated over wall seconds in the window;
* ``err_rms``: the RMS of each task's error norm over the window.

The summary (also in ``soak.json`` in the output folder): ``rss_growth_mb`` (last window minus
first), ``tick_us_p99`` of the whole run and of the worst window, and per task the error drift
(``err_drift``: last-window RMS minus first-window RMS) and the largest window RMS. The exit code
is that of the headless run (0: no fall, no fault, no failure over the whole duration).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from wbosc.behaviors.format.loader import SkillError, load_skill
from wbosc.behaviors.headless.run import EXIT_COMPLETED, EXIT_NOT_COMPLETED, EXIT_SAFE_MODE, HeadlessOptions, run_skill
from wbosc.behaviors.runtime.quantiles import LogHistogram
from wbosc.behaviors.runtime.runner import BehaviorRunner


def rss_mb() -> float:
    """Resident memory of this process (MB); the peak where /proc is not available."""
    try:
        with open("/proc/self/statm") as statm:
            return int(statm.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 2**20
    except OSError:
        import resource  # noqa: PLC0415 (not on every platform)

        return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


@dataclass
class Window:
    """What one window of the soak accumulates."""

    start_sim: float
    start_wall: float
    ticks: LogHistogram = field(default_factory=LogHistogram)
    squares: dict[str, float] = field(default_factory=dict)
    counts: dict[str, int] = field(default_factory=dict)

    def report(self, end_sim: float, end_wall: float) -> dict[str, object]:
        return {
            "t_end_s": round(end_sim, 3),
            "rss_mb": round(rss_mb(), 1),
            "tick_us_median": round(self.ticks.quantile(0.5), 1),
            "tick_us_p99": round(self.ticks.quantile(0.99), 1),
            "rtf": round((end_sim - self.start_sim) / max(end_wall - self.start_wall, 1e-9), 3),
            "err_rms": {name: math.sqrt(self.squares[name] / self.counts[name]) for name in self.squares},
        }


class SoakProbe:
    """Called after every tick of the run (:func:`~wbosc.behaviors.headless.run.run_skill`'s probe)."""

    def __init__(self, window: float, quiet: bool) -> None:
        self.window, self.quiet = window, quiet
        self.windows: list[dict[str, Any]] = []
        self.all_ticks = LogHistogram()
        self._current = Window(0.0, time.perf_counter())
        #: where the current window ends: on the grid of ``window`` multiples, not a window after the
        #: tick that closed the last one (the simulated time's round-off, past 1e-9 s after some
        #: minutes, closed windows a tick late, moved the grid and left the last window to be closed
        #: after the run had written its plots, its RSS with them)
        self._end = window

    def __call__(self, runner: BehaviorRunner) -> None:
        tick_us = runner.last_timing.control_us
        current = self._current
        current.ticks.add(tick_us)
        self.all_ticks.add(tick_us)
        for task in runner.tasks():
            current.squares[task.name] = current.squares.get(task.name, 0.0) + task.error_norm ** 2
            current.counts[task.name] = current.counts.get(task.name, 0) + 1
        if runner.time >= self._end - 1e-9:
            self.close(runner)
            self._end += self.window

    def close(self, runner: BehaviorRunner) -> None:
        """End the current window (also the partial last one: ``run_skill``'s ``on_end``, before the
        run writes its outputs, so that no window's RSS counts the plotting)."""
        now = time.perf_counter()
        if self._current.ticks.total:
            report = self._current.report(runner.time, now)
            self.windows.append(report)
            if not self.quiet:
                print(f"  t={report['t_end_s']:8.1f} s  RSS {report['rss_mb']:7.1f} MB  tick median "
                      f"{report['tick_us_median']:6.1f} µs p99 {report['tick_us_p99']:6.1f} µs  "
                      f"rtf {report['rtf']:.2f}",
                      file=sys.stderr, flush=True)
        self._current = Window(runner.time, now)

    def summary(self) -> dict[str, object]:
        if not self.windows:
            return {"windows": 0}
        first, last = self.windows[0], self.windows[-1]
        tasks = sorted(set(first["err_rms"]) & set(last["err_rms"]))
        return {
            "windows": len(self.windows),
            "rss_first_mb": first["rss_mb"],
            "rss_last_mb": last["rss_mb"],
            "rss_growth_mb": round(float(last["rss_mb"]) - float(first["rss_mb"]), 1),
            "rss_max_mb": max(float(w["rss_mb"]) for w in self.windows),
            "tick_us_median": round(self.all_ticks.quantile(0.5), 1),
            "tick_us_p99": round(self.all_ticks.quantile(0.99), 1),
            "tick_us_p99_worst_window": max(float(w["tick_us_p99"]) for w in self.windows),
            "tasks": {
                name: {
                    "err_rms_first": first["err_rms"][name],
                    "err_rms_last": last["err_rms"][name],
                    "err_drift": last["err_rms"][name] - first["err_rms"][name],
                    "err_rms_max": max(w["err_rms"].get(name, 0.0) for w in self.windows),
                }
                for name in tasks
            },
        }


def run_soak(args: argparse.Namespace) -> int:
    """The ``wbosc soak`` command (arguments: :func:`wbosc.behaviors.cli.add_soak_arguments`)."""
    try:
        skill = load_skill(args.skill)
    except SkillError as exc:
        print(exc, file=sys.stderr)
        return 2
    out = Path(args.out) if args.out else Path("runs") / f"{skill.name}-soak-{time.strftime('%Y%m%d-%H%M%S')}"
    options = HeadlessOptions(skill=Path(args.skill), duration=args.minutes * 60.0, out=out, seed=args.seed,
                              settle=math.inf, quiet=True)  # one line per window instead
    probe = SoakProbe(args.window, args.quiet)
    run = run_skill(skill, options, probe, on_end=probe.close)
    report = {"skill": skill.name, "minutes": args.minutes, "sim_time_s": round(run.runner.time, 3),
              "safety": run.metrics["safety"], "failure": run.metrics["failure"], **probe.summary(),
              "per_window": probe.windows}
    (out / "soak.json").write_text(json.dumps(report, indent=2) + "\n")
    if args.json:
        print(json.dumps(report))
    elif probe.windows:
        print(_table(report))
    if run.runner.in_safe_mode:
        return EXIT_SAFE_MODE
    return EXIT_NOT_COMPLETED if run.runner.failed else EXIT_COMPLETED


def _table(report: dict) -> str:
    lines = [
        f"soak {report['skill']}: {report['sim_time_s'] / 60:.1f} simulated min, {report['windows']} windows",
        f"  RSS {report['rss_first_mb']} MB -> {report['rss_last_mb']} MB (growth {report['rss_growth_mb']} MB, "
        f"max {report['rss_max_mb']} MB)",
        f"  tick median {report['tick_us_median']} µs, p99 {report['tick_us_p99']} µs "
        f"(worst window p99 {report['tick_us_p99_worst_window']} µs)",
    ]
    for name, task in report["tasks"].items():
        lines.append(f"  {name:20s} error RMS first {task['err_rms_first']:.3e}  last {task['err_rms_last']:.3e}  "
                     f"drift {task['err_drift']:+.2e}  max {task['err_rms_max']:.3e}")
    if report["safety"] or report["failure"]:
        lines.append(f"  stopped early: {report['safety'] or report['failure']}")
    return "\n".join(lines)
