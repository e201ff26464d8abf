"""The ``wbosc`` console script: the commands of :mod:`wbosc.behaviors.cli` plus the live ones.

:func:`main` parses the command line against :data:`COMMANDS` and runs the chosen subcommand
(:func:`~wbosc.behaviors.cli.build_parser`, :func:`~wbosc.behaviors.cli.run_command`); the live
ones are here, the headless ones and the headless halves of ``run`` and ``bench`` are in
:mod:`wbosc.behaviors.cli`.

* ``wbosc run SKILL.yaml`` (not ``--headless``): :func:`run_live` — the engine in this process, the
  GUI in a child process, both on loopback, joined by zenoh. ``--headless`` runs
  :mod:`wbosc.behaviors.cli`'s headless run.
* ``wbosc gui --connect ENDPOINT``: :func:`run_gui` — a GUI attached to a running engine.
* ``wbosc teleop``: :func:`run_teleop` (:mod:`wbosc.gui.teleop`).
* ``wbosc bench --latency``: GUI/teleop command latency over real zenoh sessions.

``python -m wbosc.gui.cli ...`` runs the same (how ``run`` starts its GUI child, independent of
the console script).
"""

from __future__ import annotations

import argparse
import os
import secrets
import signal
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, cast

from wbosc.behaviors import cli as headless_cli
from wbosc.behaviors.cli import Command, build_parser, run_command
from wbosc.behaviors.live.zenoh_session import (
    LOOPBACK,
    PASSWORD_VARIABLE,
    ZenohSecurity,
    add_security_args,
    add_zenoh_args,
    check_exposure,
    client_endpoints,
    engine_endpoints,
    security_from_args,
)
from wbosc.gui.teleop import add_teleop_args, run_teleop

if TYPE_CHECKING:
    from wbosc.behaviors.recording.reader import Recording
    from wbosc.behaviors.runtime.runner import BehaviorRunner
    from wbosc.gui.replay import ReplayApp

DEFAULT_GUI_PORT = 8080
ORPHAN_CHECK_PERIOD = 0.5  # s


def _stop_on_signals(stop: Callable[[], object]) -> None:
    for number in (signal.SIGINT, signal.SIGTERM):
        signal.signal(number, lambda *_: stop())


def _add_gui_server_args(parser: argparse.ArgumentParser | argparse._ArgumentGroup) -> None:
    parser.add_argument("--host", default=LOOPBACK, help=f"address the GUI web server binds (default {LOOPBACK})")
    parser.add_argument("--allow-host", action="append", default=[], metavar="NAME",
                        help="a host name or address browsers may use to reach the GUI besides localhost and the "
                             "bound address (e.g. this machine's name when --host 0.0.0.0); repeatable")
    parser.add_argument("--port", type=int, default=DEFAULT_GUI_PORT,
                        help=f"GUI web server port (default {DEFAULT_GUI_PORT}; the next free one if taken)")


# -- wbosc run (live) ---------------------------------------------------------------------------
def add_run_live_args(parser: argparse.ArgumentParser) -> None:
    """Options of the live (non-headless) ``run``, added to the existing ``run`` parser."""
    group = parser.add_argument_group("live run (GUI)")
    _add_gui_server_args(group)
    add_engine_args(group)


def add_engine_args(group: argparse._ArgumentGroup) -> None:
    """The live engine's own options (a live run's, a live fork's)."""
    group.add_argument("--no-gui", action="store_true", help="serve the engine over zenoh only (attach with wbosc gui)")
    group.add_argument("--telemetry-hz", type=float, default=50.0, help="telemetry rate (default 50)")
    group.add_argument("--reload-budget", type=float, default=None, metavar="S",
                       help="CPU seconds a hot-reload validation may take before the edit is refused (default 5)")
    group.add_argument("--mesh-cell", type=float, default=None,
                       help="mesh simplification grid for the GUI in m (default 0.006; 0: full detail)")
    group.add_argument("--session", default="default", help="session name in the zenoh keys (default: default)")
    group.add_argument("--listen", action="append", default=None, metavar="ENDPOINT",
                       help="zenoh endpoint the engine listens on "
                            "(default tcp/127.0.0.1:7447, next free port if taken)")
    group.add_argument("--connect", action="append", default=None, metavar="ENDPOINT",
                       help="zenoh router or peers to connect to; repeatable")
    add_security_args(group, engine=True)


def _run_arguments(parser: argparse.ArgumentParser) -> None:
    headless_cli.add_run_arguments(parser)
    add_run_live_args(parser)


def run_skill(args: argparse.Namespace) -> int:
    """`wbosc run`: headless (:func:`wbosc.behaviors.cli.run_headless_skill`) or live (:func:`run_live`)."""
    if args.headless:
        return headless_cli.run_headless_skill(args)
    args.watch = args.watch is not False
    return run_live(args)


