"""Velocity and acceleration of scene objects from their sensed positions, as a tracker would.

A plant reports where an object is; a task that avoids a moving obstacle also needs how fast it
moves and accelerates (the rate ``ḋ`` and drift of its distance, seed Sec. 3.3, Fig. 13). Each
new sample (a new plant time) gives backward differences: ``v_k = (p_k - p_{k-1}) / Δt`` and
``a_k = (v_k - v_{k-1}) / Δt``, zero until there are samples enough. Time going backwards (a plant
reset) restarts the track. A teleported object reads as one fast tick; its acceleration is capped
at :data:`MAX_ACCELERATION` so a jump is not an impulse in the controller.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

#: Cap on the magnitude of an estimated object acceleration (m/s², 10 g).
MAX_ACCELERATION = 100.0


@dataclass
class ObjectMotion:
    time: float
    position: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray
    samples: int  # how many positions the estimate is made of


class ObjectTracker:
    """Per-object motion estimates, updated once per new plant time when asked."""

    def __init__(self, position: Callable[[str], np.ndarray], clock: Callable[[], float]) -> None:
        self._position = position
        self._clock = clock
        self._tracks: dict[str, ObjectMotion] = {}

    def motion(self, name: str) -> ObjectMotion:
        now = self._clock()
        track = self._tracks.get(name)
        if track is not None and track.time == now:
            return track
        position = np.asarray(self._position(name), dtype=float).copy()
        zero = np.zeros(3)
        if track is None or now < track.time:
            track = ObjectMotion(now, position, zero, zero, 1)
        else:
            step = now - track.time
            velocity = (position - track.position) / step
            acceleration = (velocity - track.velocity) / step if track.samples >= 2 else zero
            size = float(np.sqrt(acceleration @ acceleration))
            if size > MAX_ACCELERATION:
                acceleration = acceleration * (MAX_ACCELERATION / size)
            track = ObjectMotion(now, position, velocity, acceleration, track.samples + 1)
        self._tracks[name] = track
        return track
