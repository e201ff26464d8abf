"""`wbosc bench --scenario four-contacts`: the seed's Fig. 12 experiment, measured in MuJoCo.

Runs ``yaml_skills/lean_on_table.yaml`` (two feet and two hands on a table, a left-hand/right-foot
tension sinusoid, every other internal force regulated, the CoM held) and measures its ``track``
phase for ``duration`` seconds, after the tension sinusoid and the table motion have faded in, twice:
with the table top moving (±2 cm at 0.6 Hz, the skill's scripted motion) and with it static.

Per run, over the measured window (every tick):

* ``fell``: the robot fell at any time of the run;
* ``contacts_lost_ticks``: ticks on which a contact's sensed normal force was not positive;
* ``tension_err_rms_n`` / ``tension_err_max_n``: the left-hand/right-foot tension sensed by MuJoCo
  (not the model's estimate) against the skill's request;
* ``tension_amplitude_n``: half the peak-to-peak of the sensed tension's offset from its automatic
  value (the sinusoid the robot really produced);
* ``com_err_max_mm``: the CoM (from the simulated state) against its goal;
* ``saturated_ticks``: ticks on which some torque saturated.

:func:`four_contacts_benchmark` returns ``{"moving": {...}, "static": {...}}``; the experiments
report calls it for fig12.
"""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path

import numpy as np

from wbosc.behaviors.loader import load_skill
from wbosc.behaviors.runner import BehaviorRunner
from wbosc.behaviors.skill import After, Skill, TransitionSpec

SKILL = Path(__file__).resolve().parents[1] / "yaml_skills" / "lean_on_table.yaml"
MEASURED_STATE = "track"
PAIR = "left_hand_flat-right_foot"
#: Seconds after entering the measured state before measuring: both fade-ins are over.
SETTLE_S = 1.5


def _measured_skill(skill: Skill, seconds: float, moving: bool) -> Skill:
    """The skill with its measured state lasting ``seconds`` (after the settling time), and without
    the table's motion when ``moving`` is False."""
    state = skill.states[MEASURED_STATE]
    transitions = tuple(
        dataclasses.replace(t, when=After(SETTLE_S + seconds, t.when.span)) if isinstance(t.when, After) else t
        for t in state.transitions
    )
    if not any(isinstance(t.when, After) for t in state.transitions):
        raise ValueError(f"{skill.path}: state '{MEASURED_STATE}' has no `after` transition to stretch")
    state = dataclasses.replace(state, transitions=transitions, start_motion=state.start_motion if moving else ())
    return dataclasses.replace(skill, states={**skill.states, MEASURED_STATE: state})


def measure(skill: Skill, seconds: float, moving: bool) -> dict[str, float | int | bool]:
    """Run ``skill`` through its measured state and return the metrics of the module docstring."""
    runner = BehaviorRunner(_measured_skill(skill, seconds, moving))
    label = None
    errors, offsets, com_errors = [], [], []
    lost = saturated = 0
    fell = False
    while not runner.completed and runner.failed is None:
        command = runner.tick()
        if runner.fallen:
            fell = True
            break
        if runner.current_state != MEASURED_STATE or runner.time_in_state < SETTLE_S:
            continue
        label = label or next(l for l in command.internal_labels if set(l.split(":")[1].split("-")) == set(PAIR.split("-")))
        row = command.internal_labels.index(label)
        sensed = command.internal_sensed[row]
        errors.append(sensed - command.plan.requested[row])
        offsets.append(sensed - command.plan.automatic[row])
        com_errors.append(runner.primitive.task("com").error_norm)
        lost += any(c.normal_force <= 0.0 for c in command.sensed_contacts)
        saturated += bool(command.saturated.any())
    if not errors:
        raise RuntimeError(f"{skill.name}: the run never reached its measured state '{MEASURED_STATE}' "
                           f"(final state {runner.current_state}, failure {runner.failed}, fell {fell})")
    errors_arr = np.asarray(errors)
    return {
        "fell": fell,
        "contacts_lost_ticks": int(lost),
        "tension_err_rms_n": float(math.sqrt(np.mean(errors_arr**2))),
        "tension_err_max_n": float(np.max(np.abs(errors_arr))),
        "tension_amplitude_n": float(0.5 * (np.max(offsets) - np.min(offsets))),
        "com_err_max_mm": float(1e3 * np.max(com_errors)),
        "saturated_ticks": int(saturated),
    }


def four_contacts_benchmark(duration: float = 10.0, skill_path: Path = SKILL) -> dict[str, dict]:
    """The Fig. 12 metrics with the table moving and static, ``duration`` measured seconds each."""
    skill = load_skill(skill_path)
    return {"moving": measure(skill, duration, moving=True), "static": measure(skill, duration, moving=False)}


def main(duration: float = 10.0, as_json: bool = False) -> int:
    result = four_contacts_benchmark(duration)
    if as_json:
        print(json.dumps(result))
    else:
        for table, metrics in result.items():
            print(f"table {table}:")
            for key, value in metrics.items():
                print(f"  {key:>22}: {value:.4f}" if isinstance(value, float) else f"  {key:>22}: {value}")
    return 1 if any(m["fell"] or m["contacts_lost_ticks"] for m in result.values()) else 0
