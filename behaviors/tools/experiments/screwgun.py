"""Seed Fig. 4: whole-body manipulation, screws placed on a stair with a screwgun (``screws.yaml``).

The right hand holds a screwgun (frame ``right_tool``: its nose, z along the tool axis). For each
screw the skill brings the nose over the screw point on the step, lowers it, presses it with a set
force along the axis for a set time, lifts it off and goes to the next; balance, gaze and posture
run throughout. One headless run on MuJoCo; every figure is read from the simulation: the nose's
position and axis as simulated, the force from the contact MuJoCo applies between the tool's link
and the step, the CoM of the simulated configuration against the balance task's goal.

A press is measured once its force has ramped up and settled (:data:`SETTLE_S` after the press
state is entered) until the state ends: the tip's distance to the screw point, the angle between
the tool axis and the step's inward normal, and the force's distance to its set value; the
largest force of the whole press (the touch-down's impact) is reported beside them.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from wbosc.behaviors.format.loader import load_skill
from wbosc.behaviors.headless.plots import save_figure, state_figure
from wbosc.behaviors.headless.run import HeadlessOptions, HeadlessRun, run_skill
from wbosc.behaviors.runtime.runner import BehaviorRunner
from wbosc.behaviors.tools.experiments.result import ExperimentResult, Target
from wbosc.behaviors.tools.experiments.skills import SKILLS_DIR
from wbosc.behaviors.tools.plant_probe import Series, frame_pose
from wbosc.primitives.tasks.com_task import CoMTask
from wbosc.primitives.tasks.frame_force_task import FrameForceTask

SKILL = SKILLS_DIR / "screws.yaml"
TOOL = "right_tool"  # the screwgun's nose, z along its axis
PRESS_PREFIX = "press_"  # the states that press a screw: press_1, press_2, ...
APPROACH_PREFIX = "approach_"  # the states that bring the tool over a screw, off the step
TIP_TASK = "tip"  # the press states' position task: its goal is the screw point
PRESS_TASK = "press"  # the press states' force task: its goal is the set force
SURFACE_NORMAL = np.array([0.0, 0.0, 1.0])  # the step's top, outward: the tool axis points along -n
SETTLE_S = 0.5  # s into a press before it is measured: the force ramps up in 0.3 s
DURATION = 40.0  # s, at most (the skill completes in about 20 s)

SEED_FIGURE = "Fig. 4"
TITLE = "screws on a stair with a screwgun"
SEED_RESULT = ("the robot places screws on a stair with a screwgun, with many task objectives at once (tool "
               "position and orientation, gaze, balance, posture), each a coordinate vector with its Jacobian "
               "(shown, no numbers)")
TARGETS = [
    Target("screws_pressed", "==", "screws_planned"),
    Target("tip_err_max_mm", "<", 5.0),
    Target("axis_err_max_deg", "<", 2.0),
    Target("force_err_max_n", "<", 1.0),
    Target("com_err_max_mm", "<", 10.0),
    Target("fell", "==", False),
    Target("completed", "==", True),
]


class ScrewProbe:
    """Per tick: the nose's height, tip error and axis error, the pressing force on the plant, the
    CoM error, which screw is being pressed (0: none) and for how long, and whether the tool is
    on its way to a screw (off the step)."""

    def __init__(self) -> None:
        self.series = Series()
        self.screw_points: dict[int, np.ndarray] = {}
        self.set_force: dict[int, float] = {}
        self._tool_link = ""

    def __call__(self, runner: BehaviorRunner) -> None:
        tasks = {task.name: task for task in runner.primitive.tasks()}
        screw = _screw_number(runner.current_state)
        tip, rotation = frame_pose(runner, TOOL)
        if not self._tool_link:
            self._tool_link = runner.plant.robot.frames[TOOL].body
        force = float(SURFACE_NORMAL @ runner.plant.contact_wrenches([self._tool_link], [tip])[0][:3])
        axis_err = float(np.degrees(np.arccos(np.clip(-rotation[:, 2] @ SURFACE_NORMAL, -1.0, 1.0))))
        tip_err = force_err = np.nan
        if screw:
            point = np.asarray(tasks[TIP_TASK].goal, dtype=float).copy()
            press = tasks[PRESS_TASK]
            assert isinstance(press, FrameForceTask)
            self.screw_points.setdefault(screw, point)
            self.set_force[screw] = max(self.set_force.get(screw, -np.inf), float(press.goal[0]))  # after its ramp
            tip_err = float(np.linalg.norm(tip - point))
            force_err = force - float(press.goal[0])
        com = next((task for task in tasks.values() if isinstance(task, CoMTask)), None)
        com_err = float(np.linalg.norm(com.goal - runner.robot.com())) if com is not None else np.nan
        self.series.add(t=runner.time, screw=float(screw), in_state=runner.time_in_state,
                        approaching=float(runner.current_state.startswith(APPROACH_PREFIX)), tip_height=float(tip[2]),
                        tip_err=tip_err, axis_err=axis_err, force=force, force_err=force_err, com_err=com_err)


def _screw_number(state: str) -> int:
    """``press_3`` -> 3; any other state -> 0."""
    suffix = state[len(PRESS_PREFIX):]
    return int(suffix) if state.startswith(PRESS_PREFIX) and suffix.isdigit() else 0


def measure(out: Path, quiet: bool = True) -> tuple[HeadlessRun, ScrewProbe]:
    """The skill's run into ``out`` with its probe."""
    probe = ScrewProbe()
    run = run_skill(load_skill(SKILL), HeadlessOptions(skill=SKILL, duration=DURATION, out=out, quiet=quiet), probe)
    return run, probe


