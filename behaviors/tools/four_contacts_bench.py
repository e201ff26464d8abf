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
* ``measured_s``: the length of the window;
* ``contacts``: per contact, ``normal_force_min_n`` (sensed), ``lost_ticks`` (no normal force) and
  ``sliding_ticks`` (the sensed force on the friction cone's boundary, within 1 %: the contact
  slides): which contact gives out first when the support moves faster;
* ``worst_error``: the tick of the largest tension error: its ``t``, the table's height offset
  from its mean (``table_offset_m``) and vertical acceleration (``table_acceleration_m_s2``, from
  the simulated heights) there, and the contacts lost or sliding then;
* ``table`` (moving run only): the stroke's ``amplitude_m``, ``frequency_hz`` and
  ``peak_acceleration_m_s2`` (``a (2 pi f)²``), the skill's or ``--amplitude`` / ``--frequency``'s.

:func:`four_contacts_benchmark` returns ``{"moving": {...}, "static": {...}}``;
:class:`FourContactProbe` measures one run tick by tick (the fig12 experiment feeds it to a
headless run, which also writes the usual outputs).
"""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from wbosc.behaviors.format.conditions.after import After
from wbosc.behaviors.format.goal_kind import GoalKind
from wbosc.behaviors.format.goal_kinds.sinusoid import SinusoidGoal
from wbosc.behaviors.format.loader import load_skill
from wbosc.behaviors.format.skill import Skill
from wbosc.behaviors.runtime.runner import BehaviorRunner
from wbosc.behaviors.tools.plant_probe import Series

SKILL = Path(__file__).resolve().parents[2] / "yaml_skills" / "lean_on_table.yaml"
MEASURED_STATE = "track"
PAIR = "left_hand_flat-right_foot"
TABLE = "table_top"
#: Seconds after entering the measured state before measuring: both fade-ins are over.
SETTLE_S = 1.5
#: A sensed contact force with |f_t| / f_n at this share of μ or more is on the cone: sliding.
SLIDING_RATIO = 0.99


def measured_skill(skill: Skill, seconds: float, moving: bool, amplitude: float | None = None,
                   frequency: float | None = None) -> Skill:
    """The skill with its measured state lasting ``seconds`` (after the settling time), and with the
    table's scripted motion taken out when ``moving`` is False (the table stays where it is), or
    its vertical ``amplitude`` (m) and ``frequency`` (Hz) replaced when given; without the skill's
    expectations (they are of the skill as written)."""
    state = skill.states[MEASURED_STATE]
    if not any(isinstance(t.when, After) for t in state.transitions):
        raise ValueError(f"{skill.path}: state '{MEASURED_STATE}' has no `after` transition to stretch")
    transitions = tuple(
        dataclasses.replace(t, when=After(SETTLE_S + seconds, t.when.span)) if isinstance(t.when, After) else t
        for t in state.transitions
    )
    state = dataclasses.replace(state, transitions=transitions)
    scene = tuple(dataclasses.replace(entry, motion=_table_motion(entry.motion, moving, amplitude, frequency))
                  if entry.name == TABLE else entry for entry in skill.scene)
    # the skill's expectations are of the skill as written, not of this stretched variant
    return dataclasses.replace(skill, scene=scene, states={**skill.states, MEASURED_STATE: state}, expectations=())


def _table_motion(motion: GoalKind | None, moving: bool, amplitude: float | None,
                  frequency: float | None) -> SinusoidGoal | None:
    """The table's scripted sinusoid, none when not ``moving``, with a new amplitude or frequency."""
    if not moving:
        return None
    if not isinstance(motion, SinusoidGoal):
        raise ValueError(f"{SKILL}: the scene object '{TABLE}' has no sinusoid motion")
    return dataclasses.replace(motion, amplitude=motion.amplitude if amplitude is None else (0.0, 0.0, amplitude),
                               frequency=motion.frequency if frequency is None else frequency)


def table_motion(skill: Skill, amplitude: float | None = None, frequency: float | None = None) -> dict[str, float]:
    """The moving run's table stroke: vertical amplitude (m), frequency (Hz) and peak acceleration
    ``a (2 pi f)^2`` (m/s²), the skill's unless replaced."""
    motion = _table_motion(next(entry.motion for entry in skill.scene if entry.name == TABLE), True, amplitude,
                           frequency)
    assert motion is not None  # moving: the table's sinusoid
    height = float(np.max(np.abs(np.asarray(motion.amplitude, dtype=float))))
    return {"amplitude_m": height, "frequency_hz": float(motion.frequency),
            "peak_acceleration_m_s2": height * (2.0 * math.pi * motion.frequency) ** 2}


