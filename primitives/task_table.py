"""A primitive's standard tasks evaluated in one compiled call.

A primitive whose rows are kept stacked (``LevelStack``) evaluates every task of a standard type
(CoM, position, orientation, gaze, posture: those with a ``ROW_KIND``) with one call of
``evaluate_table``, instead of one compiled call per task (about 3 µs each, mostly the call: its
sixteen arguments). For that the tasks' goals, feedforward and gains live in one table: each
task's attributes (``goal``, ``goal_velocity``, ``goal_acceleration``, ``policy.kp``, ``policy.kd``,
``policy.cap``) are views of it, written in place (``bound_arrays``). Its rows, error and velocity
error are written where ``Task.evaluate_into`` writes them, with the same compiled evaluation
(``point_rows``, ``orientation_rows``, ``gaze_task_rows``, ``joint_rows``): the same numbers.

A task moved to another primitive's table (a state entered that keeps it) is bound there; a
table finds its tasks bound elsewhere at its next evaluation and takes them back.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import NamedTuple

import numpy as np

from wbosc.controller.frame_kinematics import frame_views
from wbosc.controller.kernel_cache import njit
from wbosc.controller.robot_model import RobotModel
from wbosc.controller.stack_layout import StackArrays, stack_views
from wbosc.controller.work_arrays import WorkArrays, block, int_matrix, int_vector, matrix, vector
from wbosc.primitives.bound_arrays import bind, bound_to
from wbosc.primitives.row_kinds import COM, GAZE, ORIENTATION, POSITION
from wbosc.primitives.task import Task
from wbosc.primitives.tasks.gaze_task import gaze_task_rows
from wbosc.primitives.tasks.orientation_task import orientation_rows
from wbosc.primitives.tasks.point_rows import point_rows
from wbosc.primitives.tasks.posture_task import joint_rows

#: Columns of ``TableArrays.entries``: kind, tracked-frame slot, first parameter, goal size, rows,
#: first stack row (-1: the residual posture), first error entry, first index.
KIND, SLOT, PARAMETERS, GOAL, DIM, ROW, ERROR, INDEX = range(8)


class TableArrays(NamedTuple):
    """The table: per task its goal, goal velocity and acceleration, kp, kd, velocity cap and
    extra parameters (a gaze axis) in ``parameters``; its entry; its row indices (the CoM's axes,
    a posture's joints, a position's 0 1 2); its error and velocity error; the posture's rows."""

    parameters: np.ndarray  # (P,)
    errors: np.ndarray  # (2, E) error, velocity error
    posture_jacobian: np.ndarray  # (p, nv) the residual posture's rows (the engine takes its reference only)
    posture_drift: np.ndarray  # (p,)
    entries: np.ndarray  # (tasks, 8) int, columns above
    indices: np.ndarray  # (I,) int


@njit(cache=True)
def _table_views(floats: np.ndarray, ints: np.ndarray, table: np.ndarray) -> TableArrays:
    return TableArrays(vector(floats, table, 0), matrix(floats, table, 1), matrix(floats, table, 2),
                       vector(floats, table, 3), int_matrix(ints, table, 4), int_vector(ints, table, 5))


@njit(cache=True)
def evaluate_table(frames: tuple, q: np.ndarray, v: np.ndarray, table: tuple, stack: tuple) -> None:
    """Every task of the table: rows, drift and reference into the stack (the posture's reference
    into the stack's ``posture_reference``), error and velocity error into the table."""
    kinematics, arrays, rows = frame_views(*frames), _table_views(*table), stack_views(*stack)
    parameters = arrays.parameters
    for t in range(arrays.entries.shape[0]):
        entry = arrays.entries[t]
        kind, slot, start, size, dim = entry[KIND], entry[SLOT], entry[PARAMETERS], entry[GOAL], entry[DIM]
        goal = parameters[start : start + size]
        start += size
        goal_velocity, goal_acceleration = parameters[start : start + dim], parameters[start + dim : start + 2 * dim]
        kp, kd = parameters[start + 2 * dim : start + 3 * dim], parameters[start + 3 * dim : start + 4 * dim]
        cap = parameters[start + 4 * dim]
        extra = parameters[start + 4 * dim + 1 :]
        row = entry[ROW]
        if row >= 0:
            jacobian, drift = rows.jacobian[row : row + dim], rows.drift[row : row + dim]
            reference = rows.reference[row : row + dim]
        else:
            jacobian, drift = arrays.posture_jacobian[:dim], arrays.posture_drift[:dim]
            reference = rows.posture_reference[:dim]
        error, velocity_error = arrays.errors[0, entry[ERROR] : entry[ERROR] + dim], \
            arrays.errors[1, entry[ERROR] : entry[ERROR] + dim]
        indices = arrays.indices[entry[INDEX] : entry[INDEX] + dim]
        if kind == COM:
            point_rows(goal, kinematics.com, indices, kinematics.com_jacobian, kinematics.com_drift, v, kp, kd,
                       goal_velocity, goal_acceleration, cap, jacobian, drift, reference, error, velocity_error)
        elif kind == POSITION:
            point_rows(goal, kinematics.positions[slot], indices, kinematics.jacobians[slot], kinematics.drifts[slot],
                       v, kp, kd, goal_velocity, goal_acceleration, cap, jacobian, drift, reference, error,
                       velocity_error)
        elif kind == ORIENTATION:
            orientation_rows(block(goal, 3, 3), kinematics.rotations[slot], kinematics.jacobians[slot],
                             kinematics.drifts[slot], v, kp, kd, goal_velocity, goal_acceleration, cap, jacobian, drift,
                             reference, error, velocity_error)
        elif kind == GAZE:
            gaze_task_rows(kinematics.rotations[slot], kinematics.positions[slot], extra[:3], goal,
                           kinematics.jacobians[slot], kinematics.drifts[slot], v, kp, kd, goal_velocity,
                           goal_acceleration, cap, jacobian, drift, reference, error, velocity_error)
        else:
            joint_rows(goal, q, v, indices, kp, kd, goal_velocity, goal_acceleration, cap, jacobian, drift, reference,
                       error, velocity_error)


