"""One case of a sweep: the skill run headless with the case's variations, its expectations checked.

A case is ``{parameter: value}`` (:data:`~wbosc.behaviors.format.sweeps.SWEEP_PARAMETERS`); here it
becomes what the run differs in:

* ``seed``: the perturbed start of ``wbosc run --seed``;
* ``support.*``: the scene object's sinusoidal motion (amplitude along its direction, frequency),
  i.e. a changed skill;
* ``mass_error``, ``payload.*``, ``friction``: the simulated plant differs from the controller's
  model (:mod:`wbosc.controller.simulated_variations`);
* ``push.*``, ``noise.*``: disturbances between the controller and the plant
  (:class:`~wbosc.controller.disturbances.DisturbedPlant`).

:func:`run_case` is what every executor runs (the local pool, Ray, a pytest item): same skill, same
case, same result.
"""

from __future__ import annotations

import dataclasses
import json
import shutil
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from wbosc.behaviors.format.expectations import Expectation
from wbosc.behaviors.format.goal_kinds.sinusoid import SinusoidGoal
from wbosc.behaviors.format.skill import Skill
from wbosc.behaviors.format.sweeps import DIRECTION_NAMES
from wbosc.behaviors.headless.run import DEFAULT_DURATION, HeadlessOptions, HeadlessRun, run_skill
from wbosc.controller.disturbances import DIRECTIONS, DisturbedPlant, Push, SensorNoise
from wbosc.controller.plant import Plant, simulated_plant
from wbosc.controller.problems import Span
from wbosc.controller.robot_description import load_robot
from wbosc.controller.simulated_variations import SimulatedVariation, vary_simulated_plant

#: Defaults of a push's unset parameters (s).
PUSH_START, PUSH_DURATION = 1.0, 0.1
#: Fade-in (s) of a support motion a case gives to an object that had none.
SUPPORT_FADE_IN = 1.0
assert set(DIRECTION_NAMES) == set(DIRECTIONS), "direction names out of date"
CASE_FILE = "case.json"


def case_skill(skill: Skill, case: Mapping[str, object]) -> Skill:
    """``skill`` with the case's support motion (``support.*``) in its scene."""
    changes = {k: v for k, v in case.items() if k.startswith("support.") and k != "support.object"}
    if not changes:
        return skill
    name = case.get("support.object") or next(entry.name for entry in skill.scene if entry.motion is not None)
    scene = []
    for entry in skill.scene:
        if entry.name == name:
            entry = dataclasses.replace(entry, motion=_support_motion(entry.motion, changes, entry.span))
        scene.append(entry)
    return dataclasses.replace(skill, scene=tuple(scene))


def _support_motion(motion: object, changes: Mapping[str, Any], span: Span) -> SinusoidGoal:
    """The object's sinusoid with the case's amplitude (m, along its direction, or [x, y, z]) and
    frequency (Hz); an object without a sinusoid gets one, vertical by default."""
    base = motion if isinstance(motion, SinusoidGoal) else SinusoidGoal(None, (0.0, 0.0, 0.0), 0.0, 0.0,
                                                                         SUPPORT_FADE_IN, span)
    amplitude = changes.get("support.amplitude")
    vector = np.asarray(base.amplitude, dtype=float) * np.ones(3)
    if isinstance(amplitude, (list, tuple)):
        vector = np.asarray(amplitude, dtype=float)
    elif amplitude is not None:
        norm = np.linalg.norm(vector)
        vector = float(amplitude) * (vector / norm if norm > 0 else np.array([0.0, 0.0, 1.0]))
    frequency = changes.get("support.frequency", base.frequency)
    return dataclasses.replace(base, amplitude=tuple(vector.tolist()), frequency=float(frequency))


def case_plant(skill: Skill, case: Mapping[str, Any]) -> Plant:
    """The simulated plant of ``skill`` varied and disturbed as ``case`` says."""
    robot = load_robot(skill.robot)
    plant = simulated_plant(robot, skill.scene_objects(), physics=skill.physics)
    vary_simulated_plant(plant, SimulatedVariation(
        mass_error=float(case.get("mass_error", 0.0)),
        payload_body=str(case.get("payload.body", robot.root_body)),
        payload_mass=float(case.get("payload.mass", 0.0)),
        friction=float(case["friction"]) if "friction" in case else None,
    ))
    pushes = []
    if float(case.get("push.magnitude", 0.0)):
        direction = case.get("push.direction", "forward")
        pushes.append(Push(
            body=str(case.get("push.body", robot.root_body)),
            magnitude=float(case["push.magnitude"]),
            direction=DIRECTIONS[direction] if isinstance(direction, str) else tuple(direction),
            start=float(case.get("push.start", PUSH_START)),
            duration=float(case.get("push.duration", PUSH_DURATION)),
        ))
    noise = SensorNoise(**{key.removeprefix("noise."): float(value)
                           for key, value in case.items() if key.startswith("noise.")})
    if pushes or noise.on_state or noise.on_wrenches:
        return DisturbedPlant(plant, pushes, noise, seed=int(case.get("seed", 0) or 0))
    return plant


@dataclass
class CaseResult:
    """What one case gives back to the sweep (plain data: it crosses process boundaries)."""

    index: int
    case: dict[str, object]
    metrics: dict
    passed: bool
    exit_code: int
    out: str
    error: str | None = None  # the case could not run (its message)


def run_case(skill: Skill, index: int, case: Mapping[str, Any], out: Path, *,
             duration: float | None = None, expectations: tuple[Expectation, ...] | None = None,
             keep: str = "failed") -> CaseResult:
    """Run ``case`` of ``skill`` into ``out`` and check its expectations (``expectations``, default
    the skill's). The case passes when it meets them (without any: when the skill completes; a run
    cut short by ``duration`` may pass: "stayed up for 5 s" is an expectation). ``keep``: which run
    folders stay (``"failed"``: with plots, ``"all"``, ``"none"``);
    ``case.json`` in the folder records the case. A case that cannot run (a bad parameter for this
    robot, an internal error) is a failed case with its ``error``."""
    out.mkdir(parents=True, exist_ok=True)
    (out / CASE_FILE).write_text(json.dumps({"index": index, "case": dict(case)}, indent=2) + "\n")
    options = HeadlessOptions(skill=Path(skill.path), duration=duration or DEFAULT_DURATION, out=out,
                              seed=int(case["seed"]) if case.get("seed") is not None else None,
                              plots=False, quiet=True)
    try:
        run = run_skill(case_skill(skill, case), options, plant=case_plant(skill, case), expectations=expectations)
    except (ValueError, KeyError, TypeError) as exc:  # a case this robot or plant cannot take
        return CaseResult(index, dict(case), {}, False, 1, str(out), f"{type(exc).__name__}: {exc}")
    expected = skill.expectations if expectations is None else expectations
    internal_error = (run.metrics["failure"] or "").startswith("internal error")
    passed = not internal_error and (run.expectations_met if expected else run.exit_code == 0)
    _keep_outputs(run, out, not passed, keep)
    return CaseResult(index, dict(case), run.metrics, passed, run.exit_code, str(out))


def _keep_outputs(run: HeadlessRun, out: Path, failed: bool, keep: str) -> None:
    if keep == "all" or (keep == "failed" and failed):
        # imported here: matplotlib takes 0.5 s to import, which only cases that keep outputs pay
        from wbosc.behaviors.headless.plots import write_plots  # noqa: PLC0415
        write_plots(run.recorder, out)
    else:
        shutil.rmtree(out, ignore_errors=True)
