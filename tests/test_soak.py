"""``wbosc soak``: report windows on a fixed grid, every one measured before the run's outputs."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from wbosc.behaviors.cli import build_parser
from wbosc.behaviors.cli import run_soak as soak_command
from wbosc.behaviors.format.loader import load_skill
from wbosc.behaviors.headless.run import HeadlessOptions, run_skill
from wbosc.behaviors.tools.soak import SoakProbe, run_soak

REPO = Path(__file__).resolve().parents[1]
SWAY = REPO / "yaml_skills" / "sway.yaml"


def test_a_soak_reports_one_window_per_grid_interval_and_the_partial_last_one(tmp_path: Path) -> None:
    """2.7 simulated seconds in 1 s windows: windows end at 1, 2 and 2.7 s (within a tick), each
    with its RSS and tick statistics, and soak.json sums them up."""
    args = build_parser().parse_args(["soak", str(SWAY), "--minutes", "0.045", "--window", "1", "--out",
                                      str(tmp_path), "--quiet"])
    assert run_soak(args) == 0
    report = json.loads((tmp_path / "soak.json").read_text())
    ends = [window["t_end_s"] for window in report["per_window"]]
    assert report["windows"] == 3 and ends == pytest.approx([1.0, 2.0, 2.7], abs=1.5e-3)
    assert all(window["rss_mb"] > 0 and window["tick_us_median"] > 0 for window in report["per_window"])
    assert report["rss_growth_mb"] == pytest.approx(report["rss_last_mb"] - report["rss_first_mb"], abs=0.05)
    assert (tmp_path / "metrics.json").exists() and (tmp_path / "log.csv").exists()


def test_the_last_window_closes_before_the_run_writes_its_outputs(tmp_path: Path) -> None:
    """``run_skill``'s ``on_end`` runs once, after the last tick and before metrics, log and plots
    are written, so the soak's last window never counts the plotting in its RSS."""
    probe = SoakProbe(window=0.5, quiet=True)
    seen: list[bool] = []

    def on_end(runner) -> None:
        seen.append((tmp_path / "metrics.json").exists())
        probe.close(runner)

    options = HeadlessOptions(skill=SWAY, duration=1.2, out=tmp_path, seed=0, settle=math.inf, quiet=True)
    run = run_skill(load_skill(SWAY), options, probe, on_end=on_end)
    assert seen == [False]
    assert [window["t_end_s"] for window in probe.windows] == pytest.approx([0.5, 1.0, 1.2], abs=1.5e-3)
    assert (tmp_path / "metrics.json").exists() and run.runner.time == pytest.approx(1.2, abs=1.5e-3)


def test_a_live_hostile_soak_prints_the_engines_health_as_json(tmp_path: Path, capfd) -> None:
    """``wbosc soak --live --hostile``: a real engine process over real zenoh, flooded for 12 s by the
    hostile client; the report holds the deadline monitor's numbers and the RSS growth, and the
    engine survived standing with its pending events bounded."""
    args = build_parser().parse_args(["soak", str(REPO / "yaml_skills" / "reach.yaml"), "--live", "--hostile",
                                      "--minutes", "0.2", "--out", str(tmp_path)])
    assert soak_command(args) == 0
    printed = capfd.readouterr().out.splitlines()
    report = json.loads(next(line for line in reversed(printed) if line.startswith("{")))
    assert report == json.loads((tmp_path / "soak.json").read_text())
    assert report["engine_alive"] and report["safety"] is None and report["hostile"]
    assert report["sent"] > 1000 and report["rejected"] > 100  # the engine read and refused them
    assert isinstance(report["deadline_misses"], int) and report["worst_tick_ms"] > 0.0
    assert sum(report["late_with"].values()) >= report["deadline_misses"]
    assert report["events_pending"] <= 64 and math.isfinite(report["rss_growth_mb_per_min"])