class TaskTable:
    """The standard tasks of one stack, bound to one table (module docstring).

    ``placed``: each task with the first row of its block in ``stack`` (None for the residual
    posture, whose reference goes to the stack's ``posture_reference``)."""

    def __init__(self, placed: Sequence[tuple[Task, int | None]], robot: RobotModel, stack: WorkArrays) -> None:
        self.tasks = [task for task, _ in placed]
        self.stack = stack
        entries, parameters = [], []
        indices: list[int] = []
        start = errors = 0
        for task, row in placed:
            slot, task_indices, extra = task.table_entry(robot)  # type: ignore[attr-defined]  # standard tasks (ROW_KIND) define it
            size, dim = int(np.asarray(task.goal).size), task.dim
            entries.append((task.ROW_KIND, slot, start, size, dim, -1 if row is None else row, errors,
                            len(indices)))
            start += size + 4 * dim + 1 + len(extra)
            errors += dim
            parameters.append(extra)
            indices.extend(int(index) for index in task_indices)
        posture = max([task.dim for task, row in placed if row is None], default=0)
        self.work = WorkArrays((TableArrays, {
            "parameters": (float, (start,)), "errors": (float, (2, errors)),
            "posture_jacobian": (float, (posture, robot.nv)), "posture_drift": (float, (posture,)),
            "entries": (int, (len(entries), 8)), "indices": (int, (len(indices),))}))
        views = self.work.views[TableArrays]
        views.entries[:] = np.array(entries, dtype=np.int64).reshape(len(entries), 8)
        views.indices[:] = indices
        rows = stack.views[StackArrays]
        self._views = []  # per task: its error, velocity error and reference views
        for task, entry, extra in zip(self.tasks, views.entries, parameters):
            start, size, dim, row = int(entry[PARAMETERS]), int(entry[GOAL]), int(entry[DIM]), int(entry[ROW])
            tail = start + size + 4 * dim
            views.parameters[tail + 1 : tail + 1 + len(extra)] = extra
            error = views.errors[:, int(entry[ERROR]) : int(entry[ERROR]) + dim]
            reference = rows.posture_reference[:dim] if row < 0 else rows.reference[row : row + dim]
            self._views.append((error[0], error[1], reference))
            self._bind(task, views.parameters, entry)

    def _bind(self, task: Task, parameters: np.ndarray, entry: np.ndarray) -> None:
        """Bind the task's goal, feedforward and gains to the table (their values copied in)."""
        start, size, dim = int(entry[PARAMETERS]), int(entry[GOAL]), int(entry[DIM])
        goal = parameters[start : start + size].reshape(np.asarray(task.goal).shape)
        start += size
        bind(task, "goal", goal, self)
        bind(task, "goal_velocity", parameters[start : start + dim], self)
        bind(task, "goal_acceleration", parameters[start + dim : start + 2 * dim], self)
        bind(task.policy, "kp", parameters[start + 2 * dim : start + 3 * dim], self)
        bind(task.policy, "kd", parameters[start + 3 * dim : start + 4 * dim], self)
        bind(task.policy, "cap", parameters[start + 4 * dim : start + 4 * dim + 1], self)

    def evaluate(self, robot: RobotModel) -> None:
        """Every task's rows into the stack, in one compiled call; each task's ``error``,
        ``velocity_error`` and ``reference`` then are views of the table and the stack (rewritten by
        the next evaluation: copy to keep)."""
        for index, task in enumerate(self.tasks):
            if not task.goal_set:
                task.check_goal_set()  # raises
            if bound_to(task) is not self or bound_to(task.policy) is not self:  # bound by another table since
                views = self.work.views[TableArrays]
                self._bind(task, views.parameters, views.entries[index])
        evaluate_table(robot.frame_work.arrays, robot.q, robot.v, self.work.arrays, self.stack.arrays)
        for task, (error, velocity_error, reference) in zip(self.tasks, self._views):
            task.error, task.velocity_error, task.reference = error, velocity_error, reference
