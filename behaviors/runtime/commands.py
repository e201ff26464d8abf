"""Operator commands: the one table the wire protocol, the live service, the runner and the GUI share.

Each :class:`OperatorCommand` is a command's whole definition: its name (the ``op`` of a wire
COMMAND), a one-line summary, its arguments (an :class:`Argument` each: name, kind, bounds,
whether it may be left out), what it does to a runner (``apply``, which calls the runner's method
and returns the acknowledgement text) and, for the GUI, the label of its button and whether its
acknowledgement is worth a notification.

* :mod:`wbosc.behaviors.live.protocol` validates a COMMAND against :data:`COMMANDS`
  (:func:`parse_arguments`); its op names and field limits are these;
* :mod:`wbosc.behaviors.live.service` applies a validated command with ``apply`` (a command whose
  ``apply`` is None is served by the service itself: ``save_gains`` writes the skill file off the
  servo thread and answers when done, ``step`` runs one tick of a paused loop, ``record`` starts or
  finishes a recording);
* a fork of a recording (:mod:`wbosc.behaviors.recording.fork`) re-applies the logged commands
  that change the runner (:func:`changes_runner`) at the ticks they were applied;
* the GUI (:mod:`wbosc.gui`) sends ops by these names, with these labels and bounds.

Teleop steps travel as their own message (TELEOP, not a COMMAND) but are defined the same way:
:data:`TELEOP`.

Adding a command: the runner method (when it does something new) and one entry below; a GUI
widget if it needs more than a button. This module imports nothing heavy: clients (the GUI, the
terminal teleop) use it without the engine.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from wbosc.behaviors.runtime.runner import BehaviorRunner

#: Largest accepted gain (kp in 1/s^2, kd in 1/s).
MAX_GAIN = 1.0e5
#: Every gain name a task may have (a task's policy has some of them).
GAIN_NAMES = ("kp", "kd", "ki", "kv")
#: Largest accepted internal tension reference (N).
MAX_TENSION = 500.0
#: Largest accepted internal-force feedback gain, by name: ``kp`` (N per N of error; above ~1 the
#: loop amplifies the sensing noise), ``ki`` (1/s) and ``limit`` (clamp of the integral, N or N m).
MAX_INTERNAL_FORCE_GAINS = {"kp": 10.0, "ki": 1000.0, "limit": 1000.0}
#: Largest accepted goal component (m or rad) and goal length.
MAX_GOAL_ABS = 100.0
MAX_GOAL_SIZE = 64
#: Largest accepted teleop step per message.
MAX_TELEOP_STEP = 0.25  # m
MAX_TELEOP_YAW = 0.8  # rad
MAX_NAME_LENGTH = 200
#: Characters of a bad value echoed in a rejection.
PREVIEW_CHARS = 60


class ArgumentError(ValueError):
    """A command's argument is missing, malformed or out of range (the message names it)."""


def preview(value: object, limit: int = PREVIEW_CHARS) -> str:
    """A short ``repr`` of a client's value for a rejection: at most ``limit`` characters, so a
    megabyte of bad input is never echoed back (nor formatted in full)."""
    if isinstance(value, (str, bytes, list)) and len(value) > limit:
        value = value[:limit]
    elif isinstance(value, dict) and len(value) > 4:
        value = dict(list(value.items())[:4])
    try:
        text = repr(value)
    except (ValueError, RecursionError):  # an int over 4300 digits; a deeply nested list
        text = f"<{type(value).__name__}>"
    return text if len(text) <= limit else text[: limit - 3] + "..."


