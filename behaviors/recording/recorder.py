"""Recording a run as it goes: what the servo thread calls after each tick.

:class:`RunRecorder` samples every ``every``-th tick into tick blocks
(:class:`~wbosc.behaviors.recording.sampler.TickSampler`), hands each finished block, every new
transition of the runner's log and every operator or engine event (:meth:`RunRecorder.event`) to
the writer thread (:class:`~wbosc.behaviors.recording.mcap_writer.RecordingWriter`), which writes
``recording.mcap`` beside the run's other outputs. On the servo thread a sample costs a few array
copies; nothing is encoded or written there.
"""

from __future__ import annotations

import json
import time
from pathlib import Path
from typing import Any

from wbosc.behaviors.live.geometry import encode as encode_geometry
from wbosc.behaviors.recording import checkpoint
from wbosc.behaviors.recording.mcap_writer import BLOCK_SECONDS, RecordingWriter
from wbosc.behaviors.recording.sampler import TickSampler
from wbosc.behaviors.runtime.runner import BehaviorRunner
from wbosc.behaviors.runtime.skill_info import skill_info
from wbosc.controller.torque_command import TorqueCommand

#: Mesh simplification grid of the recorded scene (m): the GUI's default detail is 0.006, four
#: times the bytes for a file that replays the same.
MESH_CELL = 0.01


def scene_bytes(runner: BehaviorRunner, mesh_cell: float = MESH_CELL) -> bytes:
    """The recorded scene geometry (``scene.json``) of ``runner``'s plant."""
    return encode_geometry(runner.plant.visual_meshes(mesh_cell))


class RunRecorder:
    """Records ``runner``'s run into ``path`` (see the module docstring).

    ``every``: sample every n-th tick (the rate is recorded); ``skill_text``: the skill file as
    run; ``blocking``: wait for the writer when it falls behind (headless) or drop and count
    (live, ``dropped``); ``mesh_cell``: the recorded meshes' simplification grid (m); ``scene``:
    the scene geometry already encoded (:func:`scene_bytes`), else the writer thread encodes it
    (one long call that holds the GIL: ~20 ms that a live servo thread would wait)."""

    def __init__(self, runner: BehaviorRunner, path: Path, *, every: int = 5, skill_text: str = "",
                 info: dict[str, Any] | None = None, blocking: bool = True, mesh_cell: float = MESH_CELL,
                 scene: bytes | None = None) -> None:
        self.runner = runner
        self.path = Path(path)
        self.every = max(1, int(every))
        capacity = max(1, round(BLOCK_SECONDS / (runner.dt * self.every)))
        self.sampler = TickSampler(runner, runner.plant.drawn_body_ids(), self.every, capacity)
        skill = runner.skill
        self.writer = RecordingWriter(self.path, {
            "skill": skill.name, "skill_path": str(skill.path), "robot": skill.robot, "seed": runner.seed,
            "timestep": runner.dt, "every": self.every, "initial_state": skill.initial_state,
            "friction": runner.robot.robot.friction_coefficient, "safe_mode": runner.safe_mode,
            "saturation_time": runner.saturation_time, "model_rate": skill.model_rate,
            "started": time.time(), **(info or {})}, blocking=blocking)
        self.writer.put("attach", ("skill.yaml", "application/yaml", skill_text.encode()))
        self.writer.put("attach", ("skill_info.json", "application/json", json.dumps(
            skill_info(skill, str(skill.path), runner.teleop_targets())).encode()))
        self.writer.put("attach", ("scene.json", "application/json",
                                   scene if scene is not None else lambda: scene_bytes(runner, mesh_cell)))
        self._logged = runner.log.total - 1 if runner.log else 0  # from the state in force when recording starts
        self._breakpoints = len(runner.breakpoints)
        self._next_checkpoint = runner.time
        self.record_seconds = 0.0  # wall time spent in record() (the recorder's cost on the servo thread)

    @property
    def dropped(self) -> int:
        """Items the writer had no room for (live runs only: headless waits)."""
        return self.writer.dropped

    def record(self, command: TorqueCommand | None) -> None:
        """After a tick (``command`` as it returned; not called while paused)."""
        start = time.perf_counter()
        finished = self.sampler.add(command)
        if finished is not None:
            self.writer.put("block", finished)
        runner = self.runner
        if runner.time >= self._next_checkpoint - 1e-9:
            self._next_checkpoint = runner.time + checkpoint.CHECKPOINT_SECONDS
            self.writer.put("checkpoint", (runner.time, checkpoint.encode(round(runner.time / runner.dt), runner.time,
                                                                          runner.plant.physics_state())))
        log = self.runner.log
        if log.total > self._logged:
            for record in log.since(self._logged):
                self.writer.put("transition", {"time": record.time, "from": record.from_state, "to": record.to_state,
                                               "cause": record.cause, "tick": round(record.time / self.runner.dt)})
            self._logged = log.total
        hits = self.runner.breakpoints
        if len(hits) > self._breakpoints:
            for hit in hits[self._breakpoints:]:
                self.writer.put("event", {"kind": "breakpoint", "tick": round(hit.time / self.runner.dt),
                                          **hit.as_dict()})
            self._breakpoints = len(hits)
        self.record_seconds += time.perf_counter() - start

    def event(self, kind: str, **fields: Any) -> None:
        """An operator or engine event as it was applied (a command and its outcome, a teleop step,
        a reload), stamped with the time and the number of the tick about to run."""
        runner = self.runner
        self.writer.put("event", {"kind": kind, "tick": round(runner.time / runner.dt) + 1, "time": runner.time,
                                  **fields})

    def close(self, wait: bool = True) -> None:
        """The last block and transitions, then the file's index and summary; ``wait=False``
        leaves the writing to the writer thread (:meth:`RecordingWriter.close`)."""
        block = self.sampler.take()
        if block is not None:
            self.writer.put("block", block)
        self.writer.close(wait)
