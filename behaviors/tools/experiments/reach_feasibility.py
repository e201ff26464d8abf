"""Seed Fig. 10: a reach that runs out of redundancy (``reach_beyond.yaml``).

The right hand reaches for a ball beyond what the robot can reach with its joints within their
limits and its balance kept. One headless run on MuJoCo; per tick of the reach: κ of the hand
task's prioritized Jacobian (Eq 45, the runner's), the joints the joint-limit task has locked,
their margins to the physical stops and the hand's distance to the ball (both on the plant: the
simulated joint angles, the simulated hand and MuJoCo's ball), and, once κ passes the skill's
threshold, the uncontrollable direction the runner reports (the weakest singular direction of the
prioritized Jacobian, task space) and its angle to the direction from the hand to the ball (the
seed's picture: it points at the object; a direction has no sign, so the angle is at most 90°).

At the first tick past the threshold the probe also keeps what a check of the direction needs
(:class:`Sample`: the configuration, the solved levels' Jacobians and the contact space), so that
a test can move the model along it by finite differences.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from wbosc.behaviors.format.loader import load_skill
from wbosc.behaviors.format.skill import Skill
from wbosc.behaviors.headless.plots import save_figure, state_figure
from wbosc.behaviors.headless.run import HeadlessOptions, HeadlessRun, run_skill
from wbosc.behaviors.runtime.feasibility import condition_limits
from wbosc.behaviors.runtime.runner import BehaviorRunner
from wbosc.behaviors.tools.experiments.result import ExperimentResult, Target
from wbosc.behaviors.tools.experiments.skills import SKILLS_DIR
from wbosc.behaviors.tools.plant_probe import Series, frame_pose
from wbosc.primitives.tasks.joint_limits_task import JointLimitsTask

SKILL = SKILLS_DIR / "reach_beyond.yaml"
HAND = "right_hand"  # the reaching task
BALL = "ball"  # the object it reaches for
REACH = "reach"  # the state that reaches; its infeasible transition leads to BLOCKED
BLOCKED = "blocked"
DURATION = 8.0  # s, at most (the skill completes in about 4 s)
KAPPA_PLOT_CAP = 1e6  # an infinite κ is drawn here

SEED_FIGURE = "Fig. 10"
TITLE = "task feasibility during a reach"
SEED_RESULT = ("the robot stretches arm and body towards the object until joint limits (hip, arm) and balance take "
               "up the redundancy; the reach's prioritized Jacobian becomes singular; its singular directions, "
               "the uncontrollable space, are shown in red (shown, no numbers)")
TARGETS = [
    Target("kappa_start", "<", "kappa_threshold"),
    Target("reported_infeasible", "==", True),
    Target("joints_locked_count", ">=", 1),
    Target("uncontrollable_to_object_deg", "<", 30.0),
    Target("hand_distance_at_infeasible_m", ">", 0.05),
    Target("fell", "==", False),
]


@dataclass(frozen=True)
class Sample:
    """The model at the first tick past the threshold: what the reported direction was computed
    from (the engine's solved levels, stacked, and its contact space) and the direction itself."""

    time: float
    q: np.ndarray  # Pinocchio configuration
    jacobians: np.ndarray  # (m, nv): the solved levels' rows, in priority order
    level_ends: np.ndarray  # one past each level's last row
    level: int  # the hand task's level among them
    Psi_u: np.ndarray  # contact space (Eq 7-12): A⁻¹ (U N_s)ᵀ, Φ and (Φ + Z Zᵀ)⁻¹
    Phi: np.ndarray
    Phi_tilde_inv: np.ndarray
    direction: np.ndarray  # the reported uncontrollable direction (world, unit)
    frame: str
    telemetry_tasks: list[dict]  # the runner's telemetry at that tick (``snapshot()["tasks"]``)


class ReachProbe:
    """Per tick while the hand task runs: κ, locks, stop margins, hand-ball distance, direction."""

    def __init__(self, kappa_threshold: float) -> None:
        self.kappa_threshold = kappa_threshold
        self.series = Series()
        self.locked: list[list[str]] = []
        self.margins: list[dict[str, float]] = []
        self.sample: Sample | None = None

    def __call__(self, runner: BehaviorRunner) -> None:
        kappa = runner.condition_numbers.get(HAND)
        if kappa is None:
            return
        hand, _ = frame_pose(runner, HAND)
        ball, _ = runner.plant.object_pose(BALL)
        to_ball = ball - hand
        q, _ = runner.plant.state()
        limits = next(t for t in runner.primitive.tasks() if isinstance(t, JointLimitsTask))
        names = runner.plant.joint_names
        margins = {}
        for joint in limits.locked_joints:
            index = names.index(joint)
            angle = float(q[7 + index])
            margins[joint] = min(angle - runner.robot.lower_limits[index], runner.robot.upper_limits[index] - angle)
        weak = runner.uncontrollable(HAND)
        angle = np.nan
        if len(weak):
            cosine = abs(float(weak[0, :3] @ to_ball)) / (np.linalg.norm(weak[0, :3]) * np.linalg.norm(to_ball))
            angle = float(np.degrees(np.arccos(min(cosine, 1.0))))
            if self.sample is None:
                self.sample = _sample(runner, weak[0])
        self.series.add(t=runner.time, kappa=min(kappa, KAPPA_PLOT_CAP), distance=float(np.linalg.norm(to_ball)),
                        angle=angle, locked=float(len(margins)), reach=float(runner.current_state == REACH),
                        **{f"u_{axis}": float(weak[0, i]) if len(weak) else np.nan for i, axis in enumerate("xyz")})
        self.locked.append(sorted(margins))
        self.margins.append(margins)


def _sample(runner: BehaviorRunner, direction: np.ndarray) -> Sample:
    assert runner.last_command is not None  # sampled after ticks
    levels = runner.last_command.solved_levels
    assert levels is not None  # a solved command
    names = [level.name for level in levels]
    space = runner.controller.space
    assert space is not None  # the last tick's contact space
    return Sample(runner.time, runner.robot.q.copy(), np.vstack([level.jacobian for level in levels]).copy(),
                  np.cumsum([level.jacobian.shape[0] for level in levels]), names.index(HAND), space.Psi_u.copy(),
                  space.Phi.copy(), space.Phi_tilde_inv.copy(), direction.copy(), HAND, runner.snapshot()["tasks"])


def measure(out: Path, quiet: bool = True) -> tuple[HeadlessRun, ReachProbe]:
    """The skill's run into ``out`` with its probe."""
    skill = load_skill(SKILL)
    probe = ReachProbe(_threshold(skill))
    run = run_skill(skill, HeadlessOptions(skill=SKILL, duration=DURATION, out=out, quiet=quiet), probe)
    return run, probe


def _threshold(skill: Skill) -> float:
    """The κ above which the skill counts the reach infeasible (its ``infeasible`` transition)."""
    limits = condition_limits(skill)
    if HAND not in limits:
        raise ValueError(f"{SKILL.name}: no infeasible transition on '{HAND}'")
    return limits[HAND]


def run(out: Path, quiet: bool = True) -> ExperimentResult:
    return result_of(*measure(out, quiet))


def result_of(main: HeadlessRun, probe: ReachProbe) -> ExperimentResult:
    """The experiment's figures, targets, summary and plot from a measured run."""
    out = main.out
    figures = figures_of(main, probe)
    plot = _plot(main, probe, out / "fig10.png")
    u = figures["uncontrollable_direction"]
    summary = (f"κ {figures['kappa_start']:.1f} at the start, past {figures['kappa_threshold']:g} at "
               f"{_s(figures['infeasible_at_s'])} "
               f"with {', '.join(figures['joints_locked_at_infeasible']) or 'no joint'} "
               f"locked; reported infeasible: {'yes' if figures['reported_infeasible'] else 'no'}; uncontrollable "
               f"direction {_vector(u)} at {_deg(figures['uncontrollable_to_object_deg'])} of the ball, hand "
               f"{figures['hand_distance_at_infeasible_m'] * 1e3:.0f} mm short of it; "
               + ("fell" if figures["fell"] else "no fall"))
    return ExperimentResult("fig10", figures, TARGETS, summary, out, [plot])


def _s(value: float | None) -> str:
    return "never" if value is None else f"{value:.3f} s"


def _deg(value: float | None) -> str:
    return "n/a" if value is None else f"{value:.1f}°"


def _vector(value: list[float] | None) -> str:
    return "none" if value is None else "[" + ", ".join(f"{c:.2f}" for c in value) + "]"


def figures_of(main: HeadlessRun, probe: ReachProbe) -> dict:
    s = probe.series
    t, kappa = s["t"], s["kappa"]
    past = np.flatnonzero((s["reach"] > 0.5) & ~(kappa <= probe.kappa_threshold))
    first = int(past[0]) if past.size else None
    block = next((r for r in main.runner.log if r.to_state == BLOCKED), None)
    reach = s["reach"] > 0.5
    return {
        "kappa_threshold": probe.kappa_threshold,
        "kappa_start": float(kappa[0]) if len(s) else None,
        "kappa_max_reach": float(kappa[reach].max()) if reach.any() else None,
        "infeasible_at_s": float(t[first]) if first is not None else None,
        "reported_infeasible": block is not None and "infeasible" in block.cause,
        "blocked_at_s": block.time if block is not None else None,
        "joints_locked_at_infeasible": probe.locked[first] if first is not None else [],
        "joints_locked_count": len(probe.locked[first]) if first is not None else 0,
        "joint_stop_margins_at_infeasible_rad": probe.margins[first] if first is not None else {},
        "uncontrollable_direction": [float(s[f"u_{a}"][first]) for a in "xyz"] if first is not None else None,
        "uncontrollable_to_object_deg": float(s["angle"][first]) if first is not None else None,
        "uncontrollable_to_object_max_deg": float(np.nanmax(s["angle"])) if np.isfinite(s["angle"]).any() else None,
        "hand_distance_start_m": float(s["distance"][0]) if len(s) else None,
        "hand_distance_at_infeasible_m": float(s["distance"][first]) if first is not None else None,
        "hand_distance_min_m": float(s["distance"].min()) if len(s) else None,
        "fell": bool(main.metrics["fell"]),
        "completed": bool(main.metrics["completed"]),
    }


def _plot(main: HeadlessRun, probe: ReachProbe, path: Path) -> Path:
    s = probe.series
    t = s["t"]
    fig, (ax_k, ax_j, ax_a, ax_d) = state_figure(main.recorder.state_intervals(), 4,
                                                 "Fig. 10: feasibility of the reach (κ, Eq 45), measured in MuJoCo")
    ax_k.semilogy(t, s["kappa"], lw=1.5, label=f"κ(right_hand), ∞ drawn at {KAPPA_PLOT_CAP:g}")
    ax_k.axhline(probe.kappa_threshold, color="k", lw=0.8, ls=":", label="infeasible above")
    ax_k.set_ylabel("condition number")
    ax_k.legend(fontsize=7, loc="upper left")
    ax_j.step(t, s["locked"], where="post", lw=1.2, color="tab:purple")
    changes = [i for i in range(1, len(probe.locked)) if probe.locked[i] != probe.locked[i - 1]]
    for i in changes[:12]:
        ax_j.annotate(", ".join(j.replace("_joint", "") for j in probe.locked[i]) or "none", (t[i], s["locked"][i]),
                      fontsize=6, rotation=20, va="bottom")
    ax_j.set_ylabel("joints locked")
    ax_a.plot(t, s["angle"], lw=1.2, color="tab:red", label="uncontrollable direction to the ball")
    ax_a.set_ylim(0, 90)
    ax_a.set_ylabel("angle (deg)")
    ax_a.legend(fontsize=7, loc="upper left")
    ax_d.plot(t, s["distance"] * 1e3, lw=1.2, label="hand to ball (MuJoCo)")
    ax_d.set_ylabel("distance (mm)")
    ax_d.legend(fontsize=7, loc="upper right")
    return save_figure(fig, path)
