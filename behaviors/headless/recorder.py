"""Recording of a run: time series for the log and plots, and the aggregate metrics.

The log is a CSV file (``log.csv``) with one row per recorded tick, its columns described in
:mod:`~wbosc.behaviors.headless.log_row` (which builds the rows).
``numpy.genfromtxt(path, delimiter=",", names=True, dtype=None, encoding="utf-8", deletechars="")``
reads it with the column names kept (empty cells as NaN), ``csv.DictReader`` too (see ``behaviors/headless/README.md``).
Transitions go to ``transitions.csv`` (time, from, to, cause).

Memory stays bounded whatever the length of the run: rows stream to the file as they are
recorded (:class:`~wbosc.behaviors.headless.csv_stream.CsvStream`; into ``directory`` when given, else a
temporary file that :meth:`Recorder.write_log` copies out), tick times go to a constant-size
histogram (:class:`~wbosc.behaviors.runtime.quantiles.LogHistogram`), task, internal-force and
contact statistics are running sums folded by compiled kernels (:mod:`~wbosc.behaviors.headless.run_stats`).
Plots are drawn from the file (:mod:`wbosc.behaviors.headless.plots`).
"""

from __future__ import annotations

import csv
import math
import shutil
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import TypeVar

import numpy as np

from wbosc.behaviors.headless import run_stats
from wbosc.behaviors.headless.csv_stream import CsvStream
from wbosc.behaviors.headless.log_row import LogRows
from wbosc.behaviors.headless.run_stats import (
    CONTACT_INITIAL,
    FORCE_INITIAL,
    TASK_INITIAL,
    ContactStats,
    ForceStats,
    StatsRows,
    TaskStats,
    fold_contacts,
    fold_forces,
    fold_tasks,
)
from wbosc.behaviors.runtime.quantiles import LogHistogram
from wbosc.behaviors.runtime.runner import BehaviorRunner
from wbosc.controller.contact_estimates import normal_forces_and_margins_into
from wbosc.controller.torque_command import TorqueCommand
from wbosc.primitives.action_primitive import ActionPrimitive
from wbosc.primitives.task import Task

LOG_NAME = "log.csv"
_NO_CONTACTS: tuple[tuple[str, ...], np.ndarray, np.ndarray] = ((), np.zeros(0), np.zeros(0))

Stats = TypeVar("Stats", TaskStats, ForceStats)


def _merged(per_state: dict[str, dict[str, Stats]], last_ran: list[str]) -> dict[str, Stats]:
    """One statistic per name from each state's: the names in the order they first ran (the
    states' own order, then each state's), the states' ticks merged in the order the states last
    ran, so that what a statistic keeps of its last tick comes from the state that ran it last."""
    order = dict.fromkeys(name for stats in per_state.values() for name in stats)
    combined: dict[str, Stats] = {}
    for state in last_ran:
        for name, stats in per_state.get(state, {}).items():
            combined[name] = combined[name].merged(stats) if name in combined else stats
    return {name: combined[name] for name in order}


def sensed_contact_values(command: TorqueCommand) -> tuple[tuple[str, ...], np.ndarray, np.ndarray]:
    """The sensed contacts' names, normal forces (N) and friction margins μ f_n - |f_t| (N; the
    normal force when it is not positive), as ``command.sensed_contacts`` gives them (to
    rounding), in one compiled call."""
    if command.sensed_arrays is None:
        return _NO_CONTACTS
    geometry, wrenches, friction = command.sensed_arrays
    normal, margin = values = np.empty((2, len(geometry.names)))  # rows: contiguous, as the fold kernel takes
    normal_forces_and_margins_into(np.ascontiguousarray(geometry.rotations), np.ascontiguousarray(wrenches),
                                   float(friction), values)
    return geometry.names, normal, margin


