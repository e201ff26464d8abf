"""`wbosc run SKILL --headless`: run a skill without GUI, as fast as the machine allows.

Writes into the output folder: ``metrics.json``, ``log.csv`` and ``transitions.csv`` (format in
``behaviors/headless/recorder.py``), PNG plots and, unless ``record`` is off, ``recording.mcap``
(:mod:`wbosc.behaviors.recording`: the whole run, written as it goes, for ``wbosc replay``). The run ends when a terminal state has been held for
``settle`` seconds, the safety monitor trips (the robot fell, a non-finite state, torques
saturated for too long: :mod:`wbosc.behaviors.runtime.safety`; ``metrics.json`` says which in ``safety``),
the behavior fails (a timeout with no fallback), or the duration is reached. The skill's
expectations (``expect:``) are then checked against the metrics
(:mod:`wbosc.behaviors.headless.expectations`) and written into ``metrics.json``. Exit code
:data:`EXIT_EXPECTATION_FAILED` (5) when an expectation failed, else :data:`EXIT_COMPLETED` (0)
only when completed without a fall, :data:`EXIT_SAFE_MODE` (4) when the safety monitor stopped the
run, :data:`EXIT_NOT_COMPLETED` (1) otherwise.
"""  # noqa: E501 (docstring: rewrapping would change its text)

from __future__ import annotations

import json
import sys
import time
import traceback
from collections.abc import Callable
from dataclasses import dataclass
from datetime import datetime
from pathlib import Path

from wbosc.behaviors.format.expectations import Expectation
from wbosc.behaviors.format.loader import SkillError, load_skill
from wbosc.behaviors.format.skill import Skill
from wbosc.behaviors.headless.expectations import Outcome, evaluate, failure_summary
from wbosc.behaviors.headless.recorder import Recorder
from wbosc.behaviors.recording.mcap_writer import RECORDING_NAME
from wbosc.behaviors.recording.recorder import MESH_CELL, RunRecorder
from wbosc.behaviors.runtime.hot_reload import SkillWatcher
from wbosc.behaviors.runtime.runner import BehaviorRunner
from wbosc.behaviors.runtime.safety import SATURATION_TIME
from wbosc.controller.plant import Plant

DEFAULT_DURATION = 60.0
EXIT_COMPLETED = 0
EXIT_NOT_COMPLETED = 1  # a state timed out without a fallback, or the duration ran out
EXIT_SAFE_MODE = 4  # the robot fell, or a fault (non-finite state, saturation) stopped the run
EXIT_EXPECTATION_FAILED = 5  # an expectation of the skill's `expect:` failed (whatever else happened)
#: Called after every tick (and its recording) of a headless run, e.g. to measure on the plant.
Probe = Callable[[BehaviorRunner], None]


@dataclass
class HeadlessOptions:
    skill: Path
    duration: float = DEFAULT_DURATION
    out: Path | None = None
    seed: int | None = None  # see behaviors.initial_state
    log_every: int = 5
    settle: float = 0.5
    plots: bool = True
    watch: bool = False
    quiet: bool = False
    safe_mode: str = "damping"
    saturation_time: float = SATURATION_TIME
    record: bool = True  # write recording.mcap
    record_every: int = 5  # sample every n-th tick into the recording
    record_mesh_cell: float = MESH_CELL  # simplification grid of the recorded meshes (m)


def default_out_dir(skill_name: str) -> Path:
    return Path("runs") / f"{skill_name}-{datetime.now():%Y%m%d-%H%M%S}"


def _say(options: HeadlessOptions, message: str) -> None:
    if not options.quiet:
        print(message, file=sys.stderr, flush=True)


@dataclass
class HeadlessRun:
    """What a finished headless run leaves: the runner (at its last tick), its recording, the
    metrics written to ``metrics.json`` and the output folder."""

    runner: BehaviorRunner
    recorder: Recorder
    metrics: dict
    out: Path
    outcomes: list[Outcome]
    recording: RunRecorder | None = None

    @property
    def expectations_met(self) -> bool:
        return all(outcome.passed for outcome in self.outcomes)

    @property
    def exit_code(self) -> int:
        """The run's exit code (see the module docstring)."""
        if not self.expectations_met:
            return EXIT_EXPECTATION_FAILED
        if self.metrics["completed"]:
            return EXIT_COMPLETED
        return EXIT_SAFE_MODE if self.runner.in_safe_mode else EXIT_NOT_COMPLETED


def run_headless(options: HeadlessOptions) -> int:
    """``wbosc run SKILL --headless``: the exit code (see the module docstring)."""
    try:
        skill = load_skill(options.skill)
    except SkillError as exc:
        print(exc, file=sys.stderr)
        return 2
    for warning in skill.warnings:  # e.g. a goal out of reach: said before the run, which goes on
        print(warning, file=sys.stderr)
    run = run_skill(skill, options)
    if options.quiet and not run.expectations_met:  # a failed expectation is a result, not progress
        print(f"{skill.name}: {failure_summary(run.outcomes)}", file=sys.stderr)
    return run.exit_code