# -- argument kinds -----------------------------------------------------------------------------
def number(value: Any, field: str, low: float, high: float) -> float:
    """A JSON number (not a bool) in ``[low, high]``, as a float."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ArgumentError(f"'{field}' must be a number, got {preview(value)}")
    try:
        result = float(value)
    except OverflowError:  # an integer beyond the float range (309+ digits)
        raise ArgumentError(f"'{field}' is out of range [{low:g}, {high:g}]") from None
    if not math.isfinite(result):
        raise ArgumentError(f"'{field}' must be finite, got {result!r}")
    if not low <= result <= high:
        raise ArgumentError(f"'{field}' = {result:g} is out of range [{low:g}, {high:g}]")
    return result


def name(value: Any, field: str) -> str:
    """A non-empty string of at most :data:`MAX_NAME_LENGTH` characters."""
    if not isinstance(value, str) or not value or len(value) > MAX_NAME_LENGTH:
        raise ArgumentError(f"'{field}' must be a non-empty string of at most {MAX_NAME_LENGTH} characters, "
                            f"got {preview(value)}")
    return value


def vector(value: Any, field: str, size: int | None, bound: float) -> list[float]:
    """A list of 1..:data:`MAX_GOAL_SIZE` numbers (exactly ``size`` if given), each ``|x| <= bound``."""
    if not isinstance(value, list) or not value or len(value) > MAX_GOAL_SIZE:
        raise ArgumentError(f"'{field}' must be a list of 1..{MAX_GOAL_SIZE} numbers, got {preview(value)}")
    if size is not None and len(value) != size:
        raise ArgumentError(f"'{field}' must have {size} numbers, got {len(value)}")
    return [number(v, field, -bound, bound) for v in value]


def gain(value: Any, field: str) -> float | list[float]:
    """A gain: a number, or one per task coordinate (1..:data:`MAX_GOAL_SIZE`), in ``[0, MAX_GAIN]``."""
    if isinstance(value, list):
        if not 1 <= len(value) <= MAX_GOAL_SIZE:
            raise ArgumentError(f"'{field}' must have 1..{MAX_GOAL_SIZE} entries")
        return [number(v, field, 0.0, MAX_GAIN) for v in value]
    return number(value, field, 0.0, MAX_GAIN)


def flag(value: Any, field: str) -> bool:
    """JSON ``true`` or ``false``."""
    if not isinstance(value, bool):
        raise ArgumentError(f"'{field}' must be true or false, got {preview(value)}")
    return value


@dataclass(frozen=True)
class Argument:
    """One field of a command: its ``kind`` (``name``, ``number``, ``vector``, ``gain``, ``flag``),
    bounds (``number``: ``[low, high]``; ``vector``: ``|x| <= high`` and ``size`` entries if given)
    and whether it may be left out (``required`` False: absent or null means not given; a
    ``default``: absent means that value)."""

    name: str
    kind: str
    low: float = 0.0
    high: float = 0.0
    size: int | None = None
    required: bool = True
    default: Any = None

    def parse(self, value: Any) -> Any:
        """The validated plain value (raises :class:`ArgumentError` naming the field)."""
        if self.kind == "name":
            return name(value, self.name)
        if self.kind == "number":
            return number(value, self.name, self.low, self.high)
        if self.kind == "vector":
            return vector(value, self.name, self.size, self.high)
        if self.kind == "gain":
            return gain(value, self.name)
        if self.kind == "flag":
            return flag(value, self.name)
        raise TypeError(f"unknown argument kind {self.kind!r}")


#: What a command does to a runner; returns the acknowledgement text.
Apply = Callable[["BehaviorRunner", dict[str, Any]], str]


@dataclass(frozen=True)
class OperatorCommand:
    """One command (see the module docstring). ``one_of``: at least one of the optional arguments
    must be given. ``apply`` None: the live service serves it (``save_gains``, ``step``,
    ``record``: they touch the engine's loop or files, not the runner). ``label``: the
    text of its GUI button, for a command the GUI sends as a button; ``announce``: the GUI notifies
    its acknowledgement (others show in the panels); ``enters_state``: it enters a state (builds
    its tasks, a few ms): the live engine's inbox hands out at most one such command per servo tick."""

    name: str
    summary: str
    arguments: tuple[Argument, ...] = ()
    apply: Apply | None = None
    one_of: bool = False
    label: str | None = None
    announce: bool = False
    enters_state: bool = False


def parse_arguments(command: OperatorCommand, message: Mapping[str, Any]) -> dict[str, Any]:
    """The validated arguments of ``command`` read from ``message`` (its other keys are ignored);
    raises :class:`ArgumentError` naming the first bad field."""
    args: dict[str, Any] = {}
    for argument in command.arguments:
        if argument.required:
            args[argument.name] = argument.parse(message.get(argument.name))
        elif argument.default is not None:
            args[argument.name] = argument.parse(message.get(argument.name, argument.default))
        elif message.get(argument.name) is not None:
            args[argument.name] = argument.parse(message[argument.name])
    if command.one_of and not any(a.name in args for a in command.arguments if not a.required):
        options = ", ".join(repr(a.name) for a in command.arguments if not a.required)
        raise ArgumentError(f"{command.name} needs one of {options}")
    return args


def _short(values: Any) -> str:
    """A gain for an acknowledgement: one number when all coordinates share it (to within
    ``numpy.allclose``'s default tolerance), else the list."""
    values = [float(v) for v in values]
    first = values[0]
    if all(abs(v - first) <= 1e-8 + 1e-5 * abs(first) for v in values):
        return f"{first:g}"
    return "[" + ", ".join(f"{v:g}" for v in values) + "]"


def _set_gains(runner: BehaviorRunner, args: dict[str, Any]) -> str:
    runner.set_gains(args["task"], **{key: args[key] for key in GAIN_NAMES if key in args})
    gains = runner.task(args["task"]).policy.gains()
    return f"gains of '{args['task']}': " + ", ".join(f"{key} {_short(value)}" for key, value in gains.items())


def _set_goal(runner: BehaviorRunner, args: dict[str, Any]) -> str:
    runner.set_task_goal(args["task"], args["value"])
    return f"goal of '{args['task']}' set"


def _set_tension(runner: BehaviorRunner, args: dict[str, Any]) -> str:
    runner.set_tension(args["pair"], args["value"])
    return f"tension of '{args['pair']}' set to {args['value']:g} N"


def _set_internal_force_gains(runner: BehaviorRunner, args: dict[str, Any]) -> str:
    gains = runner.set_internal_force_gains(**args)
    return f"internal-force gains: kp {gains.kp:g}, ki {gains.ki:g}, limit {gains.limit:g}"


def _force_transition(runner: BehaviorRunner, args: dict[str, Any]) -> str:
    runner.force_transition(args["to"])
    return f"forced transition to '{args['to']}'"


def _step_by_step(runner: BehaviorRunner, args: dict[str, Any]) -> str:
    runner.set_step_by_step(args["on"])
    return f"step-by-step {'on' if args['on'] else 'off'}"


def _event(runner: BehaviorRunner, args: dict[str, Any]) -> str:
    runner.post_event(args["name"])
    return f"event '{args['name']}' posted"


def _confirm(runner: BehaviorRunner, args: dict[str, Any]) -> str:
    runner.confirm()
    return "transition confirmed"


def _done(method: str) -> Apply:
    """A command that calls the runner's argument-free ``method``; acknowledged '<method> done'."""
    def apply(runner: BehaviorRunner, args: dict[str, Any]) -> str:
        getattr(runner, method)()
        return f"{method} done"
    return apply


def _ping(runner: BehaviorRunner, args: dict[str, Any]) -> str:
    return "pong"


def _teleop(runner: BehaviorRunner, args: dict[str, Any]) -> str:
    runner.teleop_move(args["target"], args["delta"], args["yaw"])
    return f"moved '{args['target']}'"


def _task_gain(key: str) -> Argument:
    return Argument(key, "gain", required=False)


#: Every COMMAND op, in the order the protocol lists them.
COMMANDS: dict[str, OperatorCommand] = {command.name: command for command in (
    OperatorCommand("set_gains", "change some of a task's gains (those its policy has), remembered for the state",
                    (Argument("task", "name"), *map(_task_gain, GAIN_NAMES)), _set_gains, one_of=True),
    OperatorCommand("set_goal", "fix a task's goal (its goal vector)",
                    (Argument("task", "name"), Argument("value", "vector", high=MAX_GOAL_ABS)), _set_goal),
    OperatorCommand("set_tension", "set the internal tension of a contact pair 'a-b' of the state (N)",
                    (Argument("pair", "name"), Argument("value", "number", -MAX_TENSION, MAX_TENSION)), _set_tension),
    OperatorCommand("set_internal_force_gains", "change the internal-force feedback gains, remembered for the state",
                    tuple(Argument(key, "number", 0.0, high, required=False)
                          for key, high in MAX_INTERNAL_FORCE_GAINS.items()),
                    _set_internal_force_gains, one_of=True),
    OperatorCommand("force_transition", "enter a state now", (Argument("to", "name"),), _force_transition,
                    label="Force transition", enters_state=True),
    OperatorCommand("step_by_step", "wait for confirmation of 'confirm' transitions, or not",
                    (Argument("on", "flag"),), _step_by_step),
    OperatorCommand("event", "post an event for 'event' conditions (until the state changes)",
                    (Argument("name", "name"),), _event),
    OperatorCommand("confirm", "take the transition waiting for confirmation", apply=_confirm,
                    label="Confirm pending", enters_state=True),
    OperatorCommand("pause", "freeze the simulation", apply=_done("pause"), label="Pause"),
    OperatorCommand("resume", "go on after a pause", apply=_done("resume"), label="Resume"),
    OperatorCommand("reset", "start the skill again, robot at home, out of safe mode", apply=_done("reset"),
                    label="Reset", announce=True, enters_state=True),
    OperatorCommand("step", "run one tick of a paused run", label="Step"),
    OperatorCommand("record", "start (on) or finish (off) a recording of the live run", (Argument("on", "flag"),),
                    announce=True),
    OperatorCommand("save_gains", "write the tuned gains into the skill file", label="Save gains", announce=True),
    OperatorCommand("ping", "answer 'pong' (latency measurement)", apply=_ping),
)}

def changes_runner(op: str) -> bool:
    """Whether ``op`` is a command applied to the runner (``apply`` set): what a replay of an
    operator's inputs re-applies."""
    command = COMMANDS.get(op)
    return command is not None and command.apply is not None


#: A teleop step (the TELEOP message): a world-frame step of a teleoperable target and a yaw step.
TELEOP = OperatorCommand(
    "teleop", "move a teleoperable scene object by a step (m) and a yaw step (rad)",
    (Argument("target", "name"), Argument("delta", "vector", high=MAX_TELEOP_STEP, size=3),
     Argument("yaw", "number", -MAX_TELEOP_YAW, MAX_TELEOP_YAW, required=False, default=0.0)),
    _teleop)
