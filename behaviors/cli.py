"""The ``wbosc`` command line: the commands that need no GUI (validate, schema, headless run, bench).

Subcommands are entries of :data:`COMMANDS`: adding one is a function that fills its argparse
parser, a function that runs it, and one :class:`Command` line (see the REGISTRATION POINT below).

One path, top-down: the ``wbosc`` console script is :func:`wbosc.gui.cli.main`. It lists every
subcommand (these, ``run`` and ``bench`` extended with their live options, plus ``gui`` and
``teleop``), builds its parser with :func:`build_parser` and runs the chosen one with
:func:`run_command`; a headless ``run`` or ``bench`` then calls the functions here. This module
never calls back up (it imports nothing of the GUI); :func:`main` runs the headless commands alone
(``python -m wbosc.behaviors.cli``).
No input file, however broken, produces a Python traceback: problems are printed as
``file:line:col: severity: message`` and the exit code says what happened (0 ok, 1 problems,
2 usage error).
"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

from wbosc.behaviors.runtime.safety import SAFE_MODES, SATURATION_TIME  # light: `wbosc --help` stays fast


@dataclass(frozen=True)
class Command:
    name: str
    help: str
    add_arguments: Callable[[argparse.ArgumentParser], None]
    run: Callable[[argparse.Namespace], int]


def positive_float(text: str) -> float:
    """argparse type: a finite number > 0."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not (value > 0 and value != float("inf")):
        raise argparse.ArgumentTypeError(f"expected a positive finite number, got {text!r}")
    return value


def non_negative_float(text: str) -> float:
    """argparse type: a finite number >= 0."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not 0.0 <= value < float("inf"):
        raise argparse.ArgumentTypeError(f"expected a finite number >= 0, got {text!r}")
    return value


def positive_int(text: str) -> int:
    """argparse type: an integer >= 1."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected an integer >= 1, got {text!r}")
    return value


# -- validate -----------------------------------------------------------------------------------
def _validate_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("files", nargs="*", metavar="FILE", help="skill files (YAML)")
    parser.add_argument("--robot", metavar="FILE", help="check a robot description (a shipped name or a YAML file) "
                                                         "alone, as `wbosc describe` does")
    parser.add_argument("-q", "--quiet", action="store_true", help="print problems only, no 'ok' lines")
    parser.add_argument("--no-warnings", action="store_true", help="do not print warnings")
    parser.add_argument("--strict", "-W", "--warnings-as-errors", dest="strict", action="store_true",
                        help="warnings are errors: exit 1 on any (an unreachable goal, an unused template, ...)")


def _validate(args: argparse.Namespace) -> int:
    from wbosc.behaviors.format.loader import check_skill

    if not args.files and not args.robot:
        print("wbosc validate: give skill files, or --robot FILE", file=sys.stderr)
        return 2
    failed = False
    if args.robot:
        from wbosc.controller.robot_report import run_describe

        failed = run_describe(args.robot, findings_only=True) != 0
    for file in args.files:
        try:
            skill, problems = check_skill(file)
        except Exception as exc:  # last line of defence: a bug here must not become a traceback
            print(f"{file}:1:1: error: internal error while validating ({type(exc).__name__}: {exc}); "
                  "please report it", file=sys.stderr)
            failed = True
            continue
        warnings = [p for p in problems if p.severity == "warning"]
        for problem in problems:
            if problem.severity == "warning" and args.no_warnings:
                continue
            print(problem, file=sys.stderr)
        if skill is None or (warnings and args.strict):
            failed = True
        elif not args.quiet:
            suffix = f" ({len(warnings)} warning{'s' if len(warnings) != 1 else ''})" if warnings else ""
            print(f"{file}: ok{suffix}")
    return 1 if failed else 0


# -- describe -----------------------------------------------------------------------------------
def _describe_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("robot", metavar="ROBOT", help="a shipped robot (g1, ...) or a robot description YAML file")
    parser.add_argument("--json", action="store_true", help="print one JSON object (summary and problems)")


def _describe(args: argparse.Namespace) -> int:
    from wbosc.controller.robot_report import run_describe

    return run_describe(args.robot, as_json=args.json)


# -- schema -------------------------------------------------------------------------------------
def _schema_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--robot", help="add this robot's contact names as enums (better completion)")
    parser.add_argument("-o", "--output", help="write to this file instead of stdout")


def _schema(args: argparse.Namespace) -> int:
    from wbosc.behaviors.format.schema import RegistryUnavailable, schema_json

    robot = None
    if args.robot:
        from wbosc.controller.robot_description import RobotDescriptionError, load_robot
        try:
            robot = load_robot(args.robot)
        except RobotDescriptionError as exc:
            print(f"error: {exc}", file=sys.stderr)
            return 2
    try:
        text = schema_json(robot=robot) + "\n"
    except RegistryUnavailable as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    if args.output:
        try:
            with open(args.output, "w", encoding="utf-8") as handle:
                handle.write(text)
        except OSError as exc:
            print(f"error: cannot write {args.output}: {exc.strerror or exc}", file=sys.stderr)
            return 1
    else:
        sys.stdout.write(text)
    return 0


