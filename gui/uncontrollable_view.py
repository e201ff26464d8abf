"""The uncontrollable directions of infeasible tasks in the 3D view (seed Fig. 10, Eq 45).

When a task's κ passes the skill's threshold, telemetry lists its uncontrollable directions (the
weakest singular directions of its prioritized Jacobian, task space; ``tasks[i].uncontrollable``)
and where its frame is (``tasks[i].at``). Each direction is drawn as a red double arrow through
that point, :data:`ARROW_LENGTH` m each way (a direction has no sign). All arrows are one node,
``/uncontrollable``, replaced when their number changes and removed when there are none.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import viser

ARROW_LENGTH = 0.15  # m, from the frame, each way
COLOR = (220, 30, 30)


def arrow_segments(tasks: list[dict[str, Any]]) -> np.ndarray:
    """(k, 2, 3) float32 start and end points: two arrows from each task's ``at`` along ±each of its
    uncontrollable directions (the first three coordinates, normalised: world axes for a point task)."""
    segments = []
    for task in tasks:
        at, directions = task.get("at"), task.get("uncontrollable") or []
        if at is None:
            continue
        origin = np.asarray(at, dtype=float)
        for direction in directions:
            axis = np.asarray(direction[:3], dtype=float)
            norm = np.linalg.norm(axis)
            if len(direction) < 3 or not norm > 0:
                continue
            for sign in (1.0, -1.0):
                segments.append([origin, origin + sign * ARROW_LENGTH * axis / norm])
    return np.asarray(segments, dtype=np.float32).reshape(-1, 2, 3)


class UncontrollableView:
    """Owns the scene node ``/uncontrollable``."""

    def __init__(self, server: viser.ViserServer) -> None:
        self.server = server
        self.arrows: viser.SceneNodeHandle | None = None
        self._count = 0

    def clear(self) -> None:
        if self.arrows is not None:
            self.arrows.remove()
        self.arrows, self._count = None, 0

    def update(self, tasks: list[dict[str, Any]]) -> None:
        """Draw the arrows of one telemetry message's tasks (call inside ``server.atomic()``)."""
        segments = arrow_segments(tasks)
        if not len(segments):
            self.clear()
            return
        if len(segments) != self._count:
            self.clear()
            colors = np.tile(np.asarray(COLOR, dtype=np.uint8), (len(segments), 1))
            self.arrows = self.server.scene.add_arrows("/uncontrollable", segments, colors, shaft_radius=0.006,
                                                       head_radius=0.015, head_length=0.03)
            self._count = len(segments)
        else:
            self.arrows.points = segments  # type: ignore[union-attr]  # created on the first draw (branch above)
