"""The pytest plugin shipped in the package: pytest on a folder of skills collects and reports them.

A real ``python -m pytest`` process on a temporary folder of skill files (the plugin found through
its ``pytest11`` entry point, as any user's pytest finds it): a skill that meets its expectations
passes, and so does the case of its sweep; a skill whose expectation fails is a failed test naming
the expectation's ``file:line``, the measured value against the bound and the run folder; a skill
file with errors is a failed test with its ``file:line:col`` problems; files without ``expect:``
are not collected. ``--junitxml`` holds the same.
"""

from __future__ import annotations

import os
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

from standing_skills import standing_skill

GOOD = standing_skill("good", after=0.3) + """\
expect:
  final_state: done
  fell: false
  states: {done: {by: 0.35}}
  tasks: {com: {err_max: 0.005}}
sweep:
  grid: {seed: [4]}
"""
BAD = standing_skill("bad", after=0.3) + """\
expect:
  fell: false
  tasks:
    com: {err_max: 1.0e-9}
"""
BAD_LINE = standing_skill("bad", after=0.3).count("\n") + 4
BROKEN = standing_skill("broken", after=0.3) + "expect:\n  final_state: nowhere\n"
BROKEN_LINE = standing_skill("broken", after=0.3).count("\n") + 2


def test_pytest_collects_and_reports_skills(tmp_path: Path) -> None:
    skills = tmp_path / "skills"
    skills.mkdir()
    (skills / "good.yaml").write_text(GOOD)
    (skills / "bad.yaml").write_text(BAD)
    (skills / "broken.yaml").write_text(BROKEN)
    (skills / "plain.yaml").write_text(standing_skill("plain", after=0.3))  # no expect: not a test
    (skills / "other.yml").write_text("foo: 1\nstates: 2\n")  # not a skill with expect:
    junit, out = tmp_path / "report.xml", tmp_path / "runs"
    result = subprocess.run(
        [sys.executable, "-m", "pytest", str(skills), f"--junitxml={junit}", f"--wbosc-out={out}", "-p",
         "no:cacheprovider", "-rA"],
        capture_output=True, text=True, timeout=900, cwd=tmp_path,
        env={**os.environ, "PYTHONWARNINGS": "ignore", "OMP_NUM_THREADS": "1"},
    )
    report = result.stdout + result.stderr
    assert result.returncode == 1, report  # some tests failed
    assert "2 failed, 2 passed" in report, report

    cases = {case.get("name"): case for case in ET.parse(junit).getroot().iter("testcase")}
    assert set(cases) == {"good", "good[seed=4]", "bad", "broken"}, cases
    assert cases["good"].find("failure") is None and cases["good[seed=4]"].find("failure") is None
    bad = cases["bad"].find("failure").text
    assert f"{skills / 'bad.yaml'}:{BAD_LINE}: tasks.com.err_max <= 1e-09: measured " in bad, bad
    assert "over by" in bad and "1 of 2 expectations failed" in bad, bad
    folder = out / "skills" / "bad" / "nominal"
    assert f"run folder: {folder}" in bad
    assert {"metrics.json", "log.csv", "errors.png"} <= {p.name for p in folder.iterdir()}
    broken = cases["broken"].find("failure").text
    assert f"{skills / 'broken.yaml'}:{BROKEN_LINE}:" in broken and "unknown state 'nowhere'" in broken, broken
    assert (out / "skills" / "good" / "case-1" / "case.json").is_file()  # the sweep case ran with its seed
