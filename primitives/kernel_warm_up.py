"""One entry point that compiles, or loads from numba's cache, every kernel a control tick can call.

Numba compiles a kernel, or loads it from its cache, on its first call, on whatever thread makes
that call. A kernel first reached from the servo loop freezes control meanwhile: a planner re-solve
after a disturbance took 110-160 ms with a warm cache and froze the simulation for 19 s with a
cache that held only the start-up kernels. Array arguments of another layout (C or strided) or
another element type are another compilation. ``warm_up_kernels`` therefore runs, before the
engine goes live and on models of its own (the live robot model and controller are not touched),
every path a tick can take with the argument types the ticks use:

* the robot model's update and kinematics-only update (frame kinematics, placements);
* every standard task type in a primitive's task table, and each task evaluated alone (the
  per-task kernels of a primitive whose rows vary; a runner evaluates one task of each other type
  its skill uses, which may need its scene), and each one's error alone;
* the engine on kept stacks and on lists of levels, model ticks and servo ticks that reuse the
  operators, one-sided rows (their re-solves and the diagnostics' band), flat feet and a point
  contact (its surface frame), a moving support, sensed wrenches, fixed tensions, CoP targets,
  automatic tensions, a request pulled back (its re-solve), a preview (an entry blend's start),
  the sensed contacts' normal forces and friction margins (a recorder's),
  the internal-force feedback, the contact space read on request (the branches of one kernel,
  such as a degenerate contact set's, are compiled with it), a level's singular directions (an
  infeasible task's uncontrollable directions);
* the PD policy on a task's own rows (a joint-limit lock);
* the trajectories, an orientation goal set from roll, pitch, yaw (at rest and moving) and a
  support's motion estimate.
"""

from __future__ import annotations

import time

import numpy as np

from wbosc.controller.contact_estimates import normal_forces_and_margins_into
from wbosc.controller.contact_supports import ContactSupport, SupportMotionEstimator
from wbosc.controller.engine import WholeBodyController
from wbosc.controller.internal_forces import InternalForceReference
from wbosc.controller.robot_description import RobotDescription, available_robots, load_robot
from wbosc.controller.robot_model import RobotModel
from wbosc.controller.task_level import TaskLevel
from wbosc.primitives.action_primitive import ActionPrimitive
from wbosc.primitives.internal_force_control import InternalForceControl
from wbosc.primitives.policies import PDPolicy
from wbosc.primitives.tasks.com_task import CoMTask
from wbosc.primitives.tasks.gaze_task import GazeTask
from wbosc.primitives.tasks.orientation_task import OrientationTask
from wbosc.primitives.tasks.position_task import PositionTask
from wbosc.primitives.tasks.posture_task import PostureTask
from wbosc.primitives.trajectories import load_kernels as load_trajectory_kernels

#: The kinds of contact set warmed up in this process: compiled code stays loaded, and a robot's
#: arrays have the same types as any other's, so a warm-up is only redone for a robot with a kind
#: of contact the earlier ones lacked (a point contact: its surface frame's kernel).
_WARMED: set[tuple[bool, bool]] = set()


def warm_up_kernels(description: RobotDescription) -> float:
    """Call every compiled kernel a tick can call (module docstring) on a robot model of
    ``description``'s, unless this process did for a robot with the same kinds of contact;
    returns the seconds it took."""
    start = time.perf_counter()
    kinds = {contact.kind for contact in description.contacts.values()}
    key = ("flat" in kinds, bool(kinds - {"flat"}))
    if key in _WARMED:
        return time.perf_counter() - start
    robot = RobotModel(description)
    q = robot.q.copy()
    q[7:] = robot.home_joint_positions()
    q[2] = 1.0
    v = np.linspace(-0.1, 0.1, robot.nv)
    robot.update(q, v)
    robot.update_kinematics(q, v)
    robot.update(q, v)
    flat = [name for name, contact in description.contacts.items() if contact.kind == "flat"]
    points = [name for name, contact in description.contacts.items() if contact.kind != "flat"]
    feet = (flat + points)[:2]  # a pair to stand on (two feet), or what the robot has
    frame = f"contact:{feet[0]}"
    standard = [CoMTask("com"), OrientationTask("orientation", frame=frame),
                PositionTask("position", frame=frame), GazeTask("gaze", frame=frame, axis=np.array([1.0, 0.0, 0.0]))]
    posture = PostureTask("posture", robot)
    standard[1].set_goal_vector(np.zeros(3), np.zeros(3), np.zeros(3))  # a moving goal's sample (rpy_goal)
    standard[1].set_goal_vector(np.zeros(3))  # a fixed one (rpy_to_matrix)
    for task in (*standard, posture):
        task.hold(robot)
        task.evaluate(robot)  # the per-task kernels
        task.compute_error(robot)  # the error alone (a gaze's on Pinocchio's column-major rotation)
    controller = WholeBodyController(robot)
    control = InternalForceControl()
    sensed = np.zeros((len(feet), 6))
    sensed[:, 2] = 100.0
    primitive = ActionPrimitive("warm-up", feet, [[standard[0]], standard[1:]], posture,
                                InternalForceReference(cop={feet[0]: (0.01, 0.0)}), internal_control=control)
    primitive.sensed_wrenches = sensed
    for reuse in (False, True, False):  # a model tick, a servo tick on its operators, another model tick
        levels, posture_reference = primitive.evaluate(robot)  # the task table
        primitive.compute_torques(controller, levels, posture_reference, reuse_model=reuse)
    control.start_blend(0.1)  # an entry blend: its preview
    primitive.compute_torques(controller, *primitive.evaluate(robot))
    _levels_and_requests(robot, controller, feet, points, sensed)
    _policy_on_own_rows(robot)
    estimator = SupportMotionEstimator()
    for step in range(5):
        estimator.add(0.001 * step, np.full(3, 0.001 * step), np.eye(3))
    load_trajectory_kernels()
    _WARMED.add(key)
    return time.perf_counter() - start


