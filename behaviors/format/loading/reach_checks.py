"""Goals checked against the robot's reach before a run: the warnings of ``wbosc validate``.

Every state that runs (not abstract) has each task goal checked as it is known before the run,
with the function the live goal checks use (:func:`wbosc.primitives.goal_limits.goal_misses`),
on the robot standing at home:

* constants; ramp end points (and start points when given); sinusoids at both extremes,
  ``center ± amplitude``, where the centre is known (given, or the robot at home in the initial
  state);
* object references: the scene object where the file places it, plus the offset;
* frame references: the frame with the robot at home, plus the offset.

CoM goals are checked against the support polygon of the state's contacts, frame and gaze goals
against the reach model of their frame (:mod:`wbosc.controller.reach`) with the state's contacts
that stand on the floor at home held there. A state with other contacts (a hand on a table: where
is known only during the run) gets no support-polygon check, and its reach is that of the feet
alone (the larger one). A frame of the root body held at a constant orientation by a task of
higher priority (a pelvis kept level) keeps the root from leaning in the reach model.

Each finding is a warning at the goal's position in the file, naming the state and by how much
the goal misses; a check that fails for another reason is a warning too, never a traceback.
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping
from functools import lru_cache
from typing import cast

import numpy as np

from wbosc.behaviors.format.goal_kinds.constant import ConstantGoal
from wbosc.behaviors.format.goal_kinds.frame import FrameGoal
from wbosc.behaviors.format.goal_kinds.object import ObjectGoal
from wbosc.behaviors.format.goal_kinds.ramp import RampGoal
from wbosc.behaviors.format.goal_kinds.sinusoid import SinusoidGoal
from wbosc.behaviors.format.robot_names import robot_names
from wbosc.behaviors.format.skill import GoalSpec, Skill, StateSpec, TaskSpec
from wbosc.controller.problems import GOAL_OUT_OF_REACH, Problems, Span
from wbosc.controller.reach import home_configuration, stance_contacts
from wbosc.controller.robot_model import RobotModel
from wbosc.controller.rotations import rpy_to_matrix
from wbosc.primitives.goal_limits import ReachLookup, goal_misses, state_reach
from wbosc.primitives.task import Task


def check_reach(skill: Skill, problems: Problems, registry: Mapping[str, object]) -> None:
    """Warn, into ``problems``, about every goal of ``skill`` its task cannot reach (module docstring)."""
    try:
        robot = home_robot(skill.robot)
        scene = {entry.name: entry.object for entry in skill.scene}
        for state in skill.states.values():
            if not state.abstract:
                _check_state(state, state.name == skill.initial_state, robot, scene, registry, problems)
    except Exception as exc:  # a bug, or a robot the models cannot handle: say so, never crash
        problems.warning(skill.span, f"goals were not checked against the robot's reach ({type(exc).__name__}: {exc})")


@lru_cache(maxsize=4)
def home_robot(name: str) -> RobotModel:
    """A model of robot ``name`` standing at home (its own data: nothing else updates it)."""
    robot = RobotModel(robot_names(name).description)
    q = home_configuration(robot.model, robot.model.createData(), robot.robot)
    robot.update_kinematics(q, np.zeros(robot.nv))
    return robot


def _check_state(state: StateSpec, initial: bool, robot: RobotModel, scene: Mapping, registry: Mapping[str, object],
                 problems: Problems) -> None:
    description = robot.robot
    on_floor = stance_contacts(robot, state.contacts)
    polygon = [description.contacts[c] for c in state.contacts] if set(on_floor) == set(state.contacts) else []
    tasks = state_tasks(state, robot, registry)
    for spec in state.tasks:
        task = tasks[spec.name]
        if task is None or spec.goal is None or not task.GOAL_IS_POINT:
            continue
        reach = task_reach(state, spec, tasks, robot)
        for span, vector in known_goals(spec.goal, task, robot, scene, robot_at_entry=initial):
            for miss in goal_misses(task, vector[:3], robot, polygon, reach):
                problems.warning(span, f"state '{state.name}': {miss}", kind=GOAL_OUT_OF_REACH)


def state_tasks(state: StateSpec, robot: RobotModel, registry: Mapping[str, object] | None = None
                ) -> dict[str, Task | None]:
    """The tasks of a state on ``robot`` by name (``built_task``)."""
    return {spec.name: built_task(spec, robot, registry) for spec in state.tasks}


def task_reach(state: StateSpec, spec: TaskSpec, tasks: Mapping[str, Task | None], robot: RobotModel) -> ReachLookup:
    """The reach lookup of a state's task (``state_reach``): the state's contacts, the root kept
    upright by a task above it whose goal is a constant (``tasks``: the state's, ``state_tasks``)."""
    above = [tasks[other.name] for other in state.tasks if other.priority < spec.priority
             and isinstance(other.goal, ConstantGoal) and tasks[other.name] is not None]
    return state_reach(robot, state.contacts, cast("list[Task]", above))  # the None entries are left out


def built_task(spec: TaskSpec, robot: RobotModel, registry: Mapping[str, object] | None = None) -> Task | None:
    """The task of ``spec`` on ``robot``, its goal set when it is a constant (None: a type the
    registry, by default the task types', builds otherwise)."""
    if registry is None:
        from wbosc.primitives.registry import TASK_TYPES  # noqa: PLC0415 (the registry imports every task type)
        registry = TASK_TYPES
    cls = registry.get(spec.type)
    if not (isinstance(cls, type) and issubclass(cls, Task)):
        return None
    task = cls.from_config(spec.name, spec.full_config(), robot)
    if isinstance(spec.goal, ConstantGoal) and task.HAS_GOAL:
        task.set_goal_vector(task.goal_from_value(spec.goal.value, robot))
    return task


def known_goals(spec: GoalSpec, task: Task, robot: RobotModel, scene: Mapping,
                robot_at_entry: bool) -> Iterator[tuple[Span, np.ndarray]]:
    """The goal vectors ``spec`` gives ``task`` that are known before the run, each with where it
    is written (module docstring); ``robot_at_entry``: the robot stands at home when the state
    starts (a sinusoid without a centre oscillates about the task's value there)."""
    if isinstance(spec, RampGoal):
        if spec.start is not None:
            yield from known_goals(spec.start, task, robot, scene, robot_at_entry)
        yield from known_goals(spec.end, task, robot, scene, robot_at_entry)
    elif isinstance(spec, SinusoidGoal):
        centres = list(known_goals(spec.center, task, robot, scene, robot_at_entry)) if spec.center is not None else \
            [(spec.span, task.current_value(robot))] if robot_at_entry else []
        for _, centre in centres:
            amplitude = np.broadcast_to(np.asarray(spec.amplitude, dtype=float), centre.shape)
            yield spec.span, centre + amplitude
            yield spec.span, centre - amplitude
    elif isinstance(spec, ConstantGoal):
        yield spec.span, task.goal_from_value(spec.value, robot)
    elif isinstance(spec, FrameGoal):
        placement = robot.frame_placement(spec.frame)
        yield spec.span, task.goal_from_placement(placement.translation + _offset(spec), placement.rotation)
    elif isinstance(spec, ObjectGoal):
        thing = scene[spec.object]
        yield spec.span, task.goal_from_placement(np.asarray(thing.position, dtype=float) + _offset(spec),
                                                  rpy_to_matrix(np.asarray(thing.rpy, dtype=float)))


def _offset(spec: ObjectGoal | FrameGoal) -> np.ndarray:
    return np.zeros(3) if spec.offset is None else np.asarray(spec.offset, dtype=float)
