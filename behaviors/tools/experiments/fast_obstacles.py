"""Seed Fig. 13: balls sweeping past the robot at more than 1 m/s (``fast_obstacles.yaml``).

(a) A ball passes the right hand, which is held in place: the hand task becomes infeasible
(κ of its prioritized Jacobian, Eq 45, crosses the skill's threshold) and a transition removes
it. (b) A ball passes the head: the whole body gives way. Measured on the plant, every tick:
the distance between each ball (where MuJoCo has it) and the robot sphere the obstacle task
guards (placed on the simulated link), the balls' speed, and the displacement of the guarded
spheres from where they were held. κ and the removal come from the runner.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from wbosc.behaviors.format.condition import walk_conditions
from wbosc.behaviors.format.conditions.infeasible import Infeasible
from wbosc.behaviors.format.loader import load_skill
from wbosc.behaviors.format.skill import Skill
from wbosc.behaviors.headless.plots import save_figure, state_figure
from wbosc.behaviors.headless.run import HeadlessOptions, HeadlessRun, run_skill
from wbosc.behaviors.runtime.runner import BehaviorRunner
from wbosc.behaviors.tools.experiments.result import ExperimentResult, Target
from wbosc.behaviors.tools.experiments.skills import SKILLS_DIR
from wbosc.behaviors.tools.plant_probe import Series, sphere_centre
from wbosc.primitives.tasks.obstacle_task import ObstacleTask

SKILL = SKILLS_DIR / "fast_obstacles.yaml"
#: figure group -> the skill's obstacle task guarding that body part
GUARDS = {"hand": "keep_off_hand", "head": "keep_off_head"}
HAND = "right_hand"  # the held hand's task
HOLD = "hold"  # the state holding the hand; the spheres' reference positions are taken on entry
DURATION = 8.0  # s, at most (the skill completes in about 5 s)
KAPPA_PLOT_CAP = 1e16  # an infinite κ (rank lost) is drawn here

SEED_FIGURE = "Fig. 13"
TITLE = "fast moving obstacles"
SEED_RESULT = ("obstacles (highest priority) keep their safety distance; (a) at the hand the hand task becomes "
               "infeasible and a planner removes it; (b) at the head the whole body avoids it; balance kept "
               "(shown, no numbers)")
TARGETS = [
    Target("distance_min_m", ">=", "safety_distance_m"),
    Target("hand.obstacle_speed_at_pass_mps", ">=", 1.0),
    Target("head.obstacle_speed_at_pass_mps", ">=", 1.0),
    Target("hand.distance_if_held_still_m", "<", "safety_distance_m"),
    Target("head.distance_if_held_still_m", "<", "safety_distance_m"),
    Target("hand_task_removed_by_infeasibility", "==", True),
    Target("hand_task_removed_after_s", "<", 0.05),
    Target("fell", "==", False),
]


class _DistanceProbe:
    """Per tick and guard: plant distance ball-sphere, ball position, sphere displacement."""

    def __init__(self, kappa_threshold: float) -> None:
        self.kappa_threshold = kappa_threshold
        self.series = Series()
        self.reference: dict[str, np.ndarray] = {}  # sphere centres on entering HOLD
        self.safety_distance: dict[str, float] = {}
        self.infeasible_at: float | None = None

    def __call__(self, runner: BehaviorRunner) -> None:
        values = {"t": runner.time}
        for group, name in GUARDS.items():
            task = runner.task(name)
            assert isinstance(task, ObstacleTask) and task.obstacle_object is not None
            sphere = task.spheres[0]
            self.safety_distance[group] = task.safety_distance
            centre = sphere_centre(runner, sphere)
            ball, _ = runner.plant.object_pose(task.obstacle_object)
            radii = sphere.radius + runner.plant.object_radius(task.obstacle_object)
            if runner.current_state == HOLD:
                self.reference.setdefault(group, centre.copy())
            reference = self.reference.get(group, centre)
            values.update({
                f"{group}_distance": float(np.linalg.norm(centre - ball) - radii),
                f"{group}_still": (float(np.linalg.norm(reference - ball) - radii) if group in self.reference
                                   else np.nan),
                f"{group}_shift": float(np.linalg.norm(centre - reference)),
                f"{group}_x": float(ball[0]), f"{group}_y": float(ball[1]), f"{group}_z": float(ball[2]),
            })
        kappa = runner.condition_numbers.get(HAND)  # None once the hand task is removed
        values["kappa"] = np.nan if kappa is None else min(kappa, KAPPA_PLOT_CAP)
        if runner.current_state == HOLD and self.infeasible_at is None and kappa is not None and not (
                kappa <= self.kappa_threshold):
            self.infeasible_at = runner.time
        self.series.add(**values)


def kappa_threshold(skill: Skill) -> float:
    """The condition number at which the skill's ``hold`` state gives the hand task up."""
    for transition in skill.states[HOLD].transitions:
        for condition in walk_conditions(transition.when):
            if isinstance(condition, Infeasible) and condition.task == HAND:
                return condition.condition
    raise ValueError(f"{SKILL.name}: state '{HOLD}' has no infeasible transition on '{HAND}'")


