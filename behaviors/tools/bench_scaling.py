"""`wbosc bench --scaling`: how the tick cost grows with task levels and with contacts.

Two sweeps on the G1 standing at home (the plant state after settling on both feet):

* task levels: the CoM first, then 0..31 more tasks, one per level, of 3-6 rows each (position,
  orientation or pose of distinct links, cycling through the robot's links from the hands
  inwards), 1, 2, 4, 8, 16 and 32 tasks in all, on two flat feet, with the residual posture;
* contact sets with five tasks (CoM, pelvis orientation, torso position, head orientation, the
  residual posture: none on a hand, so all sets share them): two feet, two feet and the left hand
  (a point contact), four contacts (feet and both hands).

Each configuration times ``ServoLoop.control`` (state read to safe torques: the full stack,
internal forces and estimates every tick) ``ticks`` times at that state, the configurations taking
turns in batches of ``BATCH`` ticks (``time_interleaved``: on a shared machine whose speed moves
from one second to the next, timing them one after the other gave slopes of either sign); the
table shows medians and p99 in µs. The physics is not stepped (with hands in
contact and no table the robot would not stand), so each tick computes from the same state: the
cost of a tick does not depend on the state beyond which levels are feasible. Slopes are
least-squares fits of the median against the number of tasks (µs per task) and of the number of
contact rows (µs per 6D contact).
"""

from __future__ import annotations

import json
import time
from typing import Any

import numpy as np

from wbosc.behaviors.runtime.collector import freeze_setup_objects
from wbosc.controller.plant import simulated_plant
from wbosc.controller.robot_description import load_robot
from wbosc.primitives.action_primitive import ActionPrimitive
from wbosc.primitives.servo import ServoLoop
from wbosc.primitives.task import Task
from wbosc.primitives.tasks.com_task import CoMTask
from wbosc.primitives.tasks.orientation_task import OrientationTask
from wbosc.primitives.tasks.pose_task import PoseTask
from wbosc.primitives.tasks.position_task import PositionTask
from wbosc.primitives.tasks.posture_task import PostureTask

TASK_COUNTS = (1, 2, 4, 8, 16, 32)
CONTACT_SETS = {
    "2 feet": ("left_foot", "right_foot"),
    "2 feet + 1 hand": ("left_foot", "right_foot", "left_hand"),
    "4 contacts": ("left_foot", "right_foot", "left_hand", "right_hand"),
}
#: Links the extra tasks act on, from the extremities inwards (distinct links first).
TASK_LINKS = ("right_rubber_hand", "left_rubber_hand", "torso_link", "pelvis", "right_elbow_link", "left_elbow_link",
              "head_link", "right_knee_link", "left_knee_link", "right_wrist_pitch_link", "left_wrist_pitch_link",
              "waist_roll_link", "right_shoulder_roll_link", "left_shoulder_roll_link", "right_hip_roll_link",
              "left_hip_roll_link")
TASK_KINDS = (PositionTask, OrientationTask, PoseTask)  # 3, 3, 6 rows
BATCH = 50  # timed ticks per turn of a configuration


def task_stack(count: int, links: tuple[str, ...] = TASK_LINKS) -> list[Task]:
    """The CoM and ``count - 1`` frame tasks cycling through ``links`` and the three kinds."""
    tasks: list[Task] = [CoMTask("com", kp=400.0)]
    for index in range(count - 1):
        kind = TASK_KINDS[index % len(TASK_KINDS)]
        tasks.append(kind(f"task{index}", frame=links[index % len(links)], kp=100.0))
    return tasks