@dataclass
class Recorder:
    """Collects per-tick data from a runner; ``every`` thins the time series (stats use all ticks).

    ``directory``: where ``log.csv`` is written as the run goes (None: a temporary file, see
    :meth:`write_log`)."""

    runner: BehaviorRunner
    every: int = 5
    directory: Path | None = None
    tick_us: LogHistogram = field(default_factory=LogHistogram)
    faults: int = 0
    saturated_ticks: int = 0
    infeasible_ticks: int = 0
    internal_condition_max: float = 1.0
    governed_ticks: int = 0  # ticks whose motion the support governor slowed (controller.support_governor)
    support_scale_min: float = 1.0
    _state_tasks: dict[str, StatsRows] = field(default_factory=dict)  # per state, by task
    _state_forces: dict[str, StatsRows] = field(default_factory=dict)  # per state, by internal-force label
    _contacts: StatsRows = field(default_factory=lambda: StatsRows(CONTACT_INITIAL))
    _last_ran: list[str] = field(default_factory=list)  # the states that ran, the one that ran last last
    _ticks: int = 0
    _ran_in: ActionPrimitive | None = None  # the primitive the next tick runs (the last one entered)
    #: the statistics of the state last recorded, its primitive's tasks and their names
    _tasks: tuple[StatsRows | None, tuple[Task, ...], tuple[str, ...]] = (None, (), ())

    def __post_init__(self) -> None:
        if self.directory is None:
            self._scratch = tempfile.TemporaryDirectory(prefix="wbosc-log-")
            folder = Path(self._scratch.name)
        else:
            folder = Path(self.directory)
        run_stats.load_kernels()
        self.log = CsvStream(folder / LOG_NAME)
        self._rows = LogRows(self.runner.robot.joint_names)

    def record(self, command: TorqueCommand | None) -> None:
        """Record the tick that produced ``command`` (None: a tick without control, not recorded)."""
        if command is None:
            return
        runner = self.runner
        self._ticks += 1
        self.tick_us.add(runner.last_timing.control_us)
        if command.fault is not None:
            self.faults += 1
        if command.saturated.any():
            self.saturated_ticks += 1
        if command.support_scale < 1.0:
            self.governed_ticks += 1
            self.support_scale_min = min(self.support_scale_min, command.support_scale)
        kappas = runner.condition_numbers
        reference, sensed_forces = command.internal_reference.tolist(), command.internal_sensed.tolist()
        sensed = len(sensed_forces) == len(reference)
        self._record_per_state(command, kappas, (reference, sensed_forces) if sensed else None)
        contacts = sensed_contact_values(command)
        if contacts[0]:
            self._contacts.fold(fold_contacts, *contacts)
        if command.plan is not None:
            self.infeasible_ticks += not command.plan.feasible
            if math.isfinite(command.plan.condition_number):
                self.internal_condition_max = max(self.internal_condition_max, command.plan.condition_number)
        if (self._ticks - 1) % self.every:
            return
        self.log.write_row(*self._rows.row(runner, command, kappas, (reference, sensed_forces if sensed else None),
                                           contacts))

    def _record_per_state(self, command: TorqueCommand, kappas: dict[str, float],
                          forces: tuple[list[float], list[float]] | None) -> None:
        """Task and internal-force statistics of the state the tick ran in (``forces``: the internal
        forces' references and sensed values, None when not sensed): a tick that ends in a
        transition counts for the state it was computed in, with that state's tasks."""
        primitive = self._ran_in if self._ran_in is not None else self.runner.primitive
        state = primitive.name
        if not self._last_ran or self._last_ran[-1] != state:
            if state in self._last_ran:
                self._last_ran.remove(state)
            self._last_ran.append(state)
        stats = self._state_tasks.get(state)
        if stats is None:
            stats = self._state_tasks[state] = StatsRows(TASK_INITIAL)
        tasks = tuple(primitive.tasks())
        if stats is not self._tasks[0] or tasks != self._tasks[1]:
            self._tasks = (stats, tasks, tuple(task.name for task in tasks))
        _, tasks, names = self._tasks
        if tasks:
            stats.fold(fold_tasks, names, np.array([task.error_norm for task in tasks]),
                       np.array([kappas.get(name, 1.0) for name in names]))
        if forces is not None and command.internal_labels:
            force_stats = self._state_forces.get(state)
            if force_stats is None:
                force_stats = self._state_forces[state] = StatsRows(FORCE_INITIAL)
            labels = command.internal_labels
            count = min(len(labels), *map(len, forces))
            force_stats.fold(fold_forces, labels[:count], np.array(forces[0][:count]), np.array(forces[1][:count]))
        self._ran_in = self.runner.primitive

    @property
    def state_task_stats(self) -> dict[str, dict[str, TaskStats]]:
        """Per state, its tasks' statistics over the ticks that ran in it (``expect: states: S:
        tasks:``)."""
        return {state: {name: TaskStats.from_row(row) for name, row in stats.items()}
                for state, stats in self._state_tasks.items()}

    @property
    def state_force_stats(self) -> dict[str, dict[str, ForceStats]]:
        """Per state, its internal forces' statistics over the ticks that ran in it
        (``expect: states: S: internal_forces:``)."""
        return {state: {label: ForceStats.from_row(row) for label, row in stats.items()}
                for state, stats in self._state_forces.items()}

    @property
    def contact_stats(self) -> dict[str, ContactStats]:
        """Per contact, what it sensed over the ticks it was active."""
        return {name: ContactStats.from_row(row) for name, row in self._contacts.items()}

    @property
    def task_stats(self) -> dict[str, TaskStats]:
        """Each task's statistics over the whole run (by name, across the states it ran in, in
        the order the tasks first ran; its final error from the state that ran it last)."""
        return _merged(self.state_task_stats, self._last_ran)

    @property
    def force_stats(self) -> dict[str, ForceStats]:
        """Each internal-force coordinate's tracking over the whole run (as :attr:`task_stats`)."""
        return _merged(self.state_force_stats, self._last_ran)

    @property
    def log_path(self) -> Path:
        """Where the rows recorded so far are (complete once :meth:`write_log` ran)."""
        return self.log.path

    def write_log(self, directory: Path) -> None:
        """Finish ``log.csv`` (copied into ``directory`` when it streamed elsewhere) and write
        ``transitions.csv``."""
        self.log.close()
        target = Path(directory) / LOG_NAME
        if self.log.path.resolve() != target.resolve():
            shutil.copyfile(self.log.path, target)
        with open(Path(directory) / "transitions.csv", "w", newline="") as handle:
            writer = csv.writer(handle)
            writer.writerow(["time", "from", "to", "cause"])
            for record in self.runner.log:
                writer.writerow([f"{record.time:.4f}", record.from_state or "", record.to_state, record.cause])

    def state_intervals(self) -> list[dict[str, object]]:
        log = list(self.runner.log)
        intervals = []
        for i, record in enumerate(log):
            end = log[i + 1].time if i + 1 < len(log) else self.runner.time
            intervals.append({"name": record.to_state, "t_enter": round(record.time, 6), "t_exit": round(end, 6)})
        return intervals

    def metrics(self, fell: bool, wall_s: float) -> dict[str, object]:
        runner = self.runner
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
            "transitions_dropped": runner.log.dropped,  # entries the bounded log no longer holds (transition_log)
            "tasks": {name: stats.as_dict() for name, stats in self.task_stats.items()},
            "tasks_in_state": {state: {name: stats.as_dict() for name, stats in tasks.items()}
                               for state, tasks in self.state_task_stats.items()},
            "tick_us": {"median": self.tick_us.quantile(0.5), "p99": self.tick_us.quantile(0.99)},
            "rtf": runner.time / wall_s if wall_s > 0 else None,
            "safety": runner.trip.as_dict() if runner.trip is not None else None,
            "faults": self.faults,
            "saturated_ticks": self.saturated_ticks,
            "support_governor": {"governed_ticks": self.governed_ticks, "scale_min": self.support_scale_min},
            "internal_forces": {label: stats.as_dict() for label, stats in self.force_stats.items()},
            "internal_forces_in_state": {state: {label: stats.as_dict() for label, stats in forces.items()}
                                         for state, forces in self.state_force_stats.items()},
            "contacts": {name: stats.as_dict() for name, stats in self.contact_stats.items()},
            "internal_force_feasibility": {"infeasible_ticks": self.infeasible_ticks,
                                           "condition_number_max": self.internal_condition_max},
            "seed": runner.seed,
            "blocked": [episode.as_dict() for episode in runner.blocked_episodes],
            "joint_limit_hits": [{"time": round(h.time, 6), "state": h.state, "joint": h.joint, "side": h.side}
                                 for h in runner.limit_hits],
            "breakpoints": [hit.as_dict() for hit in runner.breakpoints],
        }
