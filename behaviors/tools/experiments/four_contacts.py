"""Seed Fig. 12: the compliant four-contact stance on a moving table (``lean_on_table.yaml``).

Two headless runs on MuJoCo of the skill with its tension-tracking state stretched to
:data:`MEASURED_S` measured seconds (``wbosc bench --scenario four-contacts``'s runs and figures,
:mod:`wbosc.behaviors.tools.four_contacts_bench`): with the table top moving ±2 cm at 0.6 Hz (the
skill's scripted motion) and with it static. The tension is ``W_int`` on the wrenches MuJoCo
reports on the contact bodies; the CoM is the simulated state's.
"""

from __future__ import annotations

from pathlib import Path

from wbosc.behaviors.format.loader import load_skill
from wbosc.behaviors.headless.plots import save_figure, state_figure
from wbosc.behaviors.headless.run import HeadlessOptions, HeadlessRun, run_skill
from wbosc.behaviors.tools.experiments.result import ExperimentResult, Target
from wbosc.behaviors.tools.experiments.skills import SKILLS_DIR
from wbosc.behaviors.tools.four_contacts_bench import FourContactProbe, measured_skill

SKILL = SKILLS_DIR / "lean_on_table.yaml"
MEASURED_S = 10.0  # s of tension tracking per run, after the fade-ins
DURATION = 40.0  # s, at most (the stretched skill completes in about 21 s)

SEED_FIGURE = "Fig. 12"
TITLE = "four contacts, moving table"
SEED_RESULT = ("left hand - right foot tension tracks a sinusoid with errors around 0.3 N while the table "
               "moves; CoM error below 0.1 mm")
TARGETS = [
    Target("moving.fell", "==", False),
    Target("static.fell", "==", False),
    Target("moving.contacts_lost_ticks", "==", 0),
    Target("static.contacts_lost_ticks", "==", 0),
    Target("moving.tension_err_rms_n", "<=", 0.3),
    Target("moving.tension_err_max_n", "<=", 1.0),
    Target("static.tension_err_rms_n", "<=", 0.05),
    Target("moving.com_err_max_mm", "<=", 0.1),
    Target("static.com_err_max_mm", "<=", 0.1),
    Target("moving.tension_amplitude_n", ">=", 2.0),
]


def run(out: Path, quiet: bool = True) -> ExperimentResult:
    skill = load_skill(SKILL)
    probes = {"moving": FourContactProbe(), "static": FourContactProbe()}
    runs: dict[str, HeadlessRun] = {}
    for table, probe in probes.items():
        folder = out if table == "moving" else out / "static_table"
        runs[table] = run_skill(measured_skill(skill, MEASURED_S, moving=table == "moving"),
                                HeadlessOptions(skill=SKILL, duration=DURATION, out=folder, quiet=quiet,
                                                plots=table == "moving"), probe)
    figures = {table: probe.metrics() for table, probe in probes.items()}
    plot = _plot(runs["moving"], probes, out / "fig12.png")
    moving, static = figures["moving"], figures["static"]
    summary = (f"table moving: tension error rms {moving['tension_err_rms_n']:.3f} N, max "
               f"{moving['tension_err_max_n']:.3f} N (amplitude {moving['tension_amplitude_n']:.2f} N), CoM error ≤ "
               f"{moving['com_err_max_mm']:.3f} mm; static: rms {static['tension_err_rms_n']:.3f} N, max "
               f"{static['tension_err_max_n']:.3f} N; contacts lost {moving['contacts_lost_ticks']} / "
               f"{static['contacts_lost_ticks']} ticks")
    return ExperimentResult("fig12", figures, TARGETS, summary, out, [plot])


def _plot(main: HeadlessRun, probes: dict[str, FourContactProbe], path: Path) -> Path:
    fig, (ax_t, ax_e, ax_z) = state_figure([], 3, "Fig. 12: left hand - right foot tension, sensed in MuJoCo")
    for table, probe in probes.items():
        s = probe.series
        t = s["t"] - s["t"][0]
        if table == "moving":
            ax_t.plot(t, s["requested"], color="k", lw=1.2, label="request")
        ax_t.plot(t, s["sensed"], lw=0.8, ls="--" if table == "static" else "-", label=f"sensed, table {table}")
        ax_e.plot(t, s["sensed"] - s["requested"], lw=0.8, label=f"table {table}")
        ax_z.plot(t, 1e3 * (s["table_z"] - s["table_z"].mean()), lw=0.8, label=f"table top, {table}")
    ax_t.set_ylabel("tension (N)")
    ax_t.legend(fontsize=7, loc="upper right")
    ax_e.set_ylabel("sensed - request (N)")
    ax_e.legend(fontsize=7, loc="upper right")
    ax_z.set_ylabel("table top height, about its mean (mm)")
    ax_z.set_xlabel("time in the measured window (s)")
    ax_z.legend(fontsize=7, loc="upper right")
    return save_figure(fig, path)