def run(out: Path, quiet: bool = True) -> ExperimentResult:
    skill = load_skill(SKILL)
    probe = _DistanceProbe(kappa_threshold(skill))
    main = run_skill(skill, HeadlessOptions(skill=SKILL, duration=DURATION, out=out, quiet=quiet), probe)
    figures = _figures(main, probe)
    plot = _plot(main, probe, figures["safety_distance_m"], out / "fig13.png")
    hand, head = figures["hand"], figures["head"]
    removed = figures["hand_task_removed_after_s"]
    summary = (f"closest {figures['distance_min_m'] * 1e3:.1f} mm "
               f"(safety {figures['safety_distance_m'] * 1e3:.0f} mm): "
               f"hand {hand['distance_min_m'] * 1e3:.1f} mm "
               f"with the ball at {hand['obstacle_speed_at_pass_mps']:.2f} m/s "
               f"(held still: {hand['distance_if_held_still_m'] * 1e3:.0f} mm), hand task removed "
               + ("never" if removed is None else f"{removed * 1e3:.0f} ms after κ > {probe.kappa_threshold:g}")
               + f"; head {head['distance_min_m'] * 1e3:.1f} mm at {head['obstacle_speed_at_pass_mps']:.2f} m/s "
               f"(still: {head['distance_if_held_still_m'] * 1e3:.0f} mm), moved {head['displacement_max_mm']:.0f} mm; "
               + ("fell" if figures["fell"] else "no fall"))
    return ExperimentResult("fig13", figures, TARGETS, summary, out, [plot])


def _figures(main: HeadlessRun, probe: _DistanceProbe) -> dict:
    s = probe.series
    t = s["t"]
    dt = main.runner.dt
    guards: dict[str, dict[str, Any]] = {}
    for group, _name in GUARDS.items():
        distance = s[f"{group}_distance"]
        ball = np.column_stack([s[f"{group}_{axis}"] for axis in "xyz"])
        speed = np.linalg.norm(np.gradient(ball, dt, axis=0), axis=1)
        closest = int(np.argmin(distance))
        still = s[f"{group}_still"]
        guards[group] = {
            "distance_min_m": float(distance.min()),
            "distance_min_at_s": float(t[closest]),
            "obstacle_speed_at_pass_mps": float(speed[closest]),
            "obstacle_speed_max_mps": float(speed.max()),
            "distance_if_held_still_m": float(np.nanmin(still)) if np.isfinite(still).any() else None,
            "displacement_max_mm": float(s[f"{group}_shift"].max() * 1e3),
        }
    safety = set(probe.safety_distance.values())
    if len(safety) != 1:
        raise ValueError(f"{SKILL.name}: the obstacle tasks must share one safety distance, got {sorted(safety)}")
    removal = next((r for r in main.runner.log if r.from_state == HOLD), None)
    by_infeasibility = removal is not None and "infeasible" in removal.cause
    removed_after = ((removal.time - probe.infeasible_at) if by_infeasibility and probe.infeasible_at is not None  # type: ignore[union-attr]  # by_infeasibility: found
                     else None)
    return {
        "safety_distance_m": float(safety.pop()),
        "distance_min_m": min(g["distance_min_m"] for g in guards.values()),
        **guards,
        "hand_task_infeasible_at_s": probe.infeasible_at,
        "hand_task_removed_at_s": removal.time if removal is not None else None,
        "hand_task_removed_by_infeasibility": by_infeasibility,
        "hand_task_removed_after_s": removed_after,
        "fell": bool(main.metrics["fell"]),
        "completed": bool(main.metrics["completed"]),
    }


def _plot(main: HeadlessRun, probe: _DistanceProbe, safety: float, path: Path) -> Path:
    s = probe.series
    t = s["t"]
    fig, (ax_d, ax_k) = state_figure(main.recorder.state_intervals(), 2,
                                     "Fig. 13: distances to the balls (MuJoCo) and the hand task's feasibility")
    for group, colour in (("hand", "tab:red"), ("head", "tab:blue")):
        ax_d.plot(t, s[f"{group}_distance"] * 1e3, color=colour, lw=1.5, label=f"{group} to its ball")
        ax_d.plot(t, s[f"{group}_still"] * 1e3, color=colour, lw=0.8, ls="--", label=f"{group} held still")
    ax_d.axhline(safety * 1e3, color="k", lw=1, label="safety distance")
    ax_d.set_ylim(-150, 400)
    ax_d.set_ylabel("surface distance (mm)")
    ax_d.legend(fontsize=7, loc="upper right", ncol=3)
    ax_k.semilogy(t, s["kappa"], lw=1, label=f"κ(right_hand), ∞ drawn at {KAPPA_PLOT_CAP:g}")
    ax_k.axhline(probe.kappa_threshold, color="k", lw=0.8, ls=":", label="removal threshold")
    ax_k.set_ylabel("condition number")
    ax_k.legend(fontsize=7, loc="upper right")
    return save_figure(fig, path)
