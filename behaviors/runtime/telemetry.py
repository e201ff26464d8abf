"""What a run shows: the JSON-able picture of a runner after a tick, for telemetry, GUIs and logs.

:func:`snapshot` is the ``TELEMETRY`` message's core (the wire protocol,
:mod:`wbosc.behaviors.live.protocol`, lists its keys); the contact and internal-force parts are
their own functions, each documented with the equations they report.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, cast

import numpy as np

from wbosc.behaviors.runtime.feasibility import is_infeasible
from wbosc.controller.torque_command import TorqueCommand
from wbosc.primitives.internal_force_control import InternalForceControl
from wbosc.primitives.task import Task

if TYPE_CHECKING:
    from wbosc.behaviors.runtime.runner import BehaviorRunner

#: Transition records a snapshot carries (the latest).
LOG_TAIL = 20


def internal_force_telemetry(control: InternalForceControl, command: TorqueCommand | None) -> dict:
    """The internal-force coordinates as tasks (reference, model estimate, sensed, error), the
    feedback gains and the feasibility of the last tick's request (Eq 18-30)."""
    plan = command.plan if command is not None else None
    return {
        "gains": {"kp": control.gains.kp, "ki": control.gains.ki, "limit": control.gains.limit},
        "coordinates": [
            {"label": c.label, "reference": c.reference, "model": c.model, "sensed": c.sensed,
             "error": c.error, "correction": c.correction}
            for c in control.coordinates()
        ],
        "feasible": plan.feasible if plan is not None else True,
        "violations": dict(plan.violations) if plan is not None else {},
        "applied_violations": dict(plan.applied_violations) if plan is not None else {},
        "applied_fraction": plan.applied_fraction if plan is not None else 1.0,
        "condition_number": (plan.condition_number if plan is not None and np.isfinite(plan.condition_number)
                             else None),
    }


def contact_snapshot(command: TorqueCommand, friction: float) -> tuple[list[dict], list[dict]]:
    """Per active contact: the controller's estimate (Eq 6, 16-17, 26-28: normal force, CoP,
    force, friction margin ``μ - |f_t| / f_n``, CoP margin, feasibility), the surface normal the
    controller uses (its support's, Eq 22) and the force the plant sensed on the contact body
    this tick (world, on the robot); and per contact pair the internal tension (Eq 50-51): its
    reference, the controller's estimate and the sensed ``W_int F_c,sensed`` row
    (``½ eᵀ(f_b - f_a)``, ``e`` the unit vector from a's anchor to b's). ``friction``: μ."""
    if not command.contacts:
        return [], []
    assert command.sensed_arrays is not None  # the runner always senses
    sensed = command.sensed_arrays[1]  # what the plant sensed for this command (the runner always senses)
    tensions = [{"pair": label.partition(":")[2], "reference": float(command.internal_reference[row]),
                 "estimate": float(command.internal_forces[row]), "sensed": float(command.internal_sensed[row])}
                for row, label in enumerate(command.internal_labels) if label.startswith("tension:")]
    rotations = cast(tuple, command.estimate_arrays)[0].rotations  # there are contacts: estimates exist
    return [{
        "name": estimate.name,
        "normal_force": estimate.normal_force,
        "cop": estimate.cop_world.tolist(),
        "force": np.round(estimate.wrench_world[:3], 3).tolist(),  # world, on the robot
        "sensed_force": np.round(wrench[:3], 3).tolist(),
        "normal": rotations[i][:, 2].tolist(),
        "friction": friction,
        "friction_margin": float(friction - estimate.friction_ratio),
        "cop_margin": estimate.cop_margin,
        "feasible": estimate.feasible,
    } for i, (estimate, wrench) in enumerate(zip(command.contacts, sensed))], tensions


def task_rows(runner: BehaviorRunner) -> list[dict]:
    """Each active task: type, priority level, the gains its policy really has, error, speed, the
    condition number of its level (Eq 45; None when infinite), whether that is above the skill's
    threshold for it and, while it is, the directions it cannot move in (seed Fig. 10) and its
    frame's position (where a GUI draws them), and the joints blocking it
    (:mod:`~wbosc.behaviors.runtime.blocked`)."""
    kappas = runner.condition_numbers
    blocked = runner.blocked_tasks
    rows = []
    for task in runner.tasks():
        kappa = kappas.get(task.name, 1.0)
        uncontrollable = runner.uncontrollable(task.name)
        rows.append({
            "name": task.name,
            "type": task.TYPE,
            "priority": runner.priority_of(task.name),
            "gains": {name: values.tolist() for name, values in task.policy.gains().items()},
            "error_norm": task.error_norm,
            "speed": task.speed,
            "condition_number": kappa if np.isfinite(kappa) else None,
            "infeasible": is_infeasible(kappa, runner.condition_limit(task.name)),
            "uncontrollable": np.round(uncontrollable, 4).tolist(),
            "at": _frame_position(runner, task) if len(uncontrollable) else None,
            "blocked": list(blocked.get(task.name, ())),  # the joints blocking it (empty: not blocked)
        })
    return rows


def _frame_position(runner: BehaviorRunner, task: Task) -> list[float] | None:
    """World position of a task's frame, for tasks on one frame (a hand's position task)."""
    frame = getattr(task, "frame", None)
    return runner.robot.frame_placement(frame).translation.tolist() if isinstance(frame, str) else None


def snapshot(runner: BehaviorRunner) -> dict:
    """JSON-able picture of the run for telemetry and GUIs."""
    command = runner.last_command
    contacts, tensions = (contact_snapshot(command, runner.robot.robot.friction_coefficient)
                          if command is not None else ([], []))
    plant = runner.plant
    objects = {}
    for name in plant.object_names():
        position, quat = plant.object_pose(name)
        objects[name] = {"pos": np.asarray(position).tolist(), "quat": np.asarray(quat).tolist()}
    trip = runner.trip
    return {
        "time": runner.time,
        "state": runner.current_state,
        "time_in_state": runner.time_in_state,
        "pending": runner.pending,
        "paused": runner.paused,
        "step_by_step": runner.step_by_step,
        "completed": runner.completed,
        "failed": runner.failed,
        "tasks": task_rows(runner),
        "contacts": contacts,
        "tensions": tensions,
        "objects": objects,
        "com": runner.robot.com().tolist(),
        "internal_forces": runner.internal_force_telemetry(),
        "fault": command.fault if command is not None else None,
        "safety": trip.as_dict() if trip is not None else None,
        "torque_max": float(np.max(np.abs(runner.last_torques))) if runner.last_torques is not None else 0.0,
        "log": [[r.time, r.from_state, r.to_state, r.cause] for r in runner.log.tail(LOG_TAIL)],
        "breakpoint": runner.breakpoints[-1].as_dict() if runner.breakpoints else None,
        "events_pending": len(runner.pending_events),
    }
