"""Recording of a run: time series for the log and plots, and the aggregate metrics.

The log is a CSV file (``log.csv``) with one row per recorded tick and these columns:

* ``time`` (s), ``state`` (name of the active state);
* ``err:<task>`` task error norm, ``kappa:<task>`` condition number of its level (Eq 45),
  empty when the task is not active in that state; ``uncontrollable_x:<task>`` ... ``_z`` the
  task-space direction it could not move in (its weakest singular direction, seed Fig. 10: the
  first three coordinates, world axes for a position task), only in ticks where it was infeasible
  (κ above the skill's ``infeasible`` condition on it, :mod:`~wbosc.behaviors.runtime.feasibility`);
* per task with a goal, per component ``c`` of its goal vector (``x``/``y``/``z`` for a point
  goal: a position, the CoM, the point a gaze looks at; ``roll``/``pitch``/``yaw``; a posture's
  joint names; else indices): ``goal_c:<task>`` the goal that tick and ``actual_c:<task>`` the
  present value in the same terms (a frame's position from the model updated to the plant's
  state that tick; for a gaze the point on its axis at the goal's distance), empty when the task
  is not active;
* ``com_x``, ``com_y``, ``com_z`` (m, world);
* ``fn:<contact>`` estimated normal force (N), ``cop_x:<contact>``, ``cop_y:<contact>`` (m, world),
  empty when the contact is not active;
* per active contact, the wrench the simulation senses on it (environment on robot, world axes,
  moments about the contact's anchor): ``sensed_fx:<contact>`` ... ``sensed_fz``, ``sensed_mx`` ...
  ``sensed_mz`` (N, N m), its sensed normal force ``sensed_fn:<contact>`` and friction margin
  ``friction_margin:<contact>`` = μ f_n - |f_t| (N, negative when slipping), both in the surface frame;
* per internal-force coordinate (``tension:a-b``, ``cop_moment_x:c``, ``normal_moment:c``, ...):
  ``fint_ref:<label>`` the reference, ``fint_model:<label>`` the model's estimate (Eq 50 on the
  predicted wrenches) and ``fint_sensed:<label>`` the sensed value (N or N m);
* ``feasible`` 1 when the internal-force request was feasible (Eq 18-30), 0 when it was pulled back;
* ``tau:<joint>`` commanded torque (N m);
* ``at_limit``: the joints at a position limit in that tick (``joint:lower``/``joint:upper``,
  ``;``-separated; empty when none), as sensed on the plant;
* ``blocked``: the tasks blocked in that tick with the joints blocking them
  (``task:joint+joint``, ``;``-separated; empty when none; :mod:`wbosc.behaviors.runtime.blocked`).

``numpy.genfromtxt(path, delimiter=",", names=True, dtype=None, encoding="utf-8", deletechars="")``
reads it with the column names kept (empty cells as NaN), ``csv.DictReader`` too (see ``behaviors/headless/README.md``).
Transitions go to ``transitions.csv`` (time, from, to, cause).

Memory stays bounded whatever the length of the run: rows stream to the file as they are
recorded (:class:`~wbosc.behaviors.headless.csv_stream.CsvStream`; into ``directory`` when given, else a
temporary file that :meth:`Recorder.write_log` copies out), tick times go to a constant-size
histogram (:class:`~wbosc.behaviors.runtime.quantiles.LogHistogram`), task statistics are running sums.
Plots are drawn from the file (:mod:`wbosc.behaviors.headless.plots`).
"""

from __future__ import annotations

import csv
import math
import shutil
import tempfile
from collections.abc import Iterator
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path
from typing import TypeVar, cast

import numpy as np

from wbosc.behaviors.headless.csv_stream import CsvStream
from wbosc.behaviors.runtime.quantiles import LogHistogram
from wbosc.behaviors.runtime.runner import BehaviorRunner
from wbosc.controller.engine import TorqueCommand
from wbosc.controller.robot_model import RobotModel
from wbosc.primitives.action_primitive import ActionPrimitive
from wbosc.primitives.task import Task

LOG_NAME = "log.csv"
#: The columns of ``log.csv`` that hold text; every other column holds numbers (an empty cell: NaN).
TEXT_COLUMNS = frozenset({"state", "at_limit", "blocked"})


def is_text_column(name: str) -> bool:
    """Whether a ``log.csv`` column holds text (the state's name, the joints at a limit) rather
    than numbers: readers use this instead of guessing from the values."""
    return name in TEXT_COLUMNS


def goal_columns(task: Task, robot: RobotModel) -> Iterator[tuple[str, float]]:
    """``goal_c:<task>`` and ``actual_c:<task>`` for each goal-vector component ``c`` of ``task``,
    in turn, as (column, value) pairs."""
    goals = np.asarray(task.goal_vector(), dtype=float).tolist()
    actuals = np.asarray(task.compared_value(robot), dtype=float).tolist()
    values = [value for pair in zip(goals, actuals) for value in pair]
    return zip(_goal_keys(task.name, task.goal_labels()), values)


