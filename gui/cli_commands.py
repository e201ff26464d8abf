"""Command-line entry points of the live system, for ``behaviors/cli.py``'s ``COMMANDS``.

* ``wbosc run SKILL.yaml`` (not ``--headless``): :func:`add_run_live_args` / :func:`run_live` — the
  engine in this process, the GUI in a child process, both on loopback, joined by zenoh.
* ``wbosc gui --connect ENDPOINT``: :func:`add_gui_args` / :func:`run_gui` — a GUI attached to a
  running engine.
* ``wbosc teleop``: :func:`add_teleop_args` / :func:`run_teleop` (:mod:`gui.teleop`).

``python -m gui.cli_commands {gui,teleop} ...`` runs the same functions (how ``run`` starts its
GUI child, independent of the console script).
"""

from __future__ import annotations

import argparse
import signal
import subprocess
import sys
from collections.abc import Sequence

from gui.teleop import add_teleop_args, run_teleop
from gui.zenoh_session import LOOPBACK, add_zenoh_args, client_endpoints, engine_endpoints

DEFAULT_GUI_PORT = 8080

__all__ = ["add_run_live_args", "run_live", "add_gui_args", "run_gui", "add_teleop_args", "run_teleop"]


def _stop_on_signals(stop: object) -> None:
    for number in (signal.SIGINT, signal.SIGTERM):
        signal.signal(number, lambda *_: stop())  # type: ignore[operator]


def _add_gui_server_args(parser: argparse.ArgumentParser | argparse._ArgumentGroup) -> None:
    parser.add_argument("--host", default=LOOPBACK, help=f"address the GUI web server binds (default {LOOPBACK})")
    parser.add_argument("--port", type=int, default=DEFAULT_GUI_PORT,
                        help=f"GUI web server port (default {DEFAULT_GUI_PORT}; the next free one if taken)")


# -- wbosc run (live) ---------------------------------------------------------------------------
def add_run_live_args(parser: argparse.ArgumentParser) -> None:
    """Options of the live (non-headless) ``run``, added to the existing ``run`` parser."""
    group = parser.add_argument_group("live run (GUI)")
    _add_gui_server_args(group)
    group.add_argument("--no-gui", action="store_true", help="serve the engine over zenoh only (attach with wbosc gui)")
    group.add_argument("--telemetry-hz", type=float, default=50.0, help="telemetry rate (default 50)")
    group.add_argument("--mesh-cell", type=float, default=None,
                       help="mesh simplification grid for the GUI in m (default 0.006; 0: full detail)")
    group.add_argument("--session", default="default", help="session name in the zenoh keys (default: default)")
    group.add_argument("--listen", action="append", default=None, metavar="ENDPOINT",
                       help="zenoh endpoint the engine listens on (default tcp/127.0.0.1:7447, next free port if taken)")
    group.add_argument("--connect", action="append", default=None, metavar="ENDPOINT",
                       help="zenoh router or peers to connect to; repeatable")


def run_live(args: argparse.Namespace) -> int:
    """The engine (this process, real time) plus, unless ``--no-gui``, a GUI child process."""
    from behaviors.live_service import LiveService  # noqa: PLC0415 (heavy imports)
    from behaviors.loader import SkillError  # noqa: PLC0415
    from gui.geometry import DEFAULT_CELL  # noqa: PLC0415

    listen, connect = engine_endpoints(args)
    try:
        service = LiveService(args.skill, listen=listen, connect=connect, session=args.session,
                              telemetry_hz=args.telemetry_hz, watch=args.watch, seed=args.seed,
                              mesh_cell=DEFAULT_CELL if args.mesh_cell is None else args.mesh_cell)
    except SkillError as exc:
        print(exc, file=sys.stderr)
        return 1
    except OSError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    service.open()
    engine_endpoint = listen[0].replace("0.0.0.0", LOOPBACK)
    print(f"engine: skill '{service.runner.skill.name}', zenoh {', '.join(listen)}, session '{args.session}'", flush=True)
    gui = None
    if not args.no_gui:
        gui = subprocess.Popen([sys.executable, "-m", "gui.cli_commands", "gui", "--connect", engine_endpoint,
                                "--host", args.host, "--port", str(args.port), "--session", args.session])
    else:
        print(f"engine: attach a GUI with: wbosc gui --connect {engine_endpoint}", flush=True)
    _stop_on_signals(service.stop)
    try:
        service.run(until=args.duration)
    finally:
        service.close()
        if gui is not None:
            gui.terminate()
            gui.wait(timeout=10)
    return 0


# -- wbosc gui ----------------------------------------------------------------------------------
def add_gui_args(parser: argparse.ArgumentParser) -> None:
    _add_gui_server_args(parser)
    add_zenoh_args(parser, client=True)


def run_gui(args: argparse.Namespace) -> int:
    from gui.app import GuiApp  # noqa: PLC0415 (viser import is slow)

    listen, connect = client_endpoints(args)
    app = GuiApp(args.host, args.port, listen, connect, args.session)
    note = "" if app.port == args.port else f" (port {args.port} was taken; using {app.port})"
    print(f"GUI: http://{args.host}:{app.port}{note}  ·  engine {', '.join(connect)}", flush=True)
    _stop_on_signals(app.stop)
    try:
        app.run()
    finally:
        app.close()
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m gui.cli_commands")
    sub = parser.add_subparsers(dest="command", required=True)
    add_gui_args(sub.add_parser("gui", help="attach a GUI to a running engine"))
    add_teleop_args(sub.add_parser("teleop", help="terminal keyboard teleoperation"))
    args = parser.parse_args(argv)
    return run_gui(args) if args.command == "gui" else run_teleop(args)


if __name__ == "__main__":
    sys.exit(main())
