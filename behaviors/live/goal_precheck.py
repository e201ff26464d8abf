"""Point goals of ``set_goal`` commands checked against the robot's reach on the inbox's parser thread.

The servo thread checks every live goal, cheaply (the workspace box, the chain length from the
contacts, a CoM goal's support polygon: :func:`~wbosc.primitives.goal_limits.check_goal`), but
not against the reach models ``wbosc validate`` uses: a query takes 0.1-10 ms and refusing a goal
runs IK (15 ms measured here for the demo skill's hand; about 0.5 s under a heavy load, see
:mod:`~wbosc.controller.reach`), which no tick may spend. So the parser thread asks first
(``Inbox(check=...)``): a frame or gaze goal of a task of the state the engine is in, which that
frame cannot reach, is refused there with the distance it misses by, before it is queued, judged
as ``wbosc validate`` judges the file's goals (:mod:`~wbosc.behaviors.format.loading.reach_checks`:
the robot at home, the state's floor contacts held, the root upright when a task above keeps it
so). A goal outside the cheap bounds is left to the servo thread's refusal (no IK spent on it).

The state is read as the servo thread last entered it, and the verdict carries it: a goal judged
in a state the engine has left when it comes to apply it (a command racing a transition) is
refused there (``LiveService``), never applied unjudged. A model not built yet is built here on first use (2-4 s once
per robot, frame and stance; then cached on disk); messages on the channel wait meanwhile, the
servo thread does not.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import cast

import numpy as np

from wbosc.behaviors.format.loading.reach_checks import home_robot, state_tasks, task_reach
from wbosc.behaviors.format.skill import Skill
from wbosc.behaviors.live.inbox import Incoming, Verdict
from wbosc.behaviors.live.protocol import Command
from wbosc.primitives.goal_limits import GoalOutOfRange, ReachLookup, check_point, reach_misses
from wbosc.primitives.task import Task


class ReachPrecheck:
    """``check`` of an :class:`~wbosc.behaviors.live.inbox.Inbox`: why a ``set_goal`` cannot be
    reached, and in which state that was judged (None: not judged: not a point goal, or the servo
    thread decides)."""

    def __init__(self, skill: Callable[[], Skill], state: Callable[[], str | None]) -> None:
        self._skill, self._state = skill, state
        self._for: Skill | None = None  # the skill the caches below are of (a reload replaces it)
        self._tasks: dict[str, dict[str, Task | None]] = {}  # per state: its tasks, on the home robot
        self._reach: dict[str, dict[str, ReachLookup]] = {}  # per state and task: its reach lookup

    def __call__(self, incoming: Incoming) -> Verdict | None:
        message = incoming.message
        if not isinstance(message, Command) or message.op != "set_goal":
            return None
        skill, state_name = self._skill(), self._state()
        if skill is not self._for:
            self._for, self._tasks, self._reach = skill, {}, {}
        state = skill.states.get(state_name) if state_name is not None else None
        if state is None:
            return None
        task = self._state_tasks(skill, state_name).get(str(message.args["task"]))  # type: ignore[arg-type]  # a state is active
        if task is None or not task.GOAL_IS_POINT:
            return None
        robot = home_robot(skill.robot)
        vector = task.goal_from_value(np.asarray(message.args["value"], dtype=float).reshape(-1), robot)
        if vector.shape != (task.goal_size,):
            return None  # the servo thread refuses it with its own words
        point = vector[:3]
        try:
            check_point(task.name, point, robot)
        except GoalOutOfRange:
            return None  # far outside: refused by the servo thread's cheap check, no IK spent here
        misses = reach_misses(task, point, robot, self._lookup(skill, cast(str, state_name), task.name))
        return Verdict(f"state '{state_name}': {'; '.join(misses)}" if misses else None, state_name)

    def _state_tasks(self, skill: Skill, state_name: str) -> dict[str, Task | None]:
        tasks = self._tasks.get(state_name)
        if tasks is None:
            tasks = self._tasks[state_name] = state_tasks(skill.states[state_name], home_robot(skill.robot))
        return tasks

    def _lookup(self, skill: Skill, state_name: str, task_name: str) -> ReachLookup:
        """The reach lookup of a state's task, as ``wbosc validate`` takes it (``task_reach``)."""
        lookups = self._reach.setdefault(state_name, {})
        if task_name not in lookups:
            state = skill.states[state_name]
            lookups[task_name] = task_reach(state, state.task(task_name), self._state_tasks(skill, state_name),
                                            home_robot(skill.robot))
        return lookups[task_name]