# -- run --------------------------------------------------------------------------------------------
#: ``wbosc run --help``'s exit codes (those of :mod:`wbosc.behaviors.headless.run`, and the CLI's own).
RUN_EXIT_CODES = """\
exit codes (headless):
  0  completed: a terminal state reached without a fall, every expectation met
  1  not completed: a state timed out without a fallback, or the duration ran out
  2  usage error, or the skill file has errors (file:line:col)
  3  internal error (please report it)
  4  stopped in safe mode: the robot fell, or a fault (non-finite state, saturation)
  5  an expectation of the skill's expect: block failed (metrics.json's expectations say which)
"""


def add_run_arguments(parser: argparse.ArgumentParser) -> None:
    parser.epilog = RUN_EXIT_CODES
    parser.formatter_class = argparse.RawDescriptionHelpFormatter
    parser.add_argument("skill", metavar="SKILL.yaml", help="skill file to run")
    parser.add_argument("--headless", action="store_true",
                        help="no GUI: run as fast as possible, write metrics, log, plots")
    parser.add_argument("--duration", type=positive_float, default=None, help="stop after this many simulated seconds")
    parser.add_argument("--out", help="output folder (default runs/<skill>-<timestamp>)")
    parser.add_argument("--seed", type=int, default=None,
                        help="start from home with the joints that carry no contact perturbed by up to 0.05 rad, "
                             "drawn from this seed (same seed, same run); default: exactly at home")
    parser.add_argument("--log-every", type=positive_int, default=5,
                        help="record every Nth tick in log.csv (default 5: 200 Hz)")
    parser.add_argument("--no-plots", action="store_true", help="skip the PNG plots")
    parser.add_argument("--record", action=argparse.BooleanOptionalAction, default=None,
                        help="write recording.mcap (replay with wbosc replay; default: on headless, off live)")
    parser.add_argument("--record-every", type=positive_int, default=5,
                        help="sample every Nth tick into the recording (default 5: 200 Hz)")
    parser.add_argument("--watch", action=argparse.BooleanOptionalAction, default=None,
                        help="hot-reload the skill file when it changes (default: on with the GUI, off headless)")
    parser.add_argument("--safe-mode", choices=SAFE_MODES, default="damping",
                        help="torques after a fall or fault: damping (brake every joint, default) or zero")
    parser.add_argument("--saturation-time", type=positive_float, default=SATURATION_TIME, metavar="S",
                        help="go to safe mode when a joint torque stays at its limit this long "
                             f"(default {SATURATION_TIME:g} s)")
    parser.add_argument("-q", "--quiet", action="store_true", help="no progress output")


def run_headless_skill(args: argparse.Namespace) -> int:
    """A headless run (the live run with its GUI is added by :mod:`wbosc.gui.cli`); exit code."""
    from wbosc.behaviors.headless.run import DEFAULT_DURATION, HeadlessOptions, run_headless

    return run_headless(HeadlessOptions(
        skill=Path(args.skill),
        duration=args.duration if args.duration is not None else DEFAULT_DURATION,
        out=Path(args.out) if args.out else None,
        seed=args.seed,
        log_every=args.log_every,
        plots=not args.no_plots,
        watch=bool(args.watch),
        quiet=args.quiet,
        safe_mode=args.safe_mode,
        saturation_time=args.saturation_time,
        record=args.record is not False,
        record_every=args.record_every,
    ))


