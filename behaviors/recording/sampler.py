"""What a recorded tick holds, read from the runner into a tick block on the servo thread.

Per sample (the columns of :class:`~wbosc.behaviors.recording.blocks.BlockBuilder`):

* ``tick`` (the servo tick's number: the plant's time over its step, 1 after the first tick),
  ``time`` (s, after the tick);
* the robot: ``q`` (nq), ``v`` (nv) as the plant senses them (Pinocchio conventions), ``tau`` the
  torques sent (N m, float64: exactly what was sent), ``com`` (m, world), ``at_limit`` per joint
  (-1 lower, +1 upper, 0 clear);
* what a viewer draws: ``body_pos`` / ``body_quat`` (float32, world, wxyz) of the plant's drawn
  bodies (the meshes of the recording's ``scene`` attachment, in its order), ``object_pos`` /
  ``object_quat`` of the scene objects (:meth:`Plant.object_pose`);
* per task of the active primitive: ``goal:<task>`` and ``value:<task>`` (its goal vector and
  where the task is, same parameterisation), ``err:<task>`` (the norm of its task-space error)
  and ``kappa:<task>`` (κ of its level, Eq 45);
* per active contact (``layout.contacts``): the controller's estimated wrench ``wrench`` (world,
  on the robot, at the contact's anchor; a point contact's moment rows are zero), ``cop`` (world),
  ``normal_force``, ``friction_ratio`` (|f_t| / f_n, Eq 28), the surface ``normal`` and the wrench
  the plant sensed, ``sensed_wrench``;
* per internal-force coordinate (``layout.internal``): ``fint_ref``, ``fint_model`` (Eq 50),
  ``fint_sensed`` (NaN when the plant senses none) and ``fint_correction`` (the closed loop's);
* ``feasible`` (the internal-force request, Eq 18-30), ``fault`` (the engine refused its
  command), ``saturated`` (per joint).

A tick in safe mode has a layout with ``safe: true`` and the robot's columns only. Everything
but ``time`` and ``tau`` is float32 (what viewers and plots need; the exact state a run resumes
from is in the checkpoints): a 200 Hz recording of reach.yaml takes about a third of the bytes it
would in float64.
"""

from __future__ import annotations

import numpy as np

from wbosc.behaviors.recording.blocks import BlockBuilder, Column
from wbosc.behaviors.runtime.runner import BehaviorRunner
from wbosc.controller.contact_estimates import COP_WORLD, NORMAL, RATIO
from wbosc.controller.torque_command import TorqueCommand

F32 = "<f4"


def _layout(runner: BehaviorRunner, command: TorqueCommand | None) -> dict:
    if command is None:
        return {"state": runner.current_state, "safe": True, "tasks": [], "contacts": [], "internal": []}
    tasks = [[task.name, task.TYPE, int(task.goal_size), int(task.dim), bool(task.GOAL_IS_POINT and task.HAS_GOAL)]
             for task in runner.tasks()]
    contacts = list(command.estimate_arrays[0].names) if command.estimate_arrays else []
    return {"state": runner.current_state, "safe": False, "tasks": tasks, "contacts": contacts,
            "internal": list(command.internal_labels)}


def _columns(layout: dict, nq: int, nv: int, joints: int, bodies: int, objects: int) -> list[Column]:
    columns = [Column("tick", "<i8"), Column("time", "<f8"), Column("q", F32, (nq,)), Column("v", F32, (nv,)),
               Column("tau", "<f8", (joints,)), Column("com", F32, (3,)), Column("at_limit", "|i1", (joints,)),
               Column("body_pos", F32, (bodies, 3)), Column("body_quat", F32, (bodies, 4)),
               Column("object_pos", F32, (objects, 3)), Column("object_quat", F32, (objects, 4))]
    if layout["safe"]:
        return columns
    columns += [Column("feasible", "|i1"), Column("fault", "|i1"), Column("saturated", "|i1", (joints,))]
    for name, _, goal_size, _dim, _ in layout["tasks"]:
        columns += [Column(f"goal:{name}", F32, (goal_size,)), Column(f"value:{name}", F32, (goal_size,)),
                    Column(f"err:{name}", F32), Column(f"kappa:{name}", F32)]
    k, m = len(layout["contacts"]), len(layout["internal"])
    if k:
        columns += [Column("wrench", F32, (k, 6)), Column("cop", F32, (k, 3)), Column("normal_force", F32, (k,)),
                    Column("friction_ratio", F32, (k,)), Column("normal", F32, (k, 3)),
                    Column("sensed_wrench", F32, (k, 6))]
    if m:
        columns += [Column(name, F32, (m,)) for name in ("fint_ref", "fint_model", "fint_sensed", "fint_correction")]
    return columns