# Column names by task, contact or internal-force label, made once: a log row has ~200 of them.
# (Bounded caches: a live run's hot reloads may rename tasks.)
@lru_cache(maxsize=4096)
def _goal_keys(task: str, labels: tuple[str, ...]) -> tuple[str, ...]:
    return tuple(key for label in labels for key in (f"goal_{label}:{task}", f"actual_{label}:{task}"))


@lru_cache(maxsize=4096)
def _task_keys(task: str) -> tuple[str, str, tuple[str, str, str]]:
    """err, kappa and the uncontrollable direction's columns of a task."""
    return f"err:{task}", f"kappa:{task}", (f"uncontrollable_x:{task}", f"uncontrollable_y:{task}",
                                            f"uncontrollable_z:{task}")


@lru_cache(maxsize=4096)
def _contact_keys(contact: str) -> tuple[str, str, str]:
    """The estimated normal force's and CoP's columns of a contact."""
    return f"fn:{contact}", f"cop_x:{contact}", f"cop_y:{contact}"


@lru_cache(maxsize=4096)
def _sensed_keys(contact: str) -> tuple[tuple[str, ...], str, str]:
    """The sensed wrench's, normal force's and friction margin's columns of a contact."""
    return (tuple(f"sensed_{axis}:{contact}" for axis in ("fx", "fy", "fz", "mx", "my", "mz")),
            f"sensed_fn:{contact}", f"friction_margin:{contact}")


@lru_cache(maxsize=4096)
def _force_keys(label: str) -> tuple[str, str, str]:
    """The reference's, model estimate's and sensed value's columns of an internal-force coordinate."""
    return f"fint_ref:{label}", f"fint_model:{label}", f"fint_sensed:{label}"


def goal_components(columns: list[str], task: str) -> list[str]:
    """The goal-vector components that ``log.csv``'s ``columns`` hold for ``task``, in order."""
    suffix = f":{task}"
    return [name[len("goal_"):-len(suffix)] for name in columns if name.startswith("goal_") and name.endswith(suffix)]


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

    def merged(self, later: TaskStats) -> TaskStats:
        """These ticks and ``later``'s (which ran after them) as one."""
        return TaskStats(later.err_final, max(self.err_max, later.err_max), self.sum_sq + later.sum_sq,
                         self.count + later.count, max(self.cond_max, later.cond_max))

    def as_dict(self) -> dict[str, float | None]:
        return {
            "err_final": self.err_final,
            "err_max": self.err_max,
            "err_rms": math.sqrt(self.sum_sq / self.count) if self.count else 0.0,
            "cond_max": self.cond_max if math.isfinite(self.cond_max) else None,
        }


@dataclass
class ForceStats:
    """Tracking of one internal-force coordinate: sensed against reference, over the ticks it exists."""

    sum_sq: float = 0.0
    err_max: float = 0.0
    count: int = 0
    ref_min: float = math.inf
    ref_max: float = -math.inf

    def add(self, reference: float, sensed: float) -> None:
        error = sensed - reference
        self.sum_sq += error * error
        self.err_max = max(self.err_max, abs(error))
        self.count += 1
        self.ref_min, self.ref_max = min(self.ref_min, reference), max(self.ref_max, reference)

    def merged(self, later: ForceStats) -> ForceStats:
        """These ticks and ``later``'s as one."""
        return ForceStats(self.sum_sq + later.sum_sq, max(self.err_max, later.err_max), self.count + later.count,
                          min(self.ref_min, later.ref_min), max(self.ref_max, later.ref_max))

    def as_dict(self) -> dict[str, float]:
        return {"err_rms": math.sqrt(self.sum_sq / self.count) if self.count else 0.0, "err_max": self.err_max,
                "ref_min": self.ref_min, "ref_max": self.ref_max, "ticks": self.count}