# -- bench ------------------------------------------------------------------------------------------
def add_bench_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.add_argument("--duration", type=positive_float, default=10.0, help="simulated seconds (default 10)")
    parser.add_argument("--no-internal-forces", action="store_true",
                        help="disable the internal-force / CoP controller (shows why it is needed)")
    parser.add_argument("--robot", default="g1", metavar="NAME|PATH",
                        help="a shipped robot or a robot description file (default g1)")
    parser.add_argument("--scaling", action="store_true",
                        help="tick cost vs number of task levels (1-32) and vs contact sets, as a table")
    parser.add_argument("--ticks", type=positive_int, default=1000, help="timed ticks per --scaling configuration")
    parser.add_argument("--model-rate", type=positive_float, metavar="HZ",
                        help="update the dynamic model and operators at HZ (dividing the 1 kHz servo rate); "
                             "also runs single-rate to report the tracking cost")
    parser.add_argument("--amplitude", type=positive_float, metavar="M",
                        help="four-contacts: the table top's vertical stroke amplitude (default the skill's, 0.02 m)")
    parser.add_argument("--frequency", type=positive_float, metavar="HZ",
                        help="four-contacts: the table top's stroke frequency (default the skill's, 0.6 Hz)")
    parser.add_argument("--recording", metavar="SKILL.yaml",
                        help="time the recorders on this skill (per tick, same run), the recording's size per "
                             "simulated minute, and write a --minutes long recording to time wbosc replay on")
    parser.add_argument("--minutes", type=positive_float, default=10.0,
                        help="length of the long recording --recording writes (default 10)")
    parser.add_argument("--out", help="output folder of --recording (default runs/recording-bench-<time>)")
    parser.add_argument("--skills", nargs="*", metavar="SKILL.yaml",
                        help="run each skill (default: every shipped one) headless with its recorders for --duration "
                             "simulated seconds: control tick, physics step, runner and recorder overhead, rtf")
    parser.add_argument("--scenario", choices=BENCH_SCENARIOS, default="standard",
                        help="standard: CoM sway + reach (timing); four-contacts: the seed's Fig. 12, leaning on a "
                             "moving and a static table (tension and CoM tracking measured in MuJoCo)")


#: ``wbosc bench --scenario`` choices.
BENCH_SCENARIOS = ("standard", "four-contacts")


def run_bench(args: argparse.Namespace) -> int:
    if args.skills is not None:
        from wbosc.behaviors.tools.skills_bench import main as skills_main

        return skills_main(args.skills, args.duration, args.json)
    if args.recording:
        from wbosc.behaviors.tools.recording_bench import main as recording_main

        return recording_main(args.recording, args.duration, args.minutes, Path(args.out) if args.out else None,
                              args.json)
    if args.scenario == "four-contacts":
        if args.no_internal_forces or args.scaling or args.model_rate:
            print("wbosc bench: --no-internal-forces, --scaling and --model-rate apply to the standard scenario only",
                  file=sys.stderr)
            return 2
        from wbosc.behaviors.tools.four_contacts_bench import main as four_contacts_main

        return four_contacts_main(args.duration, args.json, args.amplitude, args.frequency)
    if args.amplitude or args.frequency:
        print("wbosc bench: --amplitude and --frequency apply to the four-contacts scenario only", file=sys.stderr)
        return 2
    if args.scaling:
        from wbosc.behaviors.tools.bench_scaling import main as scaling_main

        return scaling_main(args.json, args.ticks)
    from wbosc.behaviors.tools.bench import main as bench_main

    try:
        return bench_main(args.duration, args.json, not args.no_internal_forces, args.model_rate, args.robot)
    except ValueError as exc:  # an unknown robot (RobotDescriptionError), a model rate not dividing the servo rate
        print(f"wbosc bench: {exc}", file=sys.stderr)
        return 2


# -- experiments --------------------------------------------------------------------------------
def _experiments_arguments(parser: argparse.ArgumentParser) -> None:
    from wbosc.behaviors.tools.experiments.names import EXPERIMENT_NAMES

    parser.add_argument("--only", action="append", choices=list(EXPERIMENT_NAMES), metavar="NAME",
                        help=f"run only this experiment (repeatable): {', '.join(EXPERIMENT_NAMES)}")
    parser.add_argument("--out", help="output folder (default runs/experiments-<timestamp>)")
    parser.add_argument("--json", action="store_true", help="print one JSON object keyed by experiment")
    parser.add_argument("-q", "--quiet", action="store_true", help="no progress output")


def _experiments(args: argparse.Namespace) -> int:
    from wbosc.behaviors.tools.experiments.command import main as experiments_main

    return experiments_main(args.only, Path(args.out) if args.out else None, args.json, args.quiet)


# -- soak -------------------------------------------------------------------------------------------
DEFAULT_SOAK_WINDOW = 60.0  # simulated seconds


def add_soak_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("skill", metavar="SKILL.yaml", help="skill file to run")
    parser.add_argument("--minutes", type=positive_float, default=30.0, help="simulated minutes (default 30)")
    parser.add_argument("--window", type=positive_float, default=DEFAULT_SOAK_WINDOW,
                        help=f"simulated seconds per report line (default {DEFAULT_SOAK_WINDOW:g})")
    parser.add_argument("--out", help="output folder (default runs/<skill>-soak-<timestamp>)")
    parser.add_argument("--seed", type=int, default=0, help="random seed")
    parser.add_argument("--json", action="store_true", help="print the report as one JSON object")
    parser.add_argument("-q", "--quiet", action="store_true", help="no progress lines")
    parser.add_argument("--live", action="store_true",
                        help="run a live engine (over zenoh) for --minutes of wall time and watch it from outside; "
                             "prints JSON: worst tick, deadline misses, RSS growth per minute")
    parser.add_argument("--hostile", action="store_true",
                        help="with --live: send what a hostile client would (floods, bad and replayed messages)")