def time_interleaved(loop: ServoLoop, primitives: list[ActionPrimitive], ticks: int,
                     batch: int = BATCH) -> list[tuple[float, float]]:
    """Median and p99 (µs) of ``ticks`` control ticks of each primitive at the current state, the
    primitives taking turns in batches of ``batch`` ticks (after one untimed tick on each turn), so
    that a slow spell of a shared machine falls on all of them alike rather than on one."""
    for primitive in primitives:
        loop.hold_all(primitive)
    samples: list[list[float]] = [[] for _ in primitives]
    while len(samples[-1]) < ticks:
        for primitive, taken in zip(primitives, samples):
            loop.control(primitive)  # untimed: the first tick after another configuration's
            for _ in range(min(batch, ticks - len(taken))):
                loop.control(primitive)
                taken.append(loop.last_timing.control_us)
    return [(float(np.median(taken)), float(np.percentile(taken, 99))) for taken in samples]


def standing_loop() -> ServoLoop:
    """A servo loop on the G1 settled at home on both feet."""
    plant = simulated_plant(load_robot("g1"))
    plant.reset()
    return ServoLoop(plant)


def run_scaling(ticks: int = 1000) -> dict:
    loop = standing_loop()
    freeze_setup_objects()  # as in the bench: no full collection over the setup's objects while timing
    robot = loop.robot
    stacks = {count: task_stack(count) for count in TASK_COUNTS}
    level_primitives = [ActionPrimitive(f"{count} tasks", ["left_foot", "right_foot"], [[t] for t in tasks],
                                        PostureTask("posture", robot, kp=50.0)) for count, tasks in stacks.items()]
    contact_primitives = []
    for label, contacts in CONTACT_SETS.items():
        tasks = [CoMTask("com", kp=400.0), OrientationTask("pelvis", frame="pelvis", kp=400.0),
                 PositionTask("torso", frame="torso_link", kp=400.0),
                 OrientationTask("head", frame="head_link", kp=100.0)]
        contact_primitives.append(ActionPrimitive(label, list(contacts), [[t] for t in tasks],
                                                  PostureTask("posture", robot, kp=50.0)))
    timed = time_interleaved(loop, level_primitives + contact_primitives, ticks)
    rows: list[dict[str, Any]] = [
        {"tasks": count, "task_rows": sum(t.dim for t in tasks), "median_us": median, "p99_us": p99}
        for (count, tasks), (median, p99) in zip(stacks.items(), timed)]
    contact_rows: list[dict[str, Any]] = [
        {"contacts": label, "constraint_rows": sum(robot.robot.contacts[c].dim for c in contacts),
         "median_us": median, "p99_us": p99}
        for (label, contacts), (median, p99) in zip(CONTACT_SETS.items(), timed[len(stacks):])]
    per_task = float(np.polyfit([r["tasks"] for r in rows], [r["median_us"] for r in rows], 1)[0])
    per_row = float(np.polyfit([r["constraint_rows"] for r in contact_rows], [r["median_us"] for r in contact_rows],
                               1)[0])
    return {"tasks": rows, "contacts": contact_rows, "us_per_task": per_task, "us_per_6d_contact": 6.0 * per_row,
            "us_per_point_contact": 3.0 * per_row, "ticks": ticks}


def format_table(result: dict) -> str:
    lines = ["tasks  rows   median µs   p99 µs"]
    lines += [f"{r['tasks']:5d}  {r['task_rows']:4d}  {r['median_us']:10.1f}  {r['p99_us']:7.1f}"
              for r in result["tasks"]]
    lines.append(f"slope: {result['us_per_task']:.1f} µs per task")
    lines.append("")
    lines.append("contacts           rows   median µs   p99 µs")
    lines += [f"{r['contacts']:17s}  {r['constraint_rows']:4d}  {r['median_us']:10.1f}  {r['p99_us']:7.1f}"
              for r in result["contacts"]]
    lines.append(f"slope: {result['us_per_6d_contact']:.1f} µs per 6D contact "
                 f"({result['us_per_point_contact']:.1f} per 3D point contact)")
    return "\n".join(lines)


def main(as_json: bool = False, ticks: int = 1000) -> int:
    start = time.perf_counter()
    result = run_scaling(ticks)
    result["wall_s"] = time.perf_counter() - start
    print(json.dumps(result) if as_json else format_table(result))
    return 0
