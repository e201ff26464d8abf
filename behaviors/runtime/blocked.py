"""Blocked tasks: a task that stopped converging because joints it needs are at their stops or
at their effort limits (κ, Eq 45, alone misses this: the Jacobian is fine, the joints are not).

A task is **blocked** in a tick when all of these hold:

* its error norm is above :data:`MIN_ERROR` and has not fallen by more than
  :data:`MIN_PROGRESS` (relative) over the last :data:`WINDOW` seconds: it has stopped converging;
* some actuated joint with a *significant* column in the task's Jacobian (its column norm at
  least :data:`SIGNIFICANT_COLUMN` of the largest actuated column: the task needs that joint) is
  at a position stop (within the joint-limit tolerance, as sensed on the plant), held by a
  joint-limit lock (a margin before its stop: a ``joint_limits`` task) or had its
  commanded torque clipped at its effort limit in that tick.

Those joints are the ones named. The residual posture (Eq 35), which acts only in what the other
tasks leave free and so is never expected to converge, is not checked. The test is cheap until a task stalls: the Jacobian is read
only for a stalled task in a tick where some joint is at a stop or saturated. The error history
is sampled every :data:`SAMPLE_TICKS` ticks and starts again at each state entry (a new goal).
"""  # noqa: E501 (docstring: rewrapping would change its text)

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import numpy as np

from wbosc.controller.robot_model import RobotModel
from wbosc.primitives.action_primitive import ActionPrimitive
from wbosc.primitives.task import Task
from wbosc.primitives.tasks.joint_limits_task import JointLimitsTask

#: Seconds over which a blocked task's error has not decreased.
WINDOW = 0.3
#: Relative decrease of the error over :data:`WINDOW` below which the task has stopped converging.
MIN_PROGRESS = 0.02
#: Error norm below which a task counts as converged, never blocked (m or rad).
MIN_ERROR = 2e-3
#: A joint's Jacobian column is significant at this fraction of the largest actuated column.
SIGNIFICANT_COLUMN = 0.1
#: Ticks between error samples.
SAMPLE_TICKS = 10


def held_by_locks(primitive: ActionPrimitive, joints: int) -> np.ndarray:
    """The actuated joints a joint-limit task of ``primitive`` holds locked this tick."""
    held = np.zeros(joints, dtype=bool)
    for task in primitive.tasks():
        if isinstance(task, JointLimitsTask):
            held[task.locked_indices] = True
    return held


@dataclass(frozen=True)
class BlockedEpisode:
    """A task blocked from ``since`` to ``until`` (None: still blocked) in ``state``, by ``joints``."""

    task: str
    state: str
    since: float
    until: float | None
    joints: tuple[str, ...]

    def as_dict(self) -> dict[str, object]:
        return {"task": self.task, "state": self.state, "since": round(self.since, 6),
                "until": None if self.until is None else round(self.until, 6), "joints": list(self.joints)}


class BlockedTasks:
    """Which tasks of the running state are blocked, tick by tick, and every episode of the run."""

    def __init__(self, robot: RobotModel, dt: float) -> None:
        self._robot = robot
        self._samples = max(2, round(WINDOW / (dt * SAMPLE_TICKS)) + 1)
        self.clear()

    def clear(self) -> None:
        """Forget everything (a reset)."""
        self.episodes: list[BlockedEpisode] = []
        self.current: dict[str, tuple[str, ...]] = {}  # task -> the joints blocking it, this tick
        self._history: dict[str, deque[float]] = {}
        self._open: dict[str, int] = {}  # task -> index of its open episode
        self._ticks = 0
        self._primitive: ActionPrimitive | None = None

    def check(self, time: float, state: str, primitive: ActionPrimitive, limited: np.ndarray) -> None:
        """One tick: ``limited`` marks the actuated joints at a position stop or saturated."""
        if primitive is not self._primitive:  # a new state (or reload): new goals, new history
            self._close_all(time)
            self._history.clear()
            self._primitive = primitive
            self._ticks = 0
        self._ticks += 1
        if (self._ticks - 1) % SAMPLE_TICKS:
            return
        blocked: dict[str, tuple[str, ...]] = {}
        limited = limited | held_by_locks(primitive, limited.shape[0])
        for task in primitive.tasks():
            if not task.HAS_GOAL or task is primitive.posture:  # the residual posture never converges
                continue
            history = self._history.setdefault(task.name, deque(maxlen=self._samples))
            history.append(task.error_norm)
            if limited.any() and self._stalled(history):
                joints = self._needed(task, limited)
                if joints:
                    blocked[task.name] = joints
        self._update(time, state, blocked)

    def _stalled(self, history: deque[float]) -> bool:
        if len(history) < self._samples:
            return False
        return history[-1] > MIN_ERROR and history[-1] > (1.0 - MIN_PROGRESS) * history[0]

    def _needed(self, task: Task, limited: np.ndarray) -> tuple[str, ...]:
        """The limited joints with a significant column in ``task``'s Jacobian."""
        jacobian = np.asarray(task.compute_jacobian(self._robot)[0])
        columns = np.linalg.norm(jacobian[:, 6:], axis=0)
        largest = float(columns.max()) if columns.size else 0.0
        if largest <= 0.0:
            return ()
        needed = limited & (columns >= SIGNIFICANT_COLUMN * largest)
        return tuple(self._robot.joint_names[i] for i in np.flatnonzero(needed))

    def _update(self, time: float, state: str, blocked: dict[str, tuple[str, ...]]) -> None:
        for task in [t for t in self._open if t not in blocked]:
            self._close(task, time)
        for task, joints in blocked.items():
            if task not in self._open:
                self._open[task] = len(self.episodes)
                self.episodes.append(BlockedEpisode(task, state, time, None, joints))
            else:  # the joints named are every one that blocked it during the episode
                index = self._open[task]
                episode = self.episodes[index]
                merged = tuple(dict.fromkeys(episode.joints + joints))
                if merged != episode.joints:
                    self.episodes[index] = BlockedEpisode(task, episode.state, episode.since, None, merged)
        self.current = blocked

    def _close(self, task: str, time: float) -> None:
        index = self._open.pop(task)
        episode = self.episodes[index]
        self.episodes[index] = BlockedEpisode(episode.task, episode.state, episode.since, time, episode.joints)

    def _close_all(self, time: float) -> None:
        for task in list(self._open):
            self._close(task, time)
        self.current = {}