def run_live(args: argparse.Namespace, runner: BehaviorRunner | None = None, recorded: Path | None = None,
             until: float | None = None) -> int:
    """The engine (this process, real time) plus, unless ``--no-gui``, a GUI child process.
    ``runner``: go on with it (a live fork) instead of starting ``args.skill``; ``recorded``: the
    recording the GUI draws it against; ``until``: the simulated time to stop at (default
    ``args.duration``)."""
    import zenoh  # noqa: PLC0415

    from wbosc.behaviors.format.loader import SkillError  # noqa: PLC0415
    from wbosc.behaviors.live.geometry import DEFAULT_CELL  # noqa: PLC0415
    from wbosc.behaviors.live.service import LiveService  # noqa: PLC0415 (heavy imports)

    listen, connect = engine_endpoints(args)
    security = security_from_args(args)
    try:
        check_exposure(listen, security, args.zenoh_insecure)
    except ValueError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    gui_security, gui_password = None, None
    if security.users_file is not None and not args.no_gui:  # its own GUI child authenticates too
        security, gui_security, gui_password = _with_gui_user(security, args)
    try:
        service = LiveService(args.skill, listen=listen, connect=connect, session=args.session, security=security,
                              telemetry_hz=args.telemetry_hz, watch=args.watch, seed=args.seed,
                              safe_mode=args.safe_mode, saturation_time=args.saturation_time,
                              mesh_cell=DEFAULT_CELL if args.mesh_cell is None else args.mesh_cell,
                              record=bool(args.record), out=Path(args.out) if args.out else None,
                              record_every=args.record_every, reload_budget=args.reload_budget, runner=runner)
    except SkillError as exc:
        print(exc, file=sys.stderr)
        return 1
    except OSError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    try:
        service.open()
    except zenoh.ZError as exc:
        reason = str(exc).split(" at /", 1)[0]  # zenoh appends its source locations
        if "Address already in use" in reason:
            reason = "the port is in use (another engine?); choose a free one with --listen tcp/127.0.0.1:PORT"
        print(f"error: cannot listen on {', '.join(listen)}: {reason}", file=sys.stderr)
        return 1
    engine_endpoint = listen[0].replace("0.0.0.0", LOOPBACK)
    print(f"engine: skill '{service.runner.skill.name}', zenoh {', '.join(listen)}, session '{args.session}'",
          flush=True)
    for warning in service.runner.skill.warnings:  # e.g. a goal out of reach: said before the run, which goes on
        print(warning, file=sys.stderr, flush=True)
    if service.recording is not None:
        print(f"engine: recording into {service.recording.path} (wbosc replay {service.recording.path.parent})",
              flush=True)
    gui = None
    if not args.no_gui:
        credentials = ["--zenoh-user", cast(str, gui_security.user)] if gui_security is not None else []  # generated
        gui = subprocess.Popen([sys.executable, "-m", "wbosc.gui.cli", "gui", "--connect", engine_endpoint,
                                "--host", args.host, "--port", str(args.port), "--session", args.session,
                                "--parent-pid", str(os.getpid()), *(f"--allow-host={h}" for h in args.allow_host),
                                *credentials, *(["--recorded", str(recorded)] if recorded is not None else [])],
                               env={**os.environ, PASSWORD_VARIABLE: gui_password or ""})
    else:
        print(f"engine: attach a GUI with: wbosc gui --connect {engine_endpoint}", flush=True)
    _stop_on_signals(service.stop)
    try:
        service.run(until=args.duration if until is None else until)
    finally:
        service.close()
        if gui is not None:
            gui.terminate()
            gui.wait(timeout=10)
        if gui_security is not None:
            Path(security.users_file).unlink(missing_ok=True)  # type: ignore[arg-type]  # the engine's security has a users file here
    return 0


def _with_gui_user(security: ZenohSecurity, args: argparse.Namespace) -> tuple[ZenohSecurity, ZenohSecurity, str]:
    """The engine's security with one more user, for its GUI child: a private copy of the users
    file (mode 600) with a generated name and password; returns (engine's, GUI's, password)."""
    name, password = f"wbosc-gui-{secrets.token_hex(4)}", secrets.token_urlsafe(24)
    handle, path = tempfile.mkstemp(prefix="wbosc-zenoh-users-", suffix=".txt")  # created with mode 600
    with os.fdopen(handle, "w", encoding="utf-8") as users:
        users.write(Path(security.users_file).read_text(encoding="utf-8").rstrip("\n") + f"\n{name}:{password}\n")  # type: ignore[arg-type]  # the engine's security has a users file here
    engine = ZenohSecurity(users_file=Path(path), viewers=security.viewers, config_file=security.config_file)
    return engine, ZenohSecurity(user=name, password=password), password


