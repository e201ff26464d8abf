"""Forks: a new run from any recorded tick, with the same skill or an edited one.

:func:`resume_at` brings a fresh runner to the recorded run's state at a time: it runs the recorded
skill again from its start (same file text, seed and options; runs are deterministic) and applies
every operator input and hot reload the recording logged, before the tick it was applied before.
On the way it compares the plant's physics with every checkpoint of the recording, bit for bit
(:class:`ForkError` names the first that differs), so a fork either is the recorded run or says
where it stopped being it. Then an edited skill is swapped in the way a hot reload does (same
robot and scene; the state, its clock and the goals go on). :func:`run_fork` runs the fork on
headless to the recording's end and records it beside the original, sampled on the same ticks.

A fork costs the recorded time up to the fork point: the checkpoints hold the physics only, not
the controller's state a jump straight to them would need (see
:mod:`~wbosc.behaviors.recording.checkpoint`).
"""

from __future__ import annotations

from collections import defaultdict
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from wbosc.behaviors.format.loader import SkillError, load_skill
from wbosc.behaviors.format.skill import Skill
from wbosc.behaviors.recording import checkpoint
from wbosc.behaviors.recording.reader import Recording
from wbosc.behaviors.recording.recorder import RunRecorder
from wbosc.behaviors.runtime.commands import COMMANDS, changes_runner
from wbosc.behaviors.runtime.runner import BehaviorRunner

#: Logged commands a re-run leaves out: pausing and stepping only decide when ticks run.
NOT_REPLAYED = ("pause", "resume")


class ForkError(ValueError):
    """The recording cannot be forked there (or the re-run did not reproduce it)."""


@dataclass
class Fork:
    """A runner at the fork point: ``checked`` checkpoints matched on the way, ``reloaded`` says
    how the edited skill went in (None without one)."""

    runner: BehaviorRunner
    recording: Recording
    checked: int
    reloaded: str | None
    inputs: dict[int, list[dict[str, Any]]]  # the recording's inputs by the tick they came before


def recorded_skill(recording: Recording) -> Skill:
    """The skill as the recording ran it (its text, read with the original path for relative files)."""
    try:
        return load_skill(recording.info.get("skill_path", "skill.yaml"), text=recording.skill_text)
    except SkillError as exc:
        raise ForkError(f"{recording.path}: the recorded skill does not load: {exc}") from None


def _inputs(recording: Recording) -> dict[int, list[dict[str, Any]]]:
    found: dict[int, list[dict[str, Any]]] = defaultdict(list)
    for event in recording.events:
        applied = event.get("outcome") == "ack" or (event.get("kind") == "reload" and event.get("ok"))
        if applied and event.get("op") not in NOT_REPLAYED:
            found[int(event["tick"])].append(event)
    return found


def apply_input(runner: BehaviorRunner, event: dict[str, Any], skill_path: str) -> None:
    """Re-apply one logged input (a command, a teleop step or a reload)."""
    kind = event.get("kind")
    if kind == "teleop":
        runner.teleop_move(event["target"], np.array(event["delta"]), event["yaw"])
    elif kind == "reload":
        if not event.get("skill"):
            raise ForkError(f"the reload at t = {event['time']:.3f} s was recorded without its skill text")
        runner.reload(load_skill(skill_path, text=event["skill"]))
    elif kind == "cmd" and changes_runner(event.get("op")):  # type: ignore[arg-type]  # no op: not found, False
        if event["op"] == "reset":
            raise ForkError(f"the run was reset at t = {event['time']:.3f} s: fork before it")
        COMMANDS[event["op"]].apply(runner, event.get("args") or {})  # type: ignore[misc]  # changes_runner: apply is set


def resume_at(recording: Recording, at: float, skill: Skill | None = None) -> Fork:
    """A runner in the recorded state at time ``at`` (rounded down to a recorded sample's tick), with
    ``skill`` swapped in when given (see the module docstring)."""
    info = recording.info
    if not recording.transitions or recording.transitions[0].get("cause") != "start":
        raise ForkError(f"{recording.path}: recorded from t = {recording.start_time:.3f} s, not from the start of "
                        "the run: a fork re-runs the run from its start")
    if not recording.start_time <= at <= recording.end_time:
        raise ForkError(f"fork time {at:g} s is outside the recording ({recording.start_time:.3f}-"
                        f"{recording.end_time:.3f} s)")
    runner = BehaviorRunner(recorded_skill(recording), seed=info.get("seed"),
                            safe_mode=info.get("safe_mode", "damping"),
                            saturation_time=info.get("saturation_time", 1.0))
    runner.pause_at_breakpoints = info.get("mode") == "live"  # a breakpoint also turns step-by-step on
    every, dt = int(info.get("every", 1)), runner.dt
    target = (round(at / dt) // every) * every  # forks start where the recording samples: the same ticks
    inputs = _inputs(recording)
    checkpoints = {}
    for _, payload in recording.checkpoint_messages():
        try:
            found = checkpoint.decode(payload)
        except checkpoint.CheckpointError:
            continue
        checkpoints[found.tick] = found.physics
    checked, skill_path = 0, str(info.get("skill_path", "skill.yaml"))
    while round(runner.time / dt) < target:
        tick = round(runner.time / dt) + 1
        for event in inputs.get(tick, ()):
            apply_input(runner, event, skill_path)
        runner.tick()
        runner.paused = False  # a live run's breakpoint: the operator resumed it (its inputs say when)
        expected = checkpoints.get(tick)
        if expected is not None:
            if not np.array_equal(runner.plant.physics_state(), expected):
                raise ForkError(f"the re-run differs from the recording at t = {runner.time:.3f} s (tick {tick}): "
                                "the run is not reproducible (a different machine, library or skill?)")
            checked += 1
    reloaded = runner.reload(skill) if skill is not None else None
    return Fork(runner, recording, checked, reloaded, inputs)


def run_fork(fork: Fork, out: Path, skill_text: str, until: float | None = None) -> Path:
    """Run ``fork`` headless to ``until`` (default: the recording's end), re-applying the recording's
    later inputs, and record it into ``out/recording.mcap`` on the original's sample ticks."""
    runner, recording = fork.runner, fork.recording
    out.mkdir(parents=True, exist_ok=True)
    path = out / "recording.mcap"
    recorder = RunRecorder(runner, path, every=int(recording.info.get("every", 1)), skill_text=skill_text,
                           info={"mode": "fork", "forked_from": str(recording.path), "fork_time": runner.time})
    end = recording.end_time if until is None else until
    skill_path = str(recording.info.get("skill_path", "skill.yaml"))
    try:
        while runner.time < end - 1e-9 and not runner.in_safe_mode and not runner.failed:
            for event in fork.inputs.get(round(runner.time / runner.dt) + 1, ()):
                apply_input(runner, event, skill_path)
            command = runner.tick()
            runner.paused = False
            recorder.record(command)
    finally:
        recorder.close()
    return path
