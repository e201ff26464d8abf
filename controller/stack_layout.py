"""Where a stack of priority levels lives, preallocated per stack shape so that a tick allocates
nothing (:mod:`wbosc.controller.work_arrays`): the levels' rows stacked in priority order
(``StackArrays``; ``LevelStack``, whose levels are views of them that the tasks rewrite every
tick) and the recursion's level operators, outputs and scratch (``LevelWork``), which the kernels
of :mod:`wbosc.controller.prioritized_control` read and write.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from wbosc.controller.kernel_cache import njit
from wbosc.controller.task_level import TaskLevel
from wbosc.controller.work_arrays import WorkArrays, int_matrix, int_vector, matrix, vector


class StackArrays(NamedTuple):
    """Every level's rows stacked in priority order, and the residual posture's reference."""

    jacobian: np.ndarray  # (m, nv)
    drift: np.ndarray  # (m,) J̇ v
    reference: np.ndarray  # (m,) a_ref or forces
    posture_reference: np.ndarray  # (n,) joint accelerations of the residual posture (Eq 35)
    level_ends: np.ndarray  # (levels,) int: one past each level's last row
    force_control: np.ndarray  # (levels,) int: 1 for a force-controlled level (Eq 42)


def stack_arrays(rows: Sequence[int], force_control: Sequence[bool], nv: int) -> WorkArrays:
    """Zeroed ``StackArrays`` for levels of these row counts, in priority order."""
    levels, m = len(rows), int(sum(rows))
    work = WorkArrays((StackArrays, {"jacobian": (float, (m, nv)), "drift": (float, (m,)), "reference": (float, (m,)),
                                     "posture_reference": (float, (nv - 6,)), "level_ends": (int, (levels,)),
                                     "force_control": (int, (levels,))}))
    views = work.views[StackArrays]
    views.level_ends[:] = np.cumsum(rows, dtype=np.int64)
    views.force_control[:] = np.asarray(force_control, dtype=np.int64)
    return work


@njit(cache=True)
def stack_views(floats: np.ndarray, ints: np.ndarray, table: np.ndarray) -> StackArrays:
    """``StackArrays`` of a ``stack_arrays`` buffer."""
    return StackArrays(matrix(floats, table, 0), vector(floats, table, 1), vector(floats, table, 2),
                       vector(floats, table, 3), int_vector(ints, table, 4), int_vector(ints, table, 5))


class LevelWork(NamedTuple):
    """The level operators of a stack (``level_operators_into``), its recursion's outputs
    (``level_torques_into``) and their scratch; ``widest``: the most rows of one level."""

    J_star_phi: np.ndarray  # (m, n) J*_k Φ = J_k Ψ Uᵀ
    J_star: np.ndarray  # (m, n) Eq 15
    J_prec: np.ndarray  # (m, n) J*_{k|prec(k)}, Eq 36
    J_prec_phi: np.ndarray  # (m, n) J*_{k|prec(k)} Φ
    Jbar_T: np.ndarray  # (m, n) J̄*_{k|prec(k)}ᵀ = Λ* J*_{k|prec(k)} Φ
    inertias: np.ndarray  # (levels, widest²) Λ*_{k|prec(k)}, row-major rows × rows
    kappas: np.ndarray  # (levels,) κ, Eq 45
    free_acceleration: np.ndarray  # (m,) ẍ_{k,0} = J_k ϑ̇_0 + J̇_k v
    coupling: np.ndarray  # (widest · m,) scratch: J*_k J̄*_{<k}
    square: np.ndarray  # (4, widest²) scratch
    residual: np.ndarray  # (2, n) scratch: the posture's residual and torque
    rows: np.ndarray  # (m,) scratch
    transposed: np.ndarray  # (n · max(m, 1),) scratch: the right-hand sides of a solve, by column
    columns: np.ndarray  # (m, nv) int: the nonzero columns of each stacked row
    counts: np.ndarray  # (m,) int
    ranks: np.ndarray  # (levels,) int: directions kept


#: Table rows of a ``LevelWork`` (a buffer's next record starts after them).
LEVEL_FIELDS = len(LevelWork._fields)


def level_work_shapes(rows: Sequence[int], nv: int) -> dict[str, tuple[type, tuple[int, ...]]]:
    """The ``LevelWork`` layout of levels with these row counts."""
    levels, m, n = len(rows), int(sum(rows)), nv - 6
    widest = max(rows, default=0)
    square = widest * widest
    return {"J_star_phi": (float, (m, n)), "J_star": (float, (m, n)), "J_prec": (float, (m, n)),
            "J_prec_phi": (float, (m, n)), "Jbar_T": (float, (m, n)), "inertias": (float, (levels, square)),
            "kappas": (float, (levels,)), "free_acceleration": (float, (m,)), "coupling": (float, (widest * m,)),
            "square": (float, (4, square)), "residual": (float, (2, n)), "rows": (float, (m,)),
            "transposed": (float, (n * max(m, 1),)),
            "columns": (int, (m, nv)), "counts": (int, (m,)), "ranks": (int, (levels,))}


@njit(cache=True)
def level_views(floats: np.ndarray, ints: np.ndarray, table: np.ndarray, base: int) -> LevelWork:
    """``LevelWork`` of a buffer whose table holds it from row ``base``."""
    return LevelWork(matrix(floats, table, base), matrix(floats, table, base + 1), matrix(floats, table, base + 2),
                     matrix(floats, table, base + 3), matrix(floats, table, base + 4), matrix(floats, table, base + 5),
                     vector(floats, table, base + 6), vector(floats, table, base + 7), vector(floats, table, base + 8),
                     matrix(floats, table, base + 9), matrix(floats, table, base + 10),
                     vector(floats, table, base + 11), vector(floats, table, base + 12),
                     int_matrix(ints, table, base + 13), int_vector(ints, table, base + 14),
                     int_vector(ints, table, base + 15))


@dataclass(eq=False)
class LevelStack:
    """Priority levels whose rows are kept stacked: ``levels`` are views of blocks of the arrays
    (``StackArrays``), which their tasks rewrite every tick (``Task.evaluate_into``), so that a
    tick allocates and stacks nothing. The engine takes the arrays as they are (and keeps its
    work arrays for them by the stack itself: compared by identity)."""

    levels: list[TaskLevel]
    work: WorkArrays  # ``stack_arrays``

    @property
    def arrays(self) -> StackArrays:
        return self.work.views[StackArrays]

    @property
    def jacobian(self) -> np.ndarray:
        return self.arrays.jacobian

    @property
    def level_ends(self) -> np.ndarray:
        return self.arrays.level_ends


def level_stack(shapes: list[tuple[str, int, bool]], nv: int) -> LevelStack:
    """A zeroed ``LevelStack`` for levels of (name, rows, force control), in priority order."""
    work = stack_arrays([rows for _, rows, _ in shapes], [force for _, _, force in shapes], nv)
    arrays = work.views[StackArrays]
    levels = []
    for (name, rows, force_control), end in zip(shapes, arrays.level_ends.tolist()):
        block = slice(end - rows, end)
        levels.append(TaskLevel(arrays.jacobian[block], arrays.drift[block], arrays.reference[block],
                                force_control=force_control, name=name))
    return LevelStack(levels, work)


def stack_into(levels: list[TaskLevel], arrays: StackArrays) -> None:
    """Copy the levels' rows into ``arrays`` (``stack_arrays`` of their row counts)."""
    start = 0
    for level in levels:
        end = start + level.jacobian.shape[0]
        arrays.jacobian[start:end] = level.jacobian
        arrays.drift[start:end] = level.drift
        arrays.reference[start:end] = level.reference
        start = end