@dataclass
class ContactStats:
    """What one contact sensed over the ticks it was active."""

    ticks: int = 0
    lost_ticks: int = 0  # no sensed normal force
    slipping_ticks: int = 0  # sensed force outside the friction cone
    normal_force_min: float = math.inf
    friction_margin_min: float = math.inf

    def add(self, normal_force: float, friction_margin: float) -> None:
        self.ticks += 1
        self.lost_ticks += normal_force <= 0.0
        self.slipping_ticks += normal_force > 0.0 and friction_margin < 0.0
        self.normal_force_min = min(self.normal_force_min, normal_force)
        self.friction_margin_min = min(self.friction_margin_min, friction_margin)

    def as_dict(self) -> dict[str, float]:
        return {"ticks": self.ticks, "lost_ticks": self.lost_ticks, "slipping_ticks": self.slipping_ticks,
                "normal_force_min": self.normal_force_min, "friction_margin_min": self.friction_margin_min}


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
    contact_stats: dict[str, ContactStats] = field(default_factory=dict)
    #: per state, its tasks' and internal forces' statistics over the ticks that ran in it
    #: (``expect: states: S: tasks:`` / ``internal_forces:``); the whole run's
    #: (:attr:`task_stats`, :attr:`force_stats`) are merged from them when asked for
    state_task_stats: dict[str, dict[str, TaskStats]] = field(default_factory=dict)
    state_force_stats: dict[str, dict[str, ForceStats]] = field(default_factory=dict)
    _last_ran: list[str] = field(default_factory=list)  # the states that ran, the one that ran last last
    _ticks: int = 0
    _ran_in: ActionPrimitive | None = None  # the primitive the next tick runs (the last one entered)

    def __post_init__(self) -> None:
        if self.directory is None:
            self._scratch = tempfile.TemporaryDirectory(prefix="wbosc-log-")
            folder = Path(self._scratch.name)
        else:
            folder = Path(self.directory)
        self.log = CsvStream(folder / LOG_NAME)
        self._torque_columns = [f"tau:{joint}" for joint in self.runner.robot.joint_names]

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
        kappas = runner.condition_numbers
        reference, sensed_forces = command.internal_reference.tolist(), command.internal_sensed.tolist()
        sensed = len(sensed_forces) == len(reference)
        self._record_per_state(command, kappas, (reference, sensed_forces) if sensed else None)
        for estimate in command.sensed_contacts:
            contact = self.contact_stats.get(estimate.name)
            if contact is None:
                contact = self.contact_stats[estimate.name] = ContactStats()
            contact.add(estimate.normal_force, estimate.friction_margin)
        if command.plan is not None:
            self.infeasible_ticks += not command.plan.feasible
            if math.isfinite(command.plan.condition_number):
                self.internal_condition_max = max(self.internal_condition_max, command.plan.condition_number)
        if (self._ticks - 1) % self.every:
            return
        row: dict[str, object] = {"time": round(runner.time, 6), "state": runner.current_state}
        for task in runner.tasks():
            err_key, kappa_key, weakest_keys = _task_keys(task.name)
            row[err_key] = task.error_norm
            row[kappa_key] = kappas.get(task.name, 1.0)
            weakest = runner.uncontrollable(task.name)[:1, :3]
            if weakest.size:
                row.update(zip(weakest_keys, weakest.ravel().tolist()))
            if task.HAS_GOAL and task.goal_set:
                row.update(goal_columns(task, runner.robot))
        row.update(zip(("com_x", "com_y", "com_z"), runner.robot.com().tolist()))
        for estimate in command.contacts:
            fn_key, cop_x_key, cop_y_key = _contact_keys(estimate.name)
            row[fn_key] = estimate.normal_force
            row[cop_x_key], row[cop_y_key] = estimate.cop_world[:2].tolist()
        wrenches = command.sensed_arrays[1] if command.sensed_arrays is not None else None
        for i, estimate in enumerate(command.sensed_contacts):
            wrench_keys, fn_key, margin_key = _sensed_keys(estimate.name)
            row.update(zip(wrench_keys, cast("np.ndarray", wrenches)[i].tolist()))  # sensed
            row[fn_key] = estimate.normal_force
            row[margin_key] = estimate.friction_margin
        for i, (label, model) in enumerate(zip(command.internal_labels, command.internal_forces.tolist())):
            ref_key, model_key, sensed_key = _force_keys(label)
            row[ref_key] = reference[i]
            row[model_key] = model
            if sensed:
                row[sensed_key] = sensed_forces[i]
        if command.plan is not None:
            row["feasible"] = int(command.plan.feasible)
        row.update(zip(self._torque_columns, command.torques.tolist()))
        row["at_limit"] = ";".join(f"{joint}:{side}" for joint, side in runner.joints_at_limit())
        row["blocked"] = ";".join(f"{task}:{'+'.join(joints)}" for task, joints in runner.blocked_tasks.items())
        self.log.write(row)

    def _record_per_state(self, command: TorqueCommand, kappas: dict[str, float],
                          forces: tuple[list[float], list[float]] | None) -> None:
        """Task and internal-force statistics of the state the tick ran in (``forces``: the internal
        forces' references and sensed values, None when not sensed): a tick that ends in a
        transition counts for the state it was computed in, with that state's tasks."""
        primitive = self._ran_in if self._ran_in is not None else self.runner.primitive
        if not self._last_ran or self._last_ran[-1] != primitive.name:
            if primitive.name in self._last_ran:
                self._last_ran.remove(primitive.name)
            self._last_ran.append(primitive.name)
        tasks = self.state_task_stats.setdefault(primitive.name, {})
        for task in primitive.tasks():
            task_stats = tasks.get(task.name)
            if task_stats is None:
                task_stats = tasks[task.name] = TaskStats()
            task_stats.add(task.error_norm, kappas.get(task.name, 1.0))
        if forces is not None and command.internal_labels:
            stats = self.state_force_stats.setdefault(primitive.name, {})
            for label, wanted, measured in zip(command.internal_labels, *forces):
                force_stats = stats.get(label)
                if force_stats is None:
                    force_stats = stats[label] = ForceStats()
                force_stats.add(wanted, measured)
        self._ran_in = self.runner.primitive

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
