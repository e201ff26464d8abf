"""`wbosc bench --scenario four-contacts`: the seed's Fig. 12 experiment, measured in MuJoCo.

Runs ``yaml_skills/lean_on_table.yaml`` (two feet and two hands on a table, a left-hand/right-foot
tension sinusoid, every other internal force regulated, the CoM held) and measures its ``track``
phase for ``duration`` seconds, after the tension sinusoid and the table motion have faded in, twice:
with the table top moving (±2 cm at 0.6 Hz, the skill's scripted motion) and with it static.

Per run, over the measured window (every tick):

* ``fell``: the robot fell at any time of the run;
* ``contacts_lost_ticks``: ticks on which a contact's sensed normal force was not positive;
* ``tension_err_rms_n`` / ``tension_err_max_n``: the left-hand/right-foot tension sensed by MuJoCo
  (``W_int`` on the wrenches the plant reports, not the model's estimate) against the skill's request;
* ``tension_amplitude_n``: half the peak-to-peak of the sensed tension's offset from its automatic
  value (the sinusoid the robot really produced);
* ``com_err_max_mm``: the CoM (from the simulated state) against its goal;
* ``saturated_ticks``: ticks on which some torque saturated;
* ``measured_s``: the length of the window.

:func:`four_contacts_benchmark` returns ``{"moving": {...}, "static": {...}}``;
:class:`FourContactProbe` measures one run tick by tick (the fig12 experiment feeds it to a
headless run, which also writes the usual outputs).
"""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path

import numpy as np

from wbosc.behaviors.format.loader import load_skill
from wbosc.behaviors.format.skill import After, Skill
from wbosc.behaviors.runtime.runner import BehaviorRunner
from wbosc.behaviors.tools.plant_probe import Series

SKILL = Path(__file__).resolve().parents[2] / "yaml_skills" / "lean_on_table.yaml"
MEASURED_STATE = "track"
PAIR = "left_hand_flat-right_foot"
TABLE = "table_top"
#: Seconds after entering the measured state before measuring: both fade-ins are over.
SETTLE_S = 1.5


def measured_skill(skill: Skill, seconds: float, moving: bool) -> Skill:
    """The skill with its measured state lasting ``seconds`` (after the settling time), and with the
    table's scripted motion taken out when ``moving`` is False (the table stays where it is)."""
    state = skill.states[MEASURED_STATE]
    if not any(isinstance(t.when, After) for t in state.transitions):
        raise ValueError(f"{skill.path}: state '{MEASURED_STATE}' has no `after` transition to stretch")
    transitions = tuple(
        dataclasses.replace(t, when=After(SETTLE_S + seconds, t.when.span)) if isinstance(t.when, After) else t
        for t in state.transitions
    )
    state = dataclasses.replace(state, transitions=transitions)
    scene = skill.scene if moving else tuple(
        dataclasses.replace(entry, motion=None) if entry.name == TABLE else entry for entry in skill.scene)
    return dataclasses.replace(skill, scene=scene, states={**skill.states, MEASURED_STATE: state})


class FourContactProbe:
    """The module's metrics of one run, from the runner after every tick (a headless-run probe).
    ``series`` keeps, per measured tick, the time, the tension's request and sensed value, the
    table top's height (as simulated) and the CoM error."""

    def __init__(self) -> None:
        self.series = Series()
        self.fell = False
        self.lost = self.saturated = 0
        self._row: int | None = None

    def __call__(self, runner: BehaviorRunner) -> None:
        self.fell = self.fell or runner.fallen
        command = runner.last_command
        if (command is None or command.plan is None or runner.current_state != MEASURED_STATE
                or runner.time_in_state < SETTLE_S):
            return
        if self._row is None:
            pair = set(PAIR.split("-"))
            self._row = next(i for i, label in enumerate(command.internal_labels)
                             if label.startswith("tension:") and set(label.split(":")[1].split("-")) == pair)
        row = self._row
        sensed = float(command.internal_sensed[row])
        self.series.add(t=runner.time, requested=float(command.plan.requested[row]), sensed=sensed,
                        automatic=float(command.plan.automatic[row]),
                        table_z=float(runner.plant.object_pose(TABLE)[0][2]),
                        com_err=float(runner.primitive.task("com").error_norm))
        self.lost += any(c.normal_force <= 0.0 for c in command.sensed_contacts)
        self.saturated += bool(command.saturated.any())

    def metrics(self) -> dict[str, float | int | bool]:
        s = self.series
        if not len(s):
            raise RuntimeError(f"the run never reached its measured state '{MEASURED_STATE}' (fell: {self.fell})")
        errors = s["sensed"] - s["requested"]
        offsets = s["sensed"] - s["automatic"]
        return {
            "fell": self.fell,
            "contacts_lost_ticks": int(self.lost),
            "tension_err_rms_n": float(math.sqrt(np.mean(errors**2))),
            "tension_err_max_n": float(np.max(np.abs(errors))),
            "tension_amplitude_n": float(0.5 * (np.max(offsets) - np.min(offsets))),
            "com_err_max_mm": float(1e3 * np.max(s["com_err"])),
            "saturated_ticks": int(self.saturated),
            "measured_s": float(s["t"][-1] - s["t"][0]),
        }


def measure(skill: Skill, seconds: float, moving: bool) -> dict[str, float | int | bool]:
    """Run ``skill`` through its measured state and return the metrics of the module docstring."""
    runner = BehaviorRunner(measured_skill(skill, seconds, moving))
    probe = FourContactProbe()
    while not runner.completed and runner.failed is None and not runner.fallen:
        runner.tick()
        probe(runner)
    return probe.metrics()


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
