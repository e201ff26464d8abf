"""``wbosc replay``: a recorded run in the browser (:mod:`wbosc.gui.replay`), its headless forks
(the replay's Fork here button, ``--fork-at T``) and live ones (``--fork-at T --live``, the Go live
from here button, which run :func:`wbosc.gui.live_cli.run_live` from the recorded state).
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from wbosc.behaviors.recording.reader import Recording
    from wbosc.gui.replay import ReplayApp
from wbosc.gui.live_cli import add_engine_args, add_gui_server_args, run_live, stop_on_signals

# -- wbosc replay ------------------------------------------------------------------------------
MEASURED_FRAMES = 200


def add_replay_args(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("run", metavar="RUN_DIR_OR_FILE", help="a run's output folder or its recording.mcap")
    add_gui_server_args(parser)
    parser.add_argument("--measure", action="store_true",
                        help=f"print how long opening took and the time to draw {MEASURED_FRAMES} frames at random "
                             "times (median, p99), then exit")
    parser.add_argument("--fork-at", type=float, metavar="T",
                        help="fork the run at T s: run the recorded skill again to T, then on (with --skill) to the "
                             "recording's end; the fork is shown over the recording (ghost robot, dashed curves)")
    parser.add_argument("--skill", metavar="EDITED.yaml",
                        help="the skill a fork goes on with from T (same robot and scene; default: the recorded one)")
    live = parser.add_argument_group("live fork (--fork-at T --live)")
    live.add_argument("--live", action="store_true",
                      help="with --fork-at: go on from T as a live engine (real time, zenoh, the GUI with the "
                           "recorded run drawn over it as a ghost and dashed curves) instead of replaying a headless "
                           "fork; its skill file (--skill) is hot-reloaded, the fork recorded in RUN/fork-live-<T>/")
    live.add_argument("--duration", type=float, default=None, metavar="S",
                      help="stop the live fork after S simulated seconds (default: run until stopped)")
    add_engine_args(live)


def run_replay(args: argparse.Namespace) -> int:
    """``wbosc replay``: the recording in the browser (:mod:`wbosc.gui.replay`)."""
    start, cpu = time.perf_counter(), time.process_time()
    from wbosc.behaviors.recording.reader import Recording, RecordingError
    from wbosc.gui.replay import ReplayApp

    imported = time.perf_counter()
    try:
        recording = Recording.open(args.run)
    except RecordingError as exc:
        print(f"wbosc replay: {exc}", file=sys.stderr)
        return 1
    read = time.perf_counter()
    if args.live:
        return _live_fork(args, recording)
    try:
        make_fork = _fork_maker(recording.path, args.skill)
    except ValueError as exc:  # the edited skill does not load
        print(f"wbosc replay: {exc}", file=sys.stderr)
        return 1
    ghost = None
    if args.fork_at is not None:
        try:
            ghost = make_fork(args.fork_at)
        except ValueError as exc:  # ForkError: outside the recording, not reproducible...
            print(f"wbosc replay: {exc}", file=sys.stderr)
            return 1
        read = time.perf_counter()
    app = ReplayApp(recording, args.host, args.port, args.allow_host, fork=make_fork, ghost=ghost,
                    go_live=_live_fork_launcher(recording.path, args.skill, args.host))
    shown = time.perf_counter()
    minutes = (recording.end_time - recording.start_time) / 60.0
    print(f"replay: http://{args.host}:{app.port}  ·  {recording.path} ({minutes:.1f} simulated min, "
          f"{'finished' if recording.complete else 'cut short'}); opened in {shown - start:.2f} s "
          f"(imports {imported - start:.2f}, file {read - imported:.2f}, scene and panels {shown - read:.2f}; "
          f"{time.process_time() - cpu:.2f} s of CPU: on a loaded machine the wall time is longer)", flush=True)
    if args.measure:
        return _measure_replay(app)
    stop_on_signals(app.stop)
    try:
        app.run()
    finally:
        app.close()
    return 0


def _live_fork(args: argparse.Namespace, recording: Recording) -> int:
    """``wbosc replay RUN --fork-at T --live``: the recorded run again to T (checked against its
    checkpoints), then on as a live engine (:func:`run_live`) whose GUI draws the recording over it."""
    from wbosc.behaviors.format.loader import SkillError, load_skill
    from wbosc.behaviors.recording.fork import ForkError, resume_at

    if args.fork_at is None:
        print("wbosc replay: --live needs --fork-at T (the time to go on live from)", file=sys.stderr)
        return 2
    try:
        edited = load_skill(args.skill) if args.skill is not None else None
        print(f"fork: running {recording.info.get('skill', '?')} again to t = {args.fork_at:g} s ...", flush=True)
        fork = resume_at(recording, args.fork_at, edited)
    except (SkillError, ForkError) as exc:
        print(f"wbosc replay: {exc}", file=sys.stderr)
        return 1
    finally:
        recording.close()
    runner, at = fork.runner, fork.runner.time
    print(f"fork: {fork.checked} physics checkpoints matched on the way; {fork.reloaded or 'the recorded skill'}; "
          f"live from t = {at:.3f} s in '{runner.current_state}'", flush=True)
    info = recording.info
    args.skill = args.skill or str(info.get("skill_path", "skill.yaml"))
    args.watch, args.record, args.seed = args.skill is not None and Path(args.skill).is_file(), True, info.get("seed")
    args.safe_mode, args.saturation_time = info.get("safe_mode", "damping"), info.get("saturation_time", 1.0)
    args.out, args.record_every = str(recording.path.parent / f"fork-live-{at:.3f}"), int(info.get("every", 5))
    return run_live(args, runner=runner, recorded=recording.path,
                    until=None if args.duration is None else at + args.duration)


#: Seconds a live fork started from the replay's button may take to re-run and show its GUI.
LIVE_FORK_START_TIMEOUT = 120.0


def _live_fork_launcher(path: Path, edited: str | None, host: str) -> Callable[[float], str]:
    """What the replay's Go live from here button calls: ``wbosc replay PATH --fork-at T --live`` in
    a session of its own (it outlives the replay; its output goes to ``fork-live-<T>.log`` beside the
    recording), returning the address its GUI prints."""

    def launch(at: float) -> str:
        argv = [sys.executable, "-m", "wbosc.gui.cli", "replay", str(path), "--fork-at", f"{at:.6g}", "--live",
                "--host", host, *(["--skill", edited] if edited is not None else [])]
        log = path.parent / f"fork-live-{at:.3f}.log"
        with open(log, "w", encoding="utf-8") as output:
            process = subprocess.Popen(argv, stdout=output, stderr=subprocess.STDOUT, start_new_session=True,
                                       env={**os.environ, "PYTHONUNBUFFERED": "1"})
        deadline = time.monotonic() + LIVE_FORK_START_TIMEOUT
        while time.monotonic() < deadline:
            lines = log.read_text(encoding="utf-8", errors="replace").splitlines()
            address = next((line.split()[1] for line in lines if line.startswith("GUI: http")), None)
            if address is not None:
                return f"{address} (engine output: {log})"
            if process.poll() is not None:
                raise ValueError(f"the live fork ended (exit code {process.returncode}): {' / '.join(lines[-3:])}")
            time.sleep(0.2)
        raise TimeoutError(f"the live fork printed no GUI address in {LIVE_FORK_START_TIMEOUT:g} s; see {log}")

    return launch


def _fork_maker(path: Path, edited: str | None) -> Callable[[float], Recording]:
    """What makes a fork of the recording at ``path`` at a time: its own reader (the replay's is
    busy drawing), the edited skill if any, the fork recorded in ``<run>/fork-<T>/``."""
    from wbosc.behaviors.format.loader import SkillError, load_skill
    from wbosc.behaviors.recording.fork import resume_at, run_fork
    from wbosc.behaviors.recording.reader import Recording

    skill, text = None, None
    if edited is not None:
        try:
            skill, text = load_skill(edited), Path(edited).read_text(encoding="utf-8")
        except (SkillError, OSError) as exc:
            raise ValueError(f"{edited}: {exc}") from None

    def make(at: float) -> Recording:
        with Recording.open(path) as source:
            print(f"fork: running {source.info.get('skill', '?')} again to t = {at:g} s ...", flush=True)
            fork = resume_at(source, at, skill)
            out = path.parent / f"fork-{fork.runner.time:.3f}"
            forked = run_fork(fork, out, text if text is not None else source.skill_text)
        print(f"fork: {fork.checked} physics checkpoints matched on the way; "
              f"{fork.reloaded or 'the recorded skill'}; recorded into {forked}", flush=True)
        return Recording.open(forked)

    return make


def _measure_replay(app: ReplayApp) -> int:
    """Draw frames at random times as a scrub would; print the times (server side: decode and
    scene update, with every chunk read from the file when it is not among the cached ones)."""
    import numpy as np

    recording = app.recording
    times = np.random.default_rng(0).uniform(recording.start_time, recording.end_time, MEASURED_FRAMES)
    seconds, cpu = [], []
    for at in times:
        started = time.process_time()
        seconds.append(app.render_time(float(at)) * 1e3)
        cpu.append((time.process_time() - started) * 1e3)
    print(f"scrub: {MEASURED_FRAMES} frames at random times, draw median {np.median(seconds):.1f} ms, "
          f"p99 {np.percentile(seconds, 99):.1f} ms, max {max(seconds):.1f} ms (CPU median {np.median(cpu):.1f} ms, "
          f"p99 {np.percentile(cpu, 99):.1f} ms)", flush=True)
    app.close()
    return 0