def run(out: Path, quiet: bool = True) -> ExperimentResult:
    return result_of(*measure(out, quiet))


def planned_screws(main: HeadlessRun) -> list[int]:
    """The screws the skill presses: the numbers of its press states."""
    return sorted(n for n in (_screw_number(state) for state in main.runner.skill.states) if n)


def figures_of(main: HeadlessRun, probe: ScrewProbe) -> dict:
    s = probe.series
    screw, settled = s["screw"], s["in_state"] >= SETTLE_S
    per_screw: dict[str, dict] = {}
    for number in planned_screws(main):
        pressing = screw == number
        window = pressing & settled
        exits = [r for r in main.runner.log if r.from_state == f"{PRESS_PREFIX}{number}"]
        if not window.any() or not exits:
            continue
        per_screw[str(number)] = {
            "point": [float(c) for c in probe.screw_points[number]],
            "set_force_n": probe.set_force[number],
            "pressed_s": float(np.count_nonzero(window) * main.runner.plant.timestep),
            "tip_err_max_mm": float(np.max(s["tip_err"][window]) * 1e3),
            "tip_err_mean_mm": float(np.mean(s["tip_err"][window]) * 1e3),
            "axis_err_max_deg": float(np.max(s["axis_err"][window])),
            "force_mean_n": float(np.mean(s["force"][window])),
            "force_err_max_n": float(np.max(np.abs(s["force_err"][window]))),
            "force_err_rms_n": float(np.sqrt(np.mean(s["force_err"][window] ** 2))),
            "touchdown_force_max_n": float(np.max(s["force"][pressing])),  # the whole press, impact included
        }
    pressed = list(per_screw.values())

    def worst(key: str) -> float | None:
        return max(p[key] for p in pressed) if pressed else None

    return {
        "screws_planned": len(planned_screws(main)),
        "screws_pressed": len(pressed),
        "screws": per_screw,
        "tip_err_max_mm": worst("tip_err_max_mm"),
        "axis_err_max_deg": worst("axis_err_max_deg"),
        "force_err_max_n": worst("force_err_max_n"),
        "force_err_rms_n": worst("force_err_rms_n"),
        "touchdown_force_max_n": worst("touchdown_force_max_n"),
        "com_err_max_mm": float(np.nanmax(s["com_err"]) * 1e3) if len(s) else None,
        "fell": bool(main.metrics["fell"]),
        "completed": bool(main.metrics["completed"]),
    }


def result_of(main: HeadlessRun, probe: ScrewProbe) -> ExperimentResult:
    """The experiment's figures, targets, summary and plot from a measured run."""
    figures = figures_of(main, probe)
    plot = _plot(main, probe, main.out / "fig4.png")

    def mm(key: str, unit: str) -> str:
        value = figures[key]
        return "n/a" if value is None else f"{value:.2f} {unit}"

    summary = (f"{figures['screws_pressed']}/{figures['screws_planned']} screws pressed; worst tip error "
               f"{mm('tip_err_max_mm', 'mm')}, axis {mm('axis_err_max_deg', '°')}, force "
               f"{mm('force_err_max_n', 'N')} off its set value (MuJoCo contact; touch-down peak "
               f"{mm('touchdown_force_max_n', 'N')}); CoM error ≤ "
               f"{mm('com_err_max_mm', 'mm')}; " + ("fell" if figures["fell"] else "no fall"))
    return ExperimentResult("fig4", figures, TARGETS, summary, main.out, [plot])


def _plot(main: HeadlessRun, probe: ScrewProbe, path: Path) -> Path:
    s = probe.series
    t = s["t"]
    fig, (ax_tip, ax_axis, ax_force, ax_com) = state_figure(
        main.recorder.state_intervals(), 4, "Fig. 4: screws with a screwgun, measured in MuJoCo")
    ax_tip.plot(t, s["tip_err"] * 1e3, lw=1.2, label="tool tip to screw point (while pressing)")
    ax_tip.axhline(5.0, color="k", lw=0.8, ls=":", label="target")
    ax_tip.set_ylabel("tip error (mm)")
    ax_tip.legend(fontsize=7, loc="upper right")
    ax_axis.plot(t, s["axis_err"], lw=1.2, label="tool axis to the step's normal")
    ax_axis.axhline(2.0, color="k", lw=0.8, ls=":", label="target while pressing")
    ax_axis.set_ylabel("axis error (deg)")
    ax_axis.set_ylim(0.0, min(20.0, max(5.0, float(np.nanmax(s["axis_err"])) if len(s) else 5.0)))
    ax_axis.legend(fontsize=7, loc="upper right")
    ax_force.plot(t, s["force"], lw=1.2, label="tool force on the step (MuJoCo contact)")
    ax_force.plot(t, s["force"] - s["force_err"], color="k", lw=0.8, ls="--", label="set force")
    ax_force.set_ylabel("force (N)")
    ax_force.legend(fontsize=7, loc="upper right")
    ax_com.plot(t, s["com_err"] * 1e3, lw=1.2, label="CoM to its goal")
    ax_com.set_ylabel("CoM error (mm)")
    ax_com.legend(fontsize=7, loc="upper right")
    return save_figure(fig, path)
