"""The ``wbosc`` console script: the commands of :mod:`wbosc.behaviors.cli` plus the live ones.

:func:`main` parses the command line against :data:`COMMANDS` and runs the chosen subcommand
(:func:`~wbosc.behaviors.cli.build_parser`, :func:`~wbosc.behaviors.cli.run_command`); the
headless ones and the headless halves of ``run`` and ``bench`` are in :mod:`wbosc.behaviors.cli`,
the live ones in :mod:`wbosc.gui.live_cli` and :mod:`wbosc.gui.replay_cli`.

* ``wbosc run SKILL.yaml`` (not ``--headless``): :func:`~wbosc.gui.live_cli.run_live` — the engine
  in this process, the GUI in a child process, both on loopback, joined by zenoh. ``--headless``
  runs :mod:`wbosc.behaviors.cli`'s headless run.
* ``wbosc gui --connect ENDPOINT``: :func:`~wbosc.gui.live_cli.run_gui` — a GUI attached to a
  running engine.
* ``wbosc replay RUN``: :func:`~wbosc.gui.replay_cli.run_replay` — a recording in the browser.
* ``wbosc teleop``: :func:`run_teleop` (:mod:`wbosc.gui.teleop`).
* ``wbosc bench --latency``: GUI/teleop command latency over real zenoh sessions.

``python -m wbosc.gui.cli ...`` runs the same (how ``run`` starts its GUI child, independent of
the console script).
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from wbosc.behaviors import cli as headless_cli
from wbosc.behaviors.cli import Command, build_parser, run_command
from wbosc.gui.live_cli import add_gui_args, run_arguments, run_gui, run_skill
from wbosc.gui.replay_cli import add_replay_args, run_replay
from wbosc.gui.teleop import add_teleop_args, run_teleop


# -- wbosc bench --latency ---------------------------------------------------------------------
def _bench_arguments(parser: argparse.ArgumentParser) -> None:
    headless_cli.add_bench_arguments(parser)
    parser.add_argument("--latency", action="store_true",
                        help="measure GUI/teleop command latency and telemetry rate over real zenoh sessions")


def _bench(args: argparse.Namespace) -> int:
    if args.latency:
        from wbosc.gui.latency_bench import main as latency_main

        return int(latency_main(args) or 0)
    return headless_cli.run_bench(args)


#: The headless commands this script extends with their live options, in their place.
_EXTENDED = {
    "run": Command("run", "run a skill on the simulated robot (GUI by default, --headless for CI)",
                   run_arguments, run_skill),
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
