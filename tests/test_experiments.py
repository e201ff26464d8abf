"""``wbosc experiments`` as a user runs it: the console script, real MuJoCo, fig14 over real zenoh
with the real ``wbosc teleop`` process sending the keys."""

from __future__ import annotations

import dataclasses
import json
import os
import re
import subprocess
from pathlib import Path

import pytest
from console import WBOSC

from wbosc.behaviors.tools.experiments import command, four_contacts
from wbosc.behaviors.tools.experiments.names import EXPERIMENT_NAMES
from wbosc.behaviors.tools.experiments.registry import EXPERIMENTS
from wbosc.behaviors.tools.experiments.result import Target


def _experiments(*args: str) -> subprocess.CompletedProcess:
    result = subprocess.run([*WBOSC, "experiments", *args], capture_output=True, text=True, timeout=600,
                            env={**os.environ, "PYTHONWARNINGS": "ignore"})
    assert "Traceback" not in result.stdout + result.stderr, result.stderr
    return result


@pytest.fixture(scope="module")
def runs(tmp_path_factory) -> tuple[subprocess.CompletedProcess, Path]:
    out = tmp_path_factory.mktemp("experiments")
    return _experiments("--only", "fig8", "--only", "fig13", "--only", "fig14", "--json", "--out", str(out)), out


def test_fig8_fig13_fig14_meet_their_targets_measured_in_mujoco(runs) -> None:
    result, _ = runs
    assert result.returncode == 0, result.stdout + result.stderr
    figures = json.loads(result.stdout)
    assert list(figures) == ["fig8", "fig13", "fig14"]
    fig8, fig13, fig14 = figures["fig8"], figures["fig13"], figures["fig14"]
    assert fig8["passed"] and fig13["passed"] and fig14["passed"]
    assert 0.05 < fig8["elbow_margin_min_rad"] < 0.15  # held off the stop, about the 0.1 rad margin
    assert fig8["unguarded_elbow_margin_min_rad"] < 0.01  # without the task the elbow goes to its stop
    assert fig8["hand_err_final_mm"] < 2.0 and fig8["locked_at_grip"]  # reached with the elbow locked
    assert fig8["locked_at_s"] < fig8["unlocked_at_s"] and not fig8["relocked_after_unlock"]
    assert fig13["distance_min_m"] > fig13["safety_distance_m"] == 0.03  # on every tick, both balls
    for part in ("hand", "head"):  # >= 1 m/s at the pass, and it would have hit the still robot
        assert fig13[part]["obstacle_speed_at_pass_mps"] > 1.0 and fig13[part]["distance_if_held_still_m"] < 0.03
    assert fig13["hand_task_removed_by_infeasibility"] and fig13["hand_task_removed_after_s"] < 0.05
    assert fig13["head"]["displacement_max_mm"] > 20.0 and not fig13["fell"]  # the whole body gave way
    assert fig14["teleop_steps_applied"] == fig14["teleop_keys_sent"] == 34 and fig14["teleop_client_exit"] == 0
    assert fig14["object_pos_err_rms_mm"] < 10.0 and fig14["object_ori_err_rms_deg"] < 3.0
    assert fig14["tension_err_rms_n"] < 1.0 and not fig14["dropped"] and not fig14["fell"]
    assert fig14["marker_travel_mm"] == pytest.approx(260.0, abs=0.1)  # 26 one-centimetre keys
    assert fig14["marker_turn_deg"] == pytest.approx(8 * 2.865, abs=0.05)  # and 8 of 0.05 rad


def test_the_report_puts_the_seed_beside_ours_with_plots_and_run_outputs(runs) -> None:
    _, out = runs
    report = (out / "report.md").read_text()
    assert "| experiment | seed | the seed's result | ours, measured in MuJoCo | result |" in report
    assert re.search(r"\| fig8: joint-limit locking \| Fig\. 8 \| .+ \| elbow locked at .+ \| \*\*PASS\*\* \|", report)
    assert re.search(r"\| fig14: dual-arm object by keyboard \| Fig\. 14 \| .+ \| 34/34 keys .+ "
                     r"\| \*\*PASS\*\* \|", report)
    images = re.findall(r"!\[[^\]]*\]\(([^)]+)\)", report)
    assert re.search(r"\| fig13: fast moving obstacles \| Fig\. 13 \| .+ \| closest .+ \| \*\*PASS\*\* \|", report)
    assert images == ["fig8/fig8.png", "fig13/fig13.png", "fig14/fig14.png"]
    for image in images:
        assert (out / image).stat().st_size > 10_000
    for run in ("fig8", "fig8/without_lock", "fig13", "fig14"):
        metrics = json.loads((out / run / "metrics.json").read_text())
        assert not metrics["fell"] and (out / run / "log.csv").exists()
    assert (out / "fig8" / "errors.png").exists() and (out / "fig14" / "torques.png").exists()
    assert "moved 'target'" in (out / "fig14" / "teleop.log").read_text()
    for run in ("fig8", "fig8/without_lock", "fig13", "fig14"):  # each run's recording, linked with how to open it
        assert f"`wbosc replay {run}/recording.mcap`" in report and (out / run / "recording.mcap").stat().st_size > 0