def run_skill(skill: Skill, options: HeadlessOptions, probe: Probe | None = None,
              on_end: Probe | None = None, plant: Plant | None = None,
              expectations: tuple[Expectation, ...] | None = None) -> HeadlessRun:
    """Run an already loaded ``skill`` headless and write its outputs (``options.skill`` is only
    watched for edits); ``probe`` sees the runner after every tick, ``on_end`` once after the last
    (whatever ended the run), before the outputs are written. ``plant``: run on this one (default
    the simulated plant of the skill's robot and scene); ``expectations``: check these instead of
    the skill's own (a sweep file's)."""
    out = options.out or default_out_dir(skill.name)
    out.mkdir(parents=True, exist_ok=True)
    runner = BehaviorRunner(skill, plant=plant, seed=options.seed, safe_mode=options.safe_mode,
                            saturation_time=options.saturation_time)
    recorder = Recorder(runner, every=max(1, options.log_every), directory=out)  # log.csv streams there
    recording = (RunRecorder(runner, out / RECORDING_NAME, every=options.record_every,
                             skill_text=skill.source,
                             info={"mode": "headless", "duration": options.duration},
                             mesh_cell=options.record_mesh_cell)
                 if options.record else None)
    watcher = SkillWatcher(options.skill) if options.watch else None
    _say(options, f"running {skill.name} headless for up to {options.duration:g} s -> {out}")
    wall_start = time.perf_counter()
    try:
        fell = _run_loop(runner, recorder, recording, watcher, options, wall_start, probe)
    except KeyboardInterrupt:  # Ctrl-C: stop, but keep everything recorded so far
        fell = runner.plant.fallen()
        runner.fail(runner.failed or "interrupted")
        _say(options, f"  t={runner.time:7.3f}s  interrupted")
    except Exception as exc:  # a bug must not lose the run: record it, write what we have
        fell = runner.plant.fallen()
        runner.fail(f"internal error: {type(exc).__name__}: {exc}")
        (out / "error.txt").write_text(traceback.format_exc())
        print(f"{options.skill}: internal error at t={runner.time:.3f} s ({type(exc).__name__}: {exc}); "
              f"details in {out / 'error.txt'}; please report it", file=sys.stderr)
    if on_end is not None:
        on_end(runner)
    if recording is not None:
        recording.close()
    expected = skill.expectations if expectations is None else expectations
    metrics, outcomes = write_outputs(recorder, out, fell, time.perf_counter() - wall_start, options.plots, expected)
    verdict = "completed" if metrics["completed"] else ("fell" if fell else "not completed")
    if runner.trip is not None and not fell:
        verdict = f"stopped in safe mode ({runner.trip.reason})"
    met = failure_summary(outcomes)
    _say(options, f"{skill.name}: {verdict} in {runner.time:.3f} s (final state {runner.current_state}); "
                  f"{met + '; ' if met else ''}wrote {out}")
    return HeadlessRun(runner, recorder, metrics, out, outcomes, recording)


def write_outputs(recorder: Recorder, out: Path, fell: bool, wall_s: float, plots: bool = True,
                  expectations: tuple[Expectation, ...] = ()) -> tuple[dict, list[Outcome]]:
    """``metrics.json`` (with ``expectations`` checked), ``log.csv``, ``transitions.csv`` and
    (``plots``) the PNG plots of a recorded run into ``out``; returns the metrics and the outcomes."""
    metrics = recorder.metrics(fell, wall_s)
    outcomes = evaluate(expectations, metrics)
    metrics["expectations"] = [outcome.as_dict() for outcome in outcomes]
    (out / "metrics.json").write_text(json.dumps(metrics, indent=2) + "\n")
    recorder.write_log(out)
    if plots:
        # imported here: matplotlib takes 0.5 s to import, which only runs that plot should pay
        from wbosc.behaviors.headless.plots import write_plots  # noqa: PLC0415
        write_plots(recorder, out)
    return metrics, outcomes


def _run_loop(runner: BehaviorRunner, recorder: Recorder, recording: RunRecorder | None,
              watcher: SkillWatcher | None, options: HeadlessOptions, wall_start: float, probe: Probe | None) -> bool:
    """Tick until done; returns whether the robot fell."""
    completed_at: float | None = None
    next_report = 1.0
    logged, hits = runner.log.total, 0
    while runner.time < options.duration - 1e-9:
        command = runner.tick()
        recorder.record(command)
        if recording is not None:
            recording.record(command)
        if probe is not None:
            probe(runner)
        for hit in runner.limit_hits[hits:]:
            _say(options, f"  t={hit.time:7.3f}s  {hit.joint} at its {hit.side} limit (state {hit.state})")
        hits = len(runner.limit_hits)
        for record in runner.log.since(logged):
            _say(options, f"  t={record.time:7.3f}s  {record.from_state} -> {record.to_state}  ({record.cause})")
        logged = runner.log.total
        if runner.in_safe_mode:
            _say(options, f"  t={runner.time:7.3f}s  {runner.trip.describe()}")  # type: ignore[union-attr]  # in safe mode: the monitor tripped, trip is set
            return runner.fallen
        if runner.failed:
            _say(options, f"  t={runner.time:7.3f}s  failed: {runner.failed}")
            return False
        if runner.completed:
            completed_at = runner.time if completed_at is None else completed_at
            if runner.time - completed_at >= options.settle:
                return False
        if watcher is not None:
            result = watcher.poll(runner)
            if result is not None:
                if recording is not None:
                    recording.event("reload", ok=result.ok, message=result.message,
                                    skill=runner.skill.source if result.ok else None)
                _say(options, "  " + result.message)
                for line in result.problems:
                    _say(options, "    " + line)
        if runner.time >= next_report:
            rate = runner.time / (time.perf_counter() - wall_start)
            _say(options, f"  t={runner.time:5.1f}s  state={runner.current_state}  ({rate:.2f}x real time)")
            next_report += 1.0
    return False
