"""`wbosc bench --skills` as a user runs it: each skill headless with its recorders, timed in parts."""

from __future__ import annotations

import json
import math
import subprocess
from pathlib import Path

from console import WBOSC

SKILLS = Path(__file__).resolve().parents[1] / "yaml_skills"


def bench_skills(*arguments: str) -> subprocess.CompletedProcess:
    run = subprocess.run([*WBOSC, "bench", "--skills", *arguments], capture_output=True, text=True, timeout=300)
    assert run.returncode == 0 and "Traceback" not in run.stderr, run.stdout + run.stderr
    return run


def test_bench_skills_times_each_skill_in_parts() -> None:
    skills = [str(SKILLS / "stand.yaml"), str(SKILLS / "reach.yaml")]
    result = json.loads(bench_skills(*skills, "--duration", "0.5", "--json").stdout)
    assert result["duration_s"] == 0.5 and result["rtf_target"] == 3.0
    assert list(result["skills"]) == ["stand.yaml", "reach.yaml"]
    for measured in result["skills"].values():
        assert measured["simulated_s"] == 0.5 and measured["ticks"] == 500
        for part in ("control_us", "step_us", "recorder_us"):
            assert 0.0 < measured[part] < 1e5, (part, measured)
        assert math.isfinite(measured["runner_us"]) and measured["runner_us"] > 0.0  # goals, checks, transitions
        assert 0.0 < measured["rtf"] < 1e3 and measured["final_state"]
        # the means: the recorder writes a log row every fifth tick, which its median leaves out;
        # the parts are timed inside the loop, so their means add up to less than its wall time a tick
        means = [measured[f"{part}_mean"] for part in ("control_us", "step_us", "runner_us", "recorder_us")]
        assert all(0.0 < mean < 1e5 for mean in means), measured
        assert measured["recorder_us_mean"] > measured["recorder_us"], measured
        assert sum(means) < 1e6 * measured["simulated_s"] / measured["rtf"] / measured["ticks"], measured


def test_bench_skills_table_and_a_missing_file() -> None:
    table = bench_skills(str(SKILLS / "stand.yaml"), "--duration", "0.2").stdout.splitlines()
    assert table[0].split()[:3] == ["skill", "sim", "s"] and table[1].startswith("stand.yaml")
    assert table[-1].startswith("rtf >= 3: ") and "of 1 skills" in table[-1]
    assert "runner+recorder mean µs" in table[0] and table[-2].startswith("(medians, and the runner's")
    missing = subprocess.run([*WBOSC, "bench", "--skills", "no_such.yaml"], capture_output=True, text=True,
                             timeout=120)
    assert missing.returncode == 2 and "no such skill file: no_such.yaml" in missing.stderr