def test_a_broken_experiment_is_reported_and_fig12_still_runs_and_passes(tmp_path, monkeypatch, capsys) -> None:
    """fig8 broken on purpose; fig12 runs after it for real (both table runs in MuJoCo, the measured
    window shortened to 1 s to keep the suite short) and meets the seed's targets."""
    def broken(out: Path, quiet: bool):
        raise RuntimeError("deliberately broken")

    monkeypatch.setitem(EXPERIMENTS, "fig8", dataclasses.replace(EXPERIMENTS["fig8"], run=broken))
    monkeypatch.setattr(four_contacts, "MEASURED_S", 1.0)
    assert command.main(["fig8", "fig12"], tmp_path, as_json_output=True, quiet=True) == 1
    figures = json.loads(capsys.readouterr().out)
    assert figures["fig8"]["error"].startswith("internal error: RuntimeError: deliberately broken")
    assert "RuntimeError" in (tmp_path / "fig8" / "error.txt").read_text()
    fig12 = figures["fig12"]  # ran after the broken one
    assert fig12["passed"] and all(fig12["targets"].values()), fig12
    for table in ("moving", "static"):
        assert fig12[table]["measured_s"] == pytest.approx(1.0, abs=0.01)
        assert not fig12[table]["fell"] and fig12[table]["contacts_lost_ticks"] == 0
        # measured 0.003, 0.003
        assert fig12[table]["tension_err_max_n"] < 0.02 and fig12[table]["com_err_max_mm"] < 0.02
    assert fig12["moving"]["tension_amplitude_n"] == pytest.approx(6.0, abs=0.3)  # the skill asks 6 N
    contacts = fig12["moving"]["contacts"]  # which contact would give out first: none here
    assert set(contacts) == {"left_foot", "right_foot", "left_hand_flat", "right_hand_flat"}
    assert all(c["lost_ticks"] == 0 and c["normal_force_min_n"] > 0 for c in contacts.values())
    assert fig12["moving"]["worst_error"]["giving_out"] == []
    report = (tmp_path / "report.md").read_text()
    assert "**ERROR**" in report
    assert re.search(r"\| fig12: four contacts, moving table \| Fig\. 12 \| .+ \| table moving: tension error rms .+ "
                     r"\| \*\*PASS\*\* \|", report)
    assert (tmp_path / "fig12" / "fig12.png").stat().st_size > 10_000
    assert (tmp_path / "fig12" / "internal_forces.png").exists()
    assert json.loads((tmp_path / "fig12" / "static_table" / "metrics.json").read_text())["completed"]


def test_unknown_experiment_is_a_usage_error() -> None:
    result = _experiments("--only", "fig9")
    assert result.returncode == 2 and "invalid choice: 'fig9'" in result.stderr


def test_targets_compare_figures_and_never_pass_a_missing_one() -> None:
    figures = {"a": 1.0, "b": 2.0, "group": {"c": 0.5}, "nan": float("nan")}
    assert Target("a", "<", "b").holds(figures) and not Target("b", "<", "a").holds(figures)
    assert Target("group.c", "<=", 0.5).holds(figures)
    assert not Target("missing", "<", 1.0).holds(figures)
    assert not Target("nan", "<", 1.0).holds(figures) and not Target("a", "<", "nan").holds(figures)
    with pytest.raises(ValueError):
        Target("a", "~", 1.0)


def test_the_names_the_command_line_offers_are_the_experiments() -> None:
    """The command line lists the experiments from a light module, not the registry."""
    assert tuple(EXPERIMENTS) == EXPERIMENT_NAMES
