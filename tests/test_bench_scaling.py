"""`wbosc bench --scaling` as a user runs it: both sweeps, their rows and slopes, table and JSON."""

from __future__ import annotations

import json
import math
import subprocess

from console import WBOSC

from wbosc.behaviors.tools.bench_scaling import CONTACT_SETS, TASK_COUNTS


def bench_scaling(*arguments: str) -> subprocess.CompletedProcess:
    run = subprocess.run([*WBOSC, "bench", "--scaling", "--ticks", "30", *arguments], capture_output=True, text=True,
                         timeout=300)
    assert run.returncode == 0, run.stderr
    assert "Traceback" not in run.stderr, run.stderr
    return run


def test_bench_scaling_json_has_both_sweeps_with_growing_cost() -> None:
    result = json.loads(bench_scaling("--json").stdout)
    assert result["ticks"] == 30
    assert [row["tasks"] for row in result["tasks"]] == list(TASK_COUNTS)
    rows = [row["task_rows"] for row in result["tasks"]]
    assert rows[0] == 3 and rows == sorted(rows) and len(set(rows)) == len(rows)  # the CoM, then 3-6 rows a task
    assert [row["contacts"] for row in result["contacts"]] == list(CONTACT_SETS)
    assert [row["constraint_rows"] for row in result["contacts"]] == [12, 15, 18]  # 6D feet, 3D point hands
    for row in result["tasks"] + result["contacts"]:
        assert 0.0 < row["median_us"] <= row["p99_us"] and math.isfinite(row["p99_us"])
    # 32 prioritized levels cost several times one level: the sweep measures the stack, not overhead
    assert result["tasks"][-1]["median_us"] > 2.0 * result["tasks"][0]["median_us"]
    assert result["us_per_task"] > 0.0
    assert math.isfinite(result["us_per_6d_contact"]) and math.isfinite(result["us_per_point_contact"])


def test_bench_scaling_table_names_every_configuration() -> None:
    table = bench_scaling().stdout
    assert table.splitlines()[0].split() == ["tasks", "rows", "median", "µs", "p99", "µs"]
    assert "µs per task" in table and "µs per 6D contact" in table
    for label in CONTACT_SETS:
        assert label in table
