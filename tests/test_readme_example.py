"""The README's Python example ("From Python") runs as written and does what it says."""

from __future__ import annotations

import json
import re
import shutil
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).parent.parent


def readme_example() -> str:
    """The first ```python block after the README's "### From Python" heading, verbatim."""
    text = (REPO / "README.md").read_text(encoding="utf-8")
    section = text.split("\n### From Python\n", 1)[1]
    match = re.search(r"```python\n(.*?)```", section, re.S)
    assert match is not None
    return match.group(1)


def test_the_readme_python_example_runs(tmp_path: Path) -> None:
    (tmp_path / "yaml_skills").mkdir()  # the example's relative paths, in a scratch root
    shutil.copy(REPO / "yaml_skills" / "stand.yaml", tmp_path / "yaml_skills" / "stand.yaml")
    result = subprocess.run([sys.executable, "-c", readme_example()], cwd=tmp_path, capture_output=True,
                            text=True, timeout=600)
    assert result.returncode == 0, result.stderr
    out = tmp_path / "runs" / "stand-from-python"
    metrics = json.loads((out / "metrics.json").read_text())
    assert f"final state: {metrics['final_state']} fell: False" in result.stdout
    assert f"CoM error max (m): {metrics['tasks']['com']['err_max']}" in result.stdout
    assert {"metrics.json", "log.csv", "errors.png", "goals.png"} <= {p.name for p in out.iterdir()}
    assert metrics["sim_time_s"] >= 1.5 and not metrics["fell"]
