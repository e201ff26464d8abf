"""The operator commands that change a running skill, applied to a runner by name.

One table for whoever replays an operator's inputs: the live engine applies each validated wire
command here (:mod:`wbosc.behaviors.live.service`), a fork re-applies the ones a recording logged
at the ticks they were applied before (:mod:`wbosc.behaviors.recording.fork`). Arguments are the
protocol's validated fields; a refusal raises ``ValueError`` and changes nothing.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from wbosc.behaviors.runtime.runner import BehaviorRunner

GAIN_NAMES = ("kp", "kd", "ki", "kv")
#: The ops :func:`apply_command` knows (the engine's own ones, saving files or recording, are not here).
RUNNER_OPS = ("set_gains", "set_goal", "set_tension", "set_internal_force_gains", "force_transition", "confirm",
              "step_by_step", "event", "pause", "resume", "reset")


def _short(values: np.ndarray) -> str:
    return f"{values[0]:g}" if np.allclose(values, values[0]) else "[" + ", ".join(f"{v:g}" for v in values) + "]"


def apply_command(runner: BehaviorRunner, op: str, args: dict[str, Any]) -> str:
    """Apply one of :data:`RUNNER_OPS`; returns the acknowledgement's text."""
    if op == "set_gains":
        runner.set_gains(args["task"], **{key: args[key] for key in GAIN_NAMES if key in args})
        gains = runner.task(args["task"]).policy.gains()
        return f"gains of '{args['task']}': " + ", ".join(f"{name} {_short(value)}" for name, value in gains.items())
    if op == "set_goal":
        runner.set_task_goal(args["task"], args["value"])
        return f"goal of '{args['task']}' set"
    if op == "set_tension":
        runner.set_tension(args["pair"], args["value"])
        return f"tension of '{args['pair']}' set to {args['value']:g} N"
    if op == "set_internal_force_gains":
        gains = runner.set_internal_force_gains(**args)
        return f"internal-force gains: kp {gains.kp:g}, ki {gains.ki:g}, limit {gains.limit:g}"
    if op == "force_transition":
        runner.force_transition(args["to"])
        return f"forced transition to '{args['to']}'"
    if op == "confirm":
        runner.confirm()
        return "transition confirmed"
    if op == "step_by_step":
        runner.set_step_by_step(args["on"])
        return f"step-by-step {'on' if args['on'] else 'off'}"
    if op == "event":
        runner.post_event(args["name"])
        return f"event '{args['name']}' posted"
    if op in ("pause", "resume", "reset"):
        getattr(runner, op)()
        return f"{op} done"
    raise ValueError(f"'{op}' is not an operator command of the runner")