# -- wbosc gui ----------------------------------------------------------------------------------
def add_gui_args(parser: argparse.ArgumentParser) -> None:
    _add_gui_server_args(parser)
    add_zenoh_args(parser, client=True)
    parser.add_argument("--parent-pid", type=int, default=None, help=argparse.SUPPRESS)  # `wbosc run`'s GUI child
    parser.add_argument("--recorded", metavar="RECORDING", type=Path, default=None,
                        help="draw this recorded run over the engine at the engine's time (ghost robot, dashed "
                             "curves): a live fork's GUI")


def _stop_when_orphaned(parent_pid: int, stop: Callable[[], None]) -> None:
    """Stop the GUI once the process that started it is gone (even SIGKILLed: it cannot tell us)."""
    def watch() -> None:
        while os.getppid() == parent_pid:
            time.sleep(ORPHAN_CHECK_PERIOD)
        stop()

    threading.Thread(target=watch, name="wbosc-parent-watch", daemon=True).start()


def run_gui(args: argparse.Namespace) -> int:
    from wbosc.behaviors.recording.reader import Recording, RecordingError  # noqa: PLC0415
    from wbosc.gui.app import GuiApp  # noqa: PLC0415 (viser import is slow)

    listen, connect = client_endpoints(args)
    try:
        recorded = Recording.open(args.recorded) if args.recorded is not None else None
    except RecordingError as exc:
        print(f"wbosc gui: {exc}", file=sys.stderr)
        return 1
    app = GuiApp(args.host, args.port, listen, connect, args.session, args.allow_host, security_from_args(args),
                 recorded)
    note = "" if app.port == args.port else f" (port {args.port} was taken; using {app.port})"
    print(f"GUI: http://{args.host}:{app.port}{note}  ·  engine {', '.join(connect)}", flush=True)
    _stop_on_signals(app.stop)
    if args.parent_pid is not None:
        _stop_when_orphaned(args.parent_pid, app.stop)
    try:
        app.run()
    finally:
        app.close()
    return 0


# -- wbosc replay ------------------------------------------------------------------------------
MEASURED_FRAMES = 200


def add_replay_args(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("run", metavar="RUN_DIR_OR_FILE", help="a run's output folder or its recording.mcap")
    _add_gui_server_args(parser)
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
    from wbosc.behaviors.recording.reader import Recording, RecordingError  # noqa: PLC0415 (heavy imports)
    from wbosc.gui.replay import ReplayApp  # noqa: PLC0415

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
    _stop_on_signals(app.stop)
    try:
        app.run()
    finally:
        app.close()
    return 0


def _live_fork(args: argparse.Namespace, recording: Recording) -> int:
    """``wbosc replay RUN --fork-at T --live``: the recorded run again to T (checked against its
    checkpoints), then on as a live engine (:func:`run_live`) whose GUI draws the recording over it."""
    from wbosc.behaviors.format.loader import SkillError, load_skill  # noqa: PLC0415
    from wbosc.behaviors.recording.fork import ForkError, resume_at  # noqa: PLC0415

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
    from wbosc.behaviors.format.loader import SkillError, load_skill  # noqa: PLC0415
    from wbosc.behaviors.recording.fork import resume_at, run_fork  # noqa: PLC0415
    from wbosc.behaviors.recording.reader import Recording  # noqa: PLC0415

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
    import numpy as np  # noqa: PLC0415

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


# -- wbosc bench --latency ---------------------------------------------------------------------
def _bench_arguments(parser: argparse.ArgumentParser) -> None:
    headless_cli.add_bench_arguments(parser)
    parser.add_argument("--latency", action="store_true",
                        help="measure GUI/teleop command latency and telemetry rate over real zenoh sessions")


def _bench(args: argparse.Namespace) -> int:
    if args.latency:
        from wbosc.gui.latency_bench import main as latency_main  # noqa: PLC0415

        return int(latency_main(args) or 0)
    return headless_cli.run_bench(args)


#: The headless commands this script extends with their live options, in their place.
_EXTENDED = {
    "run": Command("run", "run a skill on the simulated robot (GUI by default, --headless for CI)",
                   _run_arguments, run_skill),
    "bench": Command("bench", "benchmark the standard scenario: accuracy, tick time, real-time factor",
                     _bench_arguments, _bench),
}

#: Every ``wbosc`` subcommand: the headless ones (``run`` and ``bench`` extended), then the live ones.
COMMANDS: list[Command] = [
    *(_EXTENDED.get(command.name, command) for command in headless_cli.COMMANDS),
    Command("gui", "attach a browser GUI to a running engine (zenoh)", add_gui_args, run_gui),
    Command("teleop", "keyboard teleoperation of a running engine from a terminal (zenoh)",
            add_teleop_args, run_teleop),
    Command("replay", "replay a recorded run in the browser: timeline, scene, state machine, plots",
            add_replay_args, run_replay),
]


def main(argv: Sequence[str] | None = None) -> int:
    """The ``wbosc`` console script: parse, then run the chosen subcommand."""
    return run_command(build_parser(COMMANDS).parse_args(argv))


if __name__ == "__main__":
    sys.exit(main())
