"""Recording of a run: time series for the log and plots, and the aggregate metrics.

The log is a CSV file (``log.csv``) with one row per recorded tick and these columns:

* ``time`` (s), ``state`` (name of the active state);
* ``err:<task>`` task error norm, ``kappa:<task>`` condition number of its level (Eq 45),
  empty when the task is not active in that state;
* ``com_x``, ``com_y``, ``com_z`` (m, world);
* ``fn:<contact>`` estimated normal force (N), ``cop_x:<contact>``, ``cop_y:<contact>`` (m, world),
  empty when the contact is not active;
* ``tau:<joint>`` commanded torque (N m).

``pandas.read_csv("log.csv")`` or ``numpy.genfromtxt(..., delimiter=",", names=True)`` read it.
Transitions go to ``transitions.csv`` (time, from, to, cause).
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from wbosc.behaviors.runner import BehaviorRunner
from wbosc.controller.engine import TorqueCommand


@dataclass
class TaskStats:
    err_final: float = 0.0
    err_max: float = 0.0
    sum_sq: float = 0.0
    count: int = 0
    cond_max: float = 1.0

    def add(self, error: float, kappa: float) -> None:
        self.err_final = error
        self.err_max = max(self.err_max, error)
        self.sum_sq += error * error
        self.count += 1
        self.cond_max = max(self.cond_max, kappa)

    def as_dict(self) -> dict[str, float | None]:
        return {
            "err_final": self.err_final,
            "err_max": self.err_max,
            "err_rms": math.sqrt(self.sum_sq / self.count) if self.count else 0.0,
            "cond_max": self.cond_max if math.isfinite(self.cond_max) else None,
        }


@dataclass
class Recorder:
    """Collects per-tick data from a runner; ``every`` thins the time series (stats use all ticks)."""

    runner: BehaviorRunner
    every: int = 5
    rows: list[dict[str, object]] = field(default_factory=list)
    task_stats: dict[str, TaskStats] = field(default_factory=dict)
    tick_us: list[float] = field(default_factory=list)
    faults: int = 0
    saturated_ticks: int = 0
    _ticks: int = 0

    def record(self, command: TorqueCommand) -> None:
        runner = self.runner
        self._ticks += 1
        self.tick_us.append(runner.loop.last_timing.control_us)
        if command.fault is not None:
            self.faults += 1
        if command.saturated.any():
            self.saturated_ticks += 1
        kappas = runner.condition_numbers
        for task in runner.primitive.tasks():
            stats = self.task_stats.setdefault(task.name, TaskStats())
            stats.add(task.error_norm, kappas.get(task.name, 1.0))
        if (self._ticks - 1) % self.every:
            return
        row: dict[str, object] = {"time": round(runner.time, 6), "state": runner.current_state}
        for task in runner.primitive.tasks():
            row[f"err:{task.name}"] = task.error_norm
            row[f"kappa:{task.name}"] = kappas.get(task.name, 1.0)
        row.update(zip(("com_x", "com_y", "com_z"), runner.robot.com().tolist()))
        for estimate in command.contacts:
            row[f"fn:{estimate.name}"] = estimate.normal_force
            row[f"cop_x:{estimate.name}"] = float(estimate.cop_world[0])
            row[f"cop_y:{estimate.name}"] = float(estimate.cop_world[1])
        for joint, torque in zip(runner.robot.joint_names, command.torques):
            row[f"tau:{joint}"] = float(torque)
        self.rows.append(row)

    def columns(self) -> list[str]:
        seen: dict[str, None] = {}
        for row in self.rows:
            for key in row:
                seen.setdefault(key, None)
        return list(seen)

    def write_log(self, directory: Path) -> None:
        columns = self.columns()
        with open(directory / "log.csv", "w", newline="") as handle:
            writer = csv.DictWriter(handle, fieldnames=columns, restval="")
            writer.writeheader()
            for row in self.rows:
                writer.writerow({k: (f"{v:.7g}" if isinstance(v, float) else v) for k, v in row.items()})
        with open(directory / "transitions.csv", "w", newline="") as handle:
            writer = csv.writer(handle)
            writer.writerow(["time", "from", "to", "cause"])
            for record in self.runner.log:
                writer.writerow([f"{record.time:.4f}", record.from_state or "", record.to_state, record.cause])

    def state_intervals(self) -> list[dict[str, object]]:
        log = self.runner.log
        intervals = []
        for i, record in enumerate(log):
            end = log[i + 1].time if i + 1 < len(log) else self.runner.time
            intervals.append({"name": record.to_state, "t_enter": round(record.time, 6), "t_exit": round(end, 6)})
        return intervals

    def metrics(self, fell: bool, wall_s: float) -> dict[str, object]:
        runner = self.runner
        ticks = np.asarray(self.tick_us) if self.tick_us else np.zeros(1)
        return {
            "skill": runner.skill.name,
            "sim_time_s": round(runner.time, 6),
            "fell": fell,
            "completed": bool(runner.completed and not fell),
            "final_state": runner.current_state,
            "failure": runner.failed,
            "states": self.state_intervals(),
            "transitions": [
                {"time": round(r.time, 6), "from": r.from_state, "to": r.to_state, "cause": r.cause} for r in runner.log
            ],
            "tasks": {name: stats.as_dict() for name, stats in self.task_stats.items()},
            "tick_us": {"median": float(np.median(ticks)), "p99": float(np.percentile(ticks, 99))},
            "rtf": runner.time / wall_s if wall_s > 0 else None,
            "safety": runner.safety.trip.as_dict() if runner.safety.trip is not None else None,
            "faults": self.faults,
            "saturated_ticks": self.saturated_ticks,
            "seed": runner.seed,
        }
