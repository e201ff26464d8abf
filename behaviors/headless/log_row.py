"""The columns of ``log.csv`` and the values of one of its rows.

One row per recorded tick, with these columns:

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
* ``support_scale``: the factor the support governor scaled the motion references by that tick
  (1: as asked; below 1 when a sole would have tipped, :mod:`~wbosc.controller.support_governor`);
* ``tau:<joint>`` commanded torque (N m);
* ``at_limit``: the joints at a position limit in that tick (``joint:lower``/``joint:upper``,
  ``;``-separated; empty when none), as sensed on the plant;
* ``blocked``: the tasks blocked in that tick with the joints blocking them
  (``task:joint+joint``, ``;``-separated; empty when none; :mod:`wbosc.behaviors.runtime.blocked`).

A row's columns follow from its shape: the state's tasks (which have a goal, which are
infeasible), the contact sets, the internal-force coordinates. :class:`LogRows` makes the column
list of each shape once and gathers a row's values in a list, in that order: no dictionary of
~200 entries a row (half of what a log row cost).
"""

from __future__ import annotations

from collections.abc import Hashable

import numpy as np

from wbosc.behaviors.headless.csv_stream import MAX_LAYOUTS, RowLayout
from wbosc.behaviors.runtime.runner import BehaviorRunner
from wbosc.controller.contact_estimates import COP_WORLD, NORMAL
from wbosc.controller.torque_command import TorqueCommand

#: The columns of ``log.csv`` that hold text; every other column holds numbers (an empty cell: NaN).
TEXT_COLUMNS = frozenset({"state", "at_limit", "blocked"})
#: The estimate table's columns a row takes per contact: normal force, CoP x and y (world).
_CONTACT_COLUMNS = [NORMAL, COP_WORLD, COP_WORLD + 1]
_WRENCH_AXES = ("fx", "fy", "fz", "mx", "my", "mz")


def is_text_column(name: str) -> bool:
    """Whether a ``log.csv`` column holds text (the state's name, the joints at a limit) rather
    than numbers: readers use this instead of guessing from the values."""
    return name in TEXT_COLUMNS


def goal_components(columns: list[str], task: str) -> list[str]:
    """The goal-vector components that ``log.csv``'s ``columns`` hold for ``task``, in order."""
    suffix = f":{task}"
    return [name[len("goal_"):-len(suffix)] for name in columns if name.startswith("goal_") and name.endswith(suffix)]


class LogRows:
    """Builds ``log.csv`` rows of a run: :meth:`row` gives a row's layout and values."""

    def __init__(self, joint_names: list[str]) -> None:
        self._torque_keys = [f"tau:{joint}" for joint in joint_names]
        self._layouts: dict[Hashable, RowLayout] = {}

    def row(self, runner: BehaviorRunner, command: TorqueCommand, kappas: dict[str, float],
            internal: tuple[list[float], list[float] | None],
            sensed_contacts: tuple[tuple[str, ...], np.ndarray, np.ndarray]) -> tuple[RowLayout, list[object]]:
        """The row of the tick that produced ``command`` (``kappas`` by task; ``internal``: the
        internal forces' references and sensed values (None when not sensed); ``sensed_contacts``:
        the sensed contacts' names, normal forces and friction margins)."""
        values: list[object] = [round(runner.time, 6), runner.current_state]
        tasks: list[tuple[str, int, tuple[str, ...] | None, int]] = []
        for task in runner.tasks():
            name = task.name
            values += (task.error_norm, kappas.get(name, 1.0))
            weakest = runner.uncontrollable(name)[:1, :3].ravel().tolist()
            values += weakest
            labels, count = None, 0
            if task.HAS_GOAL and task.goal_set:
                goals = np.asarray(task.goal_vector(), dtype=float).tolist()
                actuals = np.asarray(task.compared_value(runner.robot), dtype=float).tolist()
                labels = task.goal_labels()
                pairs = [value for pair in zip(goals, actuals) for value in pair]
                count = min(len(pairs), 2 * len(labels))
                values += pairs[:count]
            tasks.append((name, len(weakest), labels, count))
        values += runner.robot.com().tolist()
        estimates = command.estimate_arrays
        contacts: tuple[str, ...] = ()
        if estimates is not None:
            contacts = estimates[0].names
            values += estimates[2][:, _CONTACT_COLUMNS].ravel().tolist()
        sensed_names, normal_forces, margins = sensed_contacts
        if sensed_names:
            wrenches = command.sensed_arrays[1]  # type: ignore[index]  # sensed contacts come with their wrenches
            for wrench, normal, margin in zip(wrenches.tolist(), normal_forces.tolist(), margins.tolist()):
                values += wrench
                values += (normal, margin)
        labels = command.internal_labels
        model = command.internal_forces.tolist()
        forces = min(len(labels), len(model))
        reference, sensed = internal
        for i in range(forces):
            values += (reference[i], model[i]) if sensed is None else (reference[i], model[i], sensed[i])
        if command.plan is not None:
            values.append(int(command.plan.feasible))
        values.append(command.support_scale)
        values += command.torques.tolist()
        values.append(";".join(f"{joint}:{side}" for joint, side in runner.joints_at_limit()))
        values.append(";".join(f"{task}:{'+'.join(joints)}" for task, joints in runner.blocked_tasks.items()))
        shape = (tuple(tasks), contacts, sensed_names, labels[:forces], sensed is not None, command.plan is not None)
        layout = self._layouts.get(shape)
        if layout is None:
            layout = self._layout(*shape)
        return layout, values

    def _layout(self, tasks: tuple[tuple[str, int, tuple[str, ...] | None, int], ...], contacts: tuple[str, ...],
                sensed_contacts: tuple[str, ...], labels: tuple[str, ...], sensed: bool, plan: bool) -> RowLayout:
        """The columns of rows of this shape (see :meth:`row`), kept."""
        keys = ["time", "state"]
        for name, weakest, goal_labels, count in tasks:
            keys += (f"err:{name}", f"kappa:{name}")
            keys += [f"uncontrollable_{axis}:{name}" for axis in "xyz"][:weakest]
            if goal_labels is not None:
                keys += [key for label in goal_labels for key in (f"goal_{label}:{name}",
                                                                  f"actual_{label}:{name}")][:count]
        keys += ("com_x", "com_y", "com_z")
        for contact in contacts:
            keys += (f"fn:{contact}", f"cop_x:{contact}", f"cop_y:{contact}")
        for contact in sensed_contacts:
            keys += [f"sensed_{axis}:{contact}" for axis in _WRENCH_AXES]
            keys += (f"sensed_fn:{contact}", f"friction_margin:{contact}")
        for label in labels:
            keys += (f"fint_ref:{label}", f"fint_model:{label}") + ((f"fint_sensed:{label}",) if sensed else ())
        if plan:
            keys.append("feasible")
        keys.append("support_scale")
        keys += self._torque_keys
        keys += ("at_limit", "blocked")
        layout = RowLayout(tuple(keys), (1, len(keys) - 2, len(keys) - 1))
        if len(self._layouts) >= MAX_LAYOUTS:
            self._layouts.clear()
        self._layouts[(tasks, contacts, sensed_contacts, labels, sensed, plan)] = layout
        return layout