class TickSampler:
    """Fills tick blocks from a runner: :meth:`add` after each tick, every ``every``-th recorded.

    ``capacity``: samples per block at most (a block also ends with its layout)."""

    def __init__(self, runner: BehaviorRunner, body_ids: np.ndarray, every: int, capacity: int) -> None:
        self.runner = runner
        self.body_ids = np.asarray(body_ids, dtype=int)
        self.every = every
        self.capacity = capacity
        self.objects = runner.plant.object_names()
        self.ticks = 0  # ticks seen since the recording started
        self.block: BlockBuilder | None = None
        self._key: tuple = ()

    def add(self, command: TorqueCommand | None) -> BlockBuilder | None:
        """Count the tick just run (``command``: what it sent, None in safe mode) and sample it if
        it is due; returns a block that this sample closed (full, or its layout ended), else None."""
        self.ticks += 1
        if (self.ticks - 1) % self.every:
            return None
        runner = self.runner
        key = (runner.current_state, command is None, id(runner.primitive),
               len(command.internal_labels) if command is not None else 0,
               len(command.estimate_arrays[0].contacts) if command is not None and command.estimate_arrays else 0)
        finished = None
        if self.block is not None and (key != self._key or self.block.full):
            finished, self.block = self.block, None
        if self.block is None:
            layout = _layout(runner, command)
            robot = runner.robot
            self.block = BlockBuilder(layout, _columns(layout, robot.nq, robot.nv, robot.n_actuated, len(self.body_ids),
                                                       len(self.objects)), self.capacity)
            self._key = key
        self._fill(self.block.row(), command)
        return finished

    def take(self) -> BlockBuilder | None:
        """The block being filled, if it has samples (the run ends)."""
        block, self.block = self.block, None
        return block if block is not None and block.count else None

    def _fill(self, row: dict[str, np.ndarray], command: TorqueCommand | None) -> None:
        runner, robot = self.runner, self.runner.robot
        row["tick"][0] = round(runner.time / runner.dt)
        row["time"][0] = runner.time
        row["q"][:] = robot.q
        row["v"][:] = robot.v
        torques = command.torques if command is not None else runner.last_torques
        row["tau"][:] = 0.0 if torques is None else torques
        row["com"][:] = robot.com()
        limits = row["at_limit"]
        limits[:] = 0
        for joint, side in runner.joints_at_limit():
            limits[robot.joint_index(joint)] = -1 if side == "lower" else 1
        positions, quats = runner.plant.body_poses(self.body_ids)
        row["body_pos"][:] = positions
        row["body_quat"][:] = quats
        for i, name in enumerate(self.objects):
            position, quat = runner.plant.object_pose(name)
            row["object_pos"][i] = position
            row["object_quat"][i] = quat
        if command is None:
            return
        row["feasible"][0] = command.plan is None or command.plan.feasible
        row["fault"][0] = command.fault is not None
        row["saturated"][:] = command.saturated
        kappas = runner.condition_numbers
        for task in runner.tasks():
            name = task.name
            if task.HAS_GOAL:
                row[f"goal:{name}"][:] = task.goal_vector()
                row[f"value:{name}"][:] = task.current_value(robot)
            row[f"err:{name}"][0] = task.error_norm
            row[f"kappa:{name}"][0] = kappas.get(name, 1.0)
        if command.estimate_arrays and "wrench" in row:
            geometry, wrenches, table, _ = command.estimate_arrays
            wrench = row["wrench"]
            wrench[:] = 0.0
            for i, rows in enumerate(geometry.row_slices):
                wrench[i, : rows.stop - rows.start] = wrenches[rows]
            row["cop"][:] = table[:, COP_WORLD : COP_WORLD + 3]
            row["normal_force"][:] = table[:, NORMAL]
            row["friction_ratio"][:] = table[:, RATIO]
            row["normal"][:] = geometry.rotations[:, :, 2]
            row["sensed_wrench"][:] = command.sensed_arrays[1] if command.sensed_arrays is not None else np.nan
        if "fint_ref" in row:
            row["fint_ref"][:] = command.internal_reference
            row["fint_model"][:] = command.internal_forces
            sensed = command.internal_sensed
            row["fint_sensed"][:] = sensed if sensed.shape == command.internal_reference.shape else np.nan
            correction = command.internal_correction
            row["fint_correction"][:] = correction if correction.shape == command.internal_reference.shape else 0.0
