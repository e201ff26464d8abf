"""Seed Fig. 8: joint-limit locking while the right hand reaches a drill (``reach_drill.yaml``).

Two headless runs on MuJoCo: the skill as shipped, and the same skill without its joint-limit
task (what the elbow would do unguarded). Measured on the plant, every tick: the right elbow's
angle (margin to its physical stops) and the right hand frame's position against its goal. The
lock and unlock instants are the joint-limit task's own events.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np

from wbosc.behaviors.format.loader import load_skill
from wbosc.behaviors.format.skill import Skill
from wbosc.behaviors.headless.plots import save_figure, state_figure
from wbosc.behaviors.headless.run import HeadlessOptions, HeadlessRun, run_skill
from wbosc.behaviors.runtime.runner import BehaviorRunner
from wbosc.behaviors.tools.experiments.result import ExperimentResult, Target
from wbosc.behaviors.tools.experiments.skills import SKILLS_DIR
from wbosc.behaviors.tools.plant_probe import Series, frame_pose, joint_angle
from wbosc.primitives.tasks.joint_limits_task import JointLimitsTask

SKILL = SKILLS_DIR / "reach_drill.yaml"
ELBOW = "right_elbow_joint"
LIMITS = "limits"  # the skill's joint-limit task
HAND = "right_hand"  # its reaching task
REACH = "reach"  # the state that reaches the drill; the next one is the new hand command
DURATION = 8.0  # s, at most (the skill completes in about 3.5 s)
UNGUARDED_DURATION = 3.0  # s: the unguarded elbow reaches its stop in about 2 s

SEED_FIGURE = "Fig. 8"
TITLE = "joint-limit locking"
SEED_RESULT = ("a constraint task locks the right elbow before its limit; the reach runs in its null space "
               "and reaches the drill; a new hand command unlocks the elbow (shown, no numbers)")
TARGETS = [
    Target("elbow_margin_min_rad", ">", 0.0),
    Target("hand_err_final_mm", "<", 10.0),
    Target("locked_at_grip", "==", True),
    Target("unlocked_at_s", ">", "locked_at_s"),
    Target("relocked_after_unlock", "==", False),
    Target("unguarded_elbow_margin_min_rad", "<", 0.01),
    Target("fell", "==", False),
]


class _ElbowProbe:
    """Per tick: elbow angle (plant), lock state (task), hand error (plant hand vs goal)."""

    def __init__(self) -> None:
        self.series = Series()
        self.states: list[str] = []

    def __call__(self, runner: BehaviorRunner) -> None:
        hand = runner.task(HAND)
        goal = hand.point_goal()
        position, _ = frame_pose(runner, hand.frame)  # type: ignore[attr-defined]  # the HAND task is a frame task
        limits = runner.tasks()
        locked = any(isinstance(t, JointLimitsTask) and ELBOW in t.locked_joints for t in limits)
        self.series.add(t=runner.time, elbow=joint_angle(runner, ELBOW), locked=float(locked),
                        hand_err=float(np.linalg.norm(position - goal)) if goal is not None else np.nan)
        self.states.append(runner.current_state or "")


def without_task(skill: Skill, name: str) -> Skill:
    """``skill`` with the task ``name`` taken out of every state (levels left empty dropped)."""
    states = {}
    for key, state in skill.states.items():
        levels = tuple(level for level in (tuple(t for t in lv if t.name != name) for lv in state.levels) if level)
        states[key] = dataclasses.replace(state, levels=levels)
    return dataclasses.replace(skill, states=states, expectations=())  # expectations are of the skill as written


def run(out: Path, quiet: bool = True) -> ExperimentResult:
    skill = load_skill(SKILL)
    guarded, unguarded = _ElbowProbe(), _ElbowProbe()
    main = run_skill(skill, HeadlessOptions(skill=SKILL, duration=DURATION, out=out, quiet=quiet), guarded)
    run_skill(without_task(skill, LIMITS), HeadlessOptions(
        skill=SKILL, duration=UNGUARDED_DURATION, out=out / "without_lock", plots=False, quiet=quiet), unguarded)
    figures = _figures(main, guarded, unguarded)
    plot = _plot(main, guarded, unguarded, out / "fig8.png")
    summary = (f"elbow locked at {_s(figures['locked_at_s'])}, margin to its stop ≥ "
               f"{figures['elbow_margin_min_rad']:.3f} rad "
               f"(unguarded: {figures['unguarded_elbow_margin_min_rad']:.3f} rad, "
               f"at the stop); hand {figures['hand_err_final_mm']:.1f} mm from the grip with the elbow locked; "
               f"unlocked at {_s(figures['unlocked_at_s'])} by the new hand command")
    return ExperimentResult("fig8", figures, TARGETS, summary, out, [plot])


def _s(value: float | None) -> str:
    return "never" if value is None else f"{value:.3f} s"


def _figures(main: HeadlessRun, guarded: _ElbowProbe, unguarded: _ElbowProbe) -> dict:
    robot = main.runner.robot
    lower, upper = (float(limits[robot.joint_index(ELBOW)]) for limits in (robot.lower_limits, robot.upper_limits))
    s = guarded.series
    t, elbow, locked = s["t"], s["elbow"], s["locked"] > 0.5
    in_reach = np.array([state == REACH for state in guarded.states])
    last_reach = int(np.flatnonzero(in_reach)[-1]) if in_reach.any() else None
    lock_ticks = np.flatnonzero(locked)
    locked_at = float(t[lock_ticks[0]]) if lock_ticks.size else None
    unlocked_at, relocked = None, False
    if lock_ticks.size:
        free_after = np.flatnonzero(~locked[lock_ticks[0]:]) + lock_ticks[0]
        if free_after.size:
            unlocked_at = float(t[free_after[0]])
            relocked = bool(locked[free_after[0]:].any())
    margin = np.minimum(elbow - lower, upper - elbow)
    unguarded_elbow = unguarded.series["elbow"]
    return {
        "elbow_margin_min_rad": float(margin.min()),
        "hand_err_final_mm": float(s["hand_err"][last_reach] * 1e3) if last_reach is not None else None,
        "locked_at_s": locked_at,
        "unlocked_at_s": unlocked_at,
        "locked_at_grip": bool(locked[last_reach]) if last_reach is not None else False,
        "relocked_after_unlock": relocked,
        "unguarded_elbow_margin_min_rad": float(np.minimum(unguarded_elbow - lower, upper - unguarded_elbow).min()),
        "unguarded_hand_err_final_mm": float(unguarded.series["hand_err"][-1] * 1e3),
        "elbow_limits_rad": [lower, upper],
        "fell": bool(main.metrics["fell"]),
        "completed": bool(main.metrics["completed"]),
    }


def _plot(main: HeadlessRun, guarded: _ElbowProbe, unguarded: _ElbowProbe, path: Path) -> Path:
    robot = main.runner.robot
    lower = float(robot.lower_limits[robot.joint_index(ELBOW)])
    fig, (ax_q, ax_e) = state_figure(main.recorder.state_intervals(), 2,
                                     "Fig. 8: right elbow and reach, measured in MuJoCo")
    g, u = guarded.series, unguarded.series
    ax_q.plot(g["t"], g["elbow"], label="elbow (joint-limit task)", lw=1.5)
    ax_q.plot(u["t"], u["elbow"], label="elbow without the task", lw=1, ls="--", color="tab:red")
    ax_q.axhline(lower, color="k", lw=1, label="physical stop")
    locked = g["locked"] > 0.5
    ax_q.fill_between(g["t"], lower, g["elbow"].max(), where=locked, color="tab:purple", alpha=0.12,
                      label="elbow locked")
    ax_q.set_ylabel("elbow angle (rad)")
    ax_q.legend(fontsize=7, loc="upper right")
    ax_e.semilogy(g["t"], np.maximum(g["hand_err"] * 1e3, 1e-3), label="hand to goal (joint-limit task)", lw=1.5)
    ax_e.semilogy(u["t"], np.maximum(u["hand_err"] * 1e3, 1e-3), label="without the task", lw=1, ls="--",
                  color="tab:red")
    ax_e.axhline(10.0, color="k", lw=0.8, ls=":", label="10 mm")
    ax_e.set_ylabel("hand error (mm)")
    ax_e.legend(fontsize=7, loc="upper right")
    return save_figure(fig, path)