def run_soak(args: argparse.Namespace) -> int:
    if args.live:
        from wbosc.behaviors.tools.live_soak import run_live_soak

        return run_live_soak(args)
    if args.hostile:
        print("error: --hostile needs --live (a hostile client talks to a live engine)", file=sys.stderr)
        return 2
    from wbosc.behaviors.tools.soak import run_soak as soak

    return soak(args)


# -- sweep ------------------------------------------------------------------------------------------
def add_sweep_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("file", metavar="FILE",
                        help="a skill with a sweep: block, or a sweep file (skill: PATH, sweep:)")
    parser.add_argument("--jobs", "-j", type=positive_int, default=None,
                        help="worker processes (default 1; with --ray: the CPUs Ray starts with here)")
    parser.add_argument("--ray", nargs="?", const="", default=None, metavar="ADDRESS",
                        help="run the cases on Ray: started on this machine, or the cluster at ADDRESS "
                             "(needs pip install 'wbosc[ray]')")
    parser.add_argument("--out", help="output folder (default runs/<sweep>-sweep-<timestamp>)")
    parser.add_argument("--duration", type=positive_float, default=None,
                        help="simulated seconds a case may run at most (default: the sweep's, else 60)")
    parser.add_argument("--keep", choices=("failed", "all", "none"), default="failed",
                        help="which cases keep their run folder (metrics, log, plots; default failed)")
    parser.add_argument("--json", action="store_true", help="print cases, passed, wall_s, cases_per_s, workers as JSON")
    parser.add_argument("-q", "--quiet", action="store_true", help="no progress bar")


def run_sweep(args: argparse.Namespace) -> int:
    from wbosc.behaviors.tools.sweep.command import main as sweep_main

    return sweep_main(args)


# -- REGISTRATION POINT: one Command per subcommand ----------------------------------------------
COMMANDS: list[Command] = [
    Command("validate", "check skill files; print file:line:col problems", _validate_arguments, _validate),
    Command("schema", "print the JSON Schema of skill files (for editors)", _schema_arguments, _schema),
    Command("describe", "a robot's frames, joints, contacts and gaze at home; checks its description",
            _describe_arguments, _describe),
    Command("run", "run a skill headless on the simulated robot (metrics, log, plots)",
            add_run_arguments, run_headless_skill),
    Command("bench", "benchmark the standard scenario: accuracy, tick time, real-time factor",
            add_bench_arguments, run_bench),
    Command("experiments", "reproduce the seed's Fig. 4, 8, 10, 12, 13, 14 on MuJoCo; report beside the seed's results",
            _experiments_arguments, _experiments),
    Command("soak", "a long headless run reporting memory, tick p99 and task-error drift over time",
            add_soak_arguments, run_soak),
    Command("sweep", "run a skill over many cases (seeds, pushes, friction, masses, motion, noise) on a process "
                     "pool or Ray: a table, a summary, margin maps", add_sweep_arguments, run_sweep),
]


def build_parser(commands: Sequence[Command] = COMMANDS) -> argparse.ArgumentParser:
    """The ``wbosc`` parser with one subcommand per entry of ``commands``."""
    parser = argparse.ArgumentParser(
        prog="wbosc", description="Whole-body operational space control: skills, simulation, tools."
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True
    for command in commands:
        sub_parser = sub.add_parser(command.name, help=command.help, description=command.help)
        command.add_arguments(sub_parser)
        sub_parser.set_defaults(run_command=command.run)
    return parser


def run_command(args: argparse.Namespace) -> int:
    """Run the subcommand ``args`` were parsed for (by :func:`build_parser`); its exit code. The
    last line of defence: no traceback reaches the user (one clear line instead; WBOSC_DEBUG=1
    shows it), Ctrl-C is 130, a closed pipe (``wbosc schema | head``) is not an error."""
    try:
        return int(args.run_command(args) or 0)
    except KeyboardInterrupt:
        return 130
    except BrokenPipeError:
        try:
            sys.stdout = open("/dev/null", "w")  # silence the flush at exit
        except OSError:
            pass
        return 0
    except Exception as exc:
        if os.environ.get("WBOSC_DEBUG"):
            raise
        print(f"wbosc {args.command}: internal error: {type(exc).__name__}: {exc} "
              "(set WBOSC_DEBUG=1 for the traceback; please report it)", file=sys.stderr)
        return 3


def main(argv: Sequence[str] | None = None) -> int:
    """The headless commands alone (the console script, :func:`wbosc.gui.cli.main`, has them all)."""
    return run_command(build_parser().parse_args(argv))


if __name__ == "__main__":
    sys.exit(main())