def _policy_on_own_rows(robot: RobotModel) -> None:
    """The PD policy of a task whose rows are arrays of its own (a joint-limit lock engaging: a
    writeable Jacobian, where the frame tasks pass a read-only view of the model's): another
    signature of its kernel, first called mid-run by the first lock (screws.yaml at 1.03 s)."""
    error = np.zeros(2)
    PDPolicy(2, 1.0).motion(error, np.zeros((2, robot.nv)), robot.v, error, error)


def _levels_and_requests(robot: RobotModel, controller: WholeBodyController, feet: list[str], points: list[str],
                         sensed: np.ndarray) -> None:
    """The engine on levels given as lists: one-sided rows (re-solves, the band), a force-controlled
    level, a point contact on a moving support, automatic tensions, an infeasible request (pulled
    back, solved again), servo ticks, the contact space read, a level's singular directions (what
    the runner reads of an infeasible task), a preview."""
    jacobian, drift = robot.frame_jacobian(f"contact:{feet[0]}"), robot.frame_drift(f"contact:{feet[0]}")
    com = TaskLevel(robot.com_jacobian().copy(), robot.com_drift().copy(), np.zeros(3), name="com")
    bounds = TaskLevel(np.vstack([jacobian[2:3], -jacobian[2:3]]), np.zeros(2), np.array([1e3, -1e3]),
                       name="bounds", one_sided=True)  # one row violated, one holding: a re-solve and a band
    force = TaskLevel(jacobian[:1].copy(), drift[:1].copy(), np.zeros(1), force_control=True, name="force")
    contacts = feet + [name for name in points if name not in feet][:1]
    moving = [None] * len(feet) + [ContactSupport(normal=np.array([0.0, 0.0, 1.0]), acceleration=np.ones(3))]
    pulled = InternalForceReference(tensions={"-".join(feet): 1e4})  # far beyond friction: pulled back
    for levels, names, request, supports in (
            ([bounds, com, force], feet, InternalForceReference(), None),
            ([com], contacts, InternalForceReference(auto_all=True), moving[: len(contacts)]),
            ([com], feet, pulled, None)):
        command = controller.compute(levels, None, names, request, supports=supports,
                                     sensed_wrenches=np.zeros((len(names), 6)))
        controller.singular_directions(command, levels[-1].name)  # an infeasible task's directions: its recursion
        controller.compute(levels, robot.home_joint_positions(), names, request, reuse_model=True)
        controller.space  # noqa: B018 (packaged on request: its kernel)
    controller.preview_internal_forces(feet, InternalForceReference(), sensed_wrenches=sensed)
    normal_forces_and_margins_into(np.zeros((len(feet), 3, 3)), sensed, 1.0, np.zeros((2, len(feet))))  # a recorder's


def main() -> int:
    """Compile every kernel into numba's cache, for every shipped robot's kinds of contact
    (``make install`` runs it, so that a fresh clone's first run, or first test suite, loads the
    kernels instead of compiling them in every process at once)."""
    start = time.perf_counter()
    for name in available_robots():
        warm_up_kernels(load_robot(name))
    print(f"numba kernels compiled or loaded from the cache in {time.perf_counter() - start:.1f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
