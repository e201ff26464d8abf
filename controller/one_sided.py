"""Active set of one-sided task rows (repulsion fields: obstacles, self collisions; seed Sec. 3.3).

A one-sided level's rows are lower bounds ``ẍ >= a_ref``. The engine solves the levels without
them, then enforces (holds with equality) every row the resulting motion violates, re-solves,
and repeats until no further row is violated: rows are only ever added, so this ends within as
many passes as there are bound rows. A row holds by itself or is enforced; a row the motion
satisfies is never held, so moving away from an obstacle is never held back, row by row (one
obstacle of a level can be enforced while another is not).
"""

from __future__ import annotations

import numpy as np

from wbosc.controller.task_level import LevelResult, TaskLevel


def initial_selection(levels: list[TaskLevel]) -> list[np.ndarray | None]:
    """Per level: None for an ordinary level, else the mask of its enforced rows (none yet)."""
    return [np.zeros(level.jacobian.shape[0], dtype=bool) if level.one_sided else None for level in levels]


def bound_rows(levels: list[TaskLevel]) -> int:
    return sum(level.jacobian.shape[0] for level in levels if level.one_sided)


def enforced_levels(levels: list[TaskLevel], selected: list[np.ndarray | None]) -> list[TaskLevel]:
    """The levels to solve: ordinary ones whole, one-sided ones reduced to their enforced rows
    (left out when none is, ``TaskLevel.rows``)."""
    active = []
    for level, rows in zip(levels, selected):
        if rows is None or (rows.size and rows.all()):
            active.append(level)
        elif rows.any():
            active.append(level.rows(rows))
    return active


def add_violated_rows(levels: list[TaskLevel], selected: list[np.ndarray | None], acceleration: np.ndarray) -> bool:
    """Enforce the bound rows the generalized acceleration ``acceleration`` violates; True when
    a row was added."""
    added = False
    for level, rows in zip(levels, selected):
        if rows is not None:
            new = (level.jacobian @ acceleration + level.drift < level.reference) & ~rows
            if new.any():
                rows |= new
                added = True
    return added


def has_free_rows(selected: list[np.ndarray | None]) -> bool:
    """True when some bound row in its band is not enforced this tick."""
    return any(rows is not None and not rows.all() for rows in selected)


def level_diagnostics(levels: list[TaskLevel], selected: list[np.ndarray | None], solved: list[LevelResult],
                      band: tuple[np.ndarray, np.ndarray] | None, n_actuated: int) -> list[LevelResult]:
    """One result per input level: forces and torques of the solve (zero for bound rows not
    enforced; a one-sided level with none is reported inactive); κ and rank (Eq 45) from
    ``band`` (κ and rank per level of all levels with every bound row), when some bound row
    was not enforced, so a row entering or leaving the active set leaves the κ seen by lower
    levels (and by infeasibility transitions) unchanged."""
    computed = iter(solved)  # one per level solved, in order
    results = []
    for k, (level, rows) in enumerate(zip(levels, selected)):
        dim = level.jacobian.shape[0]
        if rows is None or (rows.size and rows.all()):
            result = next(computed)
        elif rows.any():
            partial = next(computed)
            force = np.zeros(dim)
            force[rows] = partial.force
            result = LevelResult(level.name, dim, partial.condition_number, partial.rank, force, partial.torque)
        else:
            result = LevelResult(level.name, dim, 1.0, 0, np.zeros(dim), np.zeros(n_actuated), active=False)
        if band is not None:
            result.condition_number, result.rank = float(band[0][k]), int(band[1][k])
        results.append(result)
    return results
