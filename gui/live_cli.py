"""The live commands of the ``wbosc`` console script: ``run`` with the GUI (the engine here, the
GUI in a child process, joined by zenoh on loopback) and ``gui`` (a GUI attached to a running
engine). :mod:`wbosc.gui.cli` puts them in the command table; the replay's live forks
(:mod:`wbosc.gui.replay_cli`) start :func:`run_live` too.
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
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, cast

from wbosc.behaviors import cli as headless_cli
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

if TYPE_CHECKING:
    from wbosc.behaviors.runtime.runner import BehaviorRunner

DEFAULT_GUI_PORT = 8080
ORPHAN_CHECK_PERIOD = 0.5  # s


def stop_on_signals(stop: Callable[[], object]) -> None:
    for number in (signal.SIGINT, signal.SIGTERM):
        signal.signal(number, lambda *_: stop())


def add_gui_server_args(parser: argparse.ArgumentParser | argparse._ArgumentGroup) -> None:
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
    add_gui_server_args(group)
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


def run_arguments(parser: argparse.ArgumentParser) -> None:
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
    import zenoh

    from wbosc.behaviors.format.loader import SkillError
    from wbosc.behaviors.live.geometry import DEFAULT_CELL
    from wbosc.behaviors.live.service import LiveService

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
    if service.recordings.path is not None:
        print(f"engine: recording into {service.recordings.path} (wbosc replay {service.recordings.path.parent})",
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
    stop_on_signals(service.stop)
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
    add_gui_server_args(parser)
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
    from wbosc.behaviors.recording.reader import Recording, RecordingError
    from wbosc.gui.app import GuiApp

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
    stop_on_signals(app.stop)
    if args.parent_pid is not None:
        _stop_when_orphaned(args.parent_pid, app.stop)
    try:
        app.run()
    finally:
        app.close()
    return 0
