"""Running statistics of a headless run: per task, internal-force coordinate and contact, folded
tick by tick into rows of one array by a compiled kernel.

A tick adds one value pair per task (its error norm and its level's κ), per internal-force
coordinate (reference and sensed value) and per sensed contact (normal force and friction
margin). Folding them with one compiled call per kind costs about as much as one Python method
call per name did, for all names at once; the numbers are the same (the same float operations
in the same order). :class:`TaskStats`, :class:`ForceStats` and :class:`ContactStats` are the
values read back (``metrics.json``).

Loaded by :func:`load_kernels` when a recorder is built, never first called mid-run.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from wbosc.controller.kernel_cache import njit

#: Columns of a task's row: its last error, largest error, sum of squared errors, ticks, largest κ.
TASK_INITIAL = (0.0, 0.0, 0.0, 0.0, 1.0)
#: Columns of an internal-force coordinate's row: sum of squared and largest tracking error
#: (sensed - reference), ticks, smallest and largest reference.
FORCE_INITIAL = (0.0, 0.0, 0.0, math.inf, -math.inf)
#: Columns of a contact's row: ticks, ticks with no sensed normal force, ticks slipping (outside
#: the friction cone), smallest normal force, smallest friction margin.
CONTACT_INITIAL = (0.0, 0.0, 0.0, math.inf, math.inf)


@njit(cache=True)
def fold_tasks(stats: np.ndarray, rows: np.ndarray, errors: np.ndarray, kappas: np.ndarray) -> None:
    """One tick of each task ``rows[i]``: its error norm ``errors[i]`` and κ ``kappas[i]``."""
    for i in range(rows.shape[0]):
        row, error, kappa = rows[i], errors[i], kappas[i]
        stats[row, 0] = error
        if error > stats[row, 1]:
            stats[row, 1] = error
        stats[row, 2] += error * error
        stats[row, 3] += 1.0
        if kappa > stats[row, 4]:
            stats[row, 4] = kappa


@njit(cache=True)
def fold_forces(stats: np.ndarray, rows: np.ndarray, references: np.ndarray, sensed: np.ndarray) -> None:
    """One tick of each internal-force coordinate ``rows[i]``: its reference and sensed value."""
    for i in range(rows.shape[0]):
        row, reference = rows[i], references[i]
        error = sensed[i] - reference
        stats[row, 0] += error * error
        if abs(error) > stats[row, 1]:
            stats[row, 1] = abs(error)
        stats[row, 2] += 1.0
        if reference < stats[row, 3]:
            stats[row, 3] = reference
        if reference > stats[row, 4]:
            stats[row, 4] = reference


@njit(cache=True)
def fold_contacts(stats: np.ndarray, rows: np.ndarray, normal_forces: np.ndarray, margins: np.ndarray) -> None:
    """One tick of each contact ``rows[i]``: its sensed normal force and friction margin."""
    for i in range(rows.shape[0]):
        row, normal, margin = rows[i], normal_forces[i], margins[i]
        stats[row, 0] += 1.0
        if normal <= 0.0:
            stats[row, 1] += 1.0
        if normal > 0.0 and margin < 0.0:
            stats[row, 2] += 1.0
        if normal < stats[row, 3]:
            stats[row, 3] = normal
        if margin < stats[row, 4]:
            stats[row, 4] = margin


def load_kernels() -> None:
    """Compile or load the fold kernels now, for the arrays a tick passes."""
    stats, rows, values = np.zeros((1, 5)), np.zeros(1, dtype=np.int64), np.zeros(1)
    fold_tasks(stats, rows, values, values)
    fold_forces(stats, rows, values, values)
    fold_contacts(stats, rows, values, values)


class StatsRows:
    """Running statistics by name, a row each (``initial`` its starting values), in one array
    that grows as names appear."""

    def __init__(self, initial: tuple[float, ...]) -> None:
        self.initial = initial
        self.array = np.zeros((0, len(initial)))
        self.index: dict[str, int] = {}
        self._rows: dict[tuple[str, ...], np.ndarray] = {}

    def rows(self, names: tuple[str, ...]) -> np.ndarray:
        """The rows of ``names``, in order (rows added for new names)."""
        rows = self._rows.get(names)
        if rows is None:
            new = [name for name in dict.fromkeys(names) if name not in self.index]
            if new:
                first = len(self.index)
                self.index.update({name: first + k for k, name in enumerate(new)})
                self.array = np.vstack((self.array, np.tile(self.initial, (len(new), 1))))
            rows = self._rows[names] = np.array([self.index[name] for name in names], dtype=np.int64)
        return rows

    def fold(self, kernel: Callable[..., None], names: tuple[str, ...], first: np.ndarray,
             second: np.ndarray) -> None:
        """One tick of ``names``: ``kernel`` (:func:`fold_tasks`, ...) folds their values in."""
        rows = self.rows(names)  # before reading the array: it may grow it
        kernel(self.array, rows, first, second)

    def items(self) -> list[tuple[str, np.ndarray]]:
        """(name, its row) in the order the names first appeared."""
        return [(name, self.array[row]) for name, row in self.index.items()]


@dataclass
class TaskStats:
    """A task's error and κ over the ticks it ran."""

    err_final: float = 0.0
    err_max: float = 0.0
    sum_sq: float = 0.0
    count: int = 0
    cond_max: float = 1.0

    @classmethod
    def from_row(cls, row: np.ndarray) -> TaskStats:
        final, largest, sum_sq, count, cond_max = row.tolist()
        return cls(final, largest, sum_sq, int(count), cond_max)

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

    @classmethod
    def from_row(cls, row: np.ndarray) -> ForceStats:
        sum_sq, largest, count, ref_min, ref_max = row.tolist()
        return cls(sum_sq, largest, int(count), ref_min, ref_max)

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

    @classmethod
    def from_row(cls, row: np.ndarray) -> ContactStats:
        ticks, lost, slipping, normal_min, margin_min = row.tolist()
        return cls(int(ticks), int(lost), int(slipping), normal_min, margin_min)

    def as_dict(self) -> dict[str, float]:
        return {"ticks": self.ticks, "lost_ticks": self.lost_ticks, "slipping_ticks": self.slipping_ticks,
                "normal_force_min": self.normal_force_min, "friction_margin_min": self.friction_margin_min}