class FourContactProbe:
    """The module's metrics of one run, from the runner after every tick (a headless-run probe).
    ``series`` keeps, per measured tick, the time, the tension's request and sensed value, the
    table top's height (as simulated) and the CoM error."""

    def __init__(self) -> None:
        self.series = Series()
        self.fell = False
        self.lost = self.saturated = 0
        self._row: int | None = None
        #: per contact: minimum sensed normal force, ticks lost, ticks sliding; per tick: who gave out
        self.contacts: dict[str, dict[str, float]] = {}
        self.giving_out: list[list[str]] = []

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
                        com_err=float(runner.task("com").error_norm))
        self.lost += any(c.normal_force <= 0.0 for c in command.sensed_contacts)
        self.saturated += bool(command.saturated.any())
        out = []
        for contact in command.sensed_contacts:
            entry = self.contacts.setdefault(contact.name, {"normal_force_min_n": math.inf, "lost_ticks": 0,
                                                            "sliding_ticks": 0})
            entry["normal_force_min_n"] = min(entry["normal_force_min_n"], float(contact.normal_force))
            lost = contact.normal_force <= 0.0
            sliding = not lost and contact.friction_ratio >= SLIDING_RATIO * contact.friction_coefficient
            entry["lost_ticks"] += lost
            entry["sliding_ticks"] += sliding
            out += [f"{contact.name} lost"] if lost else [f"{contact.name} sliding"] if sliding else []
        self.giving_out.append(out)

    def metrics(self) -> dict[str, Any]:
        s = self.series
        if not len(s):
            raise RuntimeError(f"the run never reached its measured state '{MEASURED_STATE}' (fell: {self.fell})")
        errors = s["sensed"] - s["requested"]
        offsets = s["sensed"] - s["automatic"]
        worst = int(np.argmax(np.abs(errors)))
        heights = s["table_z"]
        acceleration = np.gradient(np.gradient(heights, s["t"]), s["t"]) if len(s) > 2 else np.zeros(len(s))
        return {
            "fell": self.fell,
            "contacts_lost_ticks": int(self.lost),
            "tension_err_rms_n": float(math.sqrt(np.mean(errors**2))),
            "tension_err_max_n": float(np.max(np.abs(errors))),
            "tension_amplitude_n": float(0.5 * (np.max(offsets) - np.min(offsets))),
            "com_err_max_mm": float(1e3 * np.max(s["com_err"])),
            "saturated_ticks": int(self.saturated),
            "measured_s": float(s["t"][-1] - s["t"][0]),
            "contacts": self.contacts,
            "worst_error": {"t": float(s["t"][worst]), "table_offset_m": float(heights[worst] - heights.mean()),
                            "table_acceleration_m_s2": float(acceleration[worst]),
                            "giving_out": self.giving_out[worst]},
        }


def measure(skill: Skill, seconds: float, moving: bool, amplitude: float | None = None,
            frequency: float | None = None) -> dict[str, float | int | bool]:
    """Run ``skill`` through its measured state and return the metrics of the module docstring."""
    runner = BehaviorRunner(measured_skill(skill, seconds, moving, amplitude, frequency))
    probe = FourContactProbe()
    while not runner.completed and runner.failed is None and not runner.fallen:
        runner.tick()
        probe(runner)
    return probe.metrics()


def four_contacts_benchmark(duration: float = 10.0, skill_path: Path = SKILL, amplitude: float | None = None,
                            frequency: float | None = None) -> dict[str, dict]:
    """The Fig. 12 metrics with the table moving (its stroke as the skill says, or ``amplitude`` m at
    ``frequency`` Hz, under ``table``) and static, ``duration`` measured seconds each."""
    skill = load_skill(skill_path)
    moving = measure(skill, duration, True, amplitude, frequency) | {"table": table_motion(skill, amplitude, frequency)}
    return {"moving": moving, "static": measure(skill, duration, moving=False)}


def _print_metrics(metrics: dict, indent: str) -> None:
    """One ``key: value`` line per metric, a nested mapping indented under its key."""
    for key, value in metrics.items():
        if isinstance(value, dict):
            print(f"{indent}{key:>22}:")
            _print_metrics(value, indent + "  ")
        elif isinstance(value, float):
            print(f"{indent}{key:>22}: {value:.4f}")
        else:
            print(f"{indent}{key:>22}: {', '.join(value) or '-' if isinstance(value, list) else value}")


def main(duration: float = 10.0, as_json: bool = False, amplitude: float | None = None,
         frequency: float | None = None) -> int:
    result = four_contacts_benchmark(duration, amplitude=amplitude, frequency=frequency)
    if as_json:
        print(json.dumps(result))
    else:
        for table, metrics in result.items():
            print(f"table {table}:")
            _print_metrics(metrics, "  ")
    return 1 if any(m["fell"] or m["contacts_lost_ticks"] for m in result.values()) else 0
