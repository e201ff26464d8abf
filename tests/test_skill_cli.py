"""`wbosc validate` and `wbosc schema` as a user runs them (through this interpreter), and the
installed ``wbosc`` console script itself."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
from console import WBOSC

from wbosc.behaviors.cli import COMMANDS, main

REPO = Path(__file__).resolve().parents[1]
SKILLS = sorted(str(p) for p in (REPO / "yaml_skills").glob("*.yaml"))


def run(*args: str, cwd: Path | None = None) -> subprocess.CompletedProcess:
    result = subprocess.run(
        [*WBOSC, *args], capture_output=True, text=True, timeout=120, cwd=cwd,
        env={**os.environ, "PYTHONWARNINGS": "ignore"},
    )
    assert "Traceback" not in result.stdout + result.stderr, result.stdout + result.stderr
    return result


def test_console_script_is_installed_and_runs_the_cli() -> None:
    """``pip install -e .`` (``make install``) puts a ``wbosc`` script beside this interpreter that
    runs the same CLI as ``python -m wbosc.gui.cli`` (what every other test calls)."""
    script = Path(sys.executable).parent / "wbosc"
    assert script.is_file(), f"{script} is missing: the package is not installed (make install)"
    installed = subprocess.run([str(script), "--help"], capture_output=True, text=True, timeout=120)
    assert installed.returncode == 0, installed.stderr
    assert installed.stdout == run("--help").stdout
    assert "validate" in installed.stdout and "run" in installed.stdout


def test_validate_shipped_skills_ok() -> None:
    result = run("validate", *SKILLS)
    assert result.returncode == 0, result.stderr
    # every shipped skill validates without a warning, but for reach_beyond's deliberate
    # out-of-reach goal (seed Fig. 10)
    assert result.stdout.splitlines() == [f"{path}: ok (1 warning)" if path.endswith("reach_beyond.yaml")
                                          else f"{path}: ok" for path in SKILLS]
    assert [line.split(": warning: ")[0].rsplit(":", 2)[0] for line in result.stderr.splitlines()] == \
        [path for path in SKILLS if path.endswith("reach_beyond.yaml")]


def test_validate_broken_files(tmp_path: Path) -> None:
    files = {
        "typo.yaml": (REPO / "yaml_skills" / "reach.yaml").read_text().replace("type: gaze", "type: gaez"),
        "tag.yaml": "robot: !!python/object/apply:os.system ['true']\n",
        "empty.yaml": "",
        "bomb.yaml": "a: &a [1,1,1,1,1,1,1,1,1,1]\n" + "".join(
            f"b{i}: &b{i} [{', '.join([f'*b{i - 1}' if i else '*a'] * 10)}]\n" for i in range(8)),
        "deep.yaml": "a: " + "[" * 5000 + "]" * 5000 + "\n",
        "list.yaml": "- 1\n",
        "syntax.yaml": "robot: [g1\n",
    }
    paths = []
    for name, text in files.items():
        path = tmp_path / name
        path.write_text(text)
        paths.append(path)
    binary = tmp_path / "binary.yaml"
    binary.write_bytes(bytes(range(256)) * 4)
    paths += [binary, tmp_path / "missing.yaml", tmp_path]
    result = run("validate", *map(str, paths), SKILLS[0])
    assert result.returncode == 1
    lines = result.stderr.splitlines()
    for path in paths:  # every bad file has at least one located error line
        assert any(line.startswith(f"{path}:") and ": error: " in line for line in lines), (path, lines)
    assert all(line.split(":")[1].isdigit() and line.split(":")[2].isdigit() for line in lines), lines
    assert "did you mean 'gaze'?" in result.stderr
    assert result.stdout.splitlines() == [f"{SKILLS[0]}: ok"]  # the good one is still checked


def test_validate_quiet_and_warnings(tmp_path: Path) -> None:
    text = (REPO / "yaml_skills" / "stand.yaml").read_text().replace("initial_state: settle", "initial_state: lower")
    path = tmp_path / "warn.yaml"
    path.write_text(text)
    result = run("validate", str(path))
    assert result.returncode == 0
    assert result.stdout.strip().startswith(f"{path}: ok (")
    assert "warning: state 'settle' is unreachable" in result.stderr
    assert run("validate", "-W", str(path)).returncode == 1
    quiet = run("validate", "-q", "--no-warnings", str(path))
    assert quiet.returncode == 0 and quiet.stdout == "" and quiet.stderr == ""


def test_usage_errors_exit_2() -> None:
    assert run().returncode == 2
    assert run("validate").returncode == 2
    assert run("frobnicate").returncode == 2


def test_schema_command(tmp_path: Path) -> None:
    result = run("schema")
    assert result.returncode == 0
    schema = json.loads(result.stdout)
    assert schema["title"] == "wbosc skill"
    out = tmp_path / "schema.json"
    assert run("schema", "--robot", "g1", "-o", str(out)).returncode == 0
    with_robot = json.loads(out.read_text())
    assert with_robot["definitions"]["contact"]["enum"] == ["left_foot", "left_hand", "left_hand_flat", "right_foot",
                                                           "right_hand", "right_hand_flat"]
    assert run("schema", "--robot", "nobody").returncode == 2


def test_main_in_process(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["validate", *SKILLS]) == 0
    assert capsys.readouterr().out.count(": ok") == len(SKILLS)


def test_commands_registry_shape() -> None:
    names = [c.name for c in COMMANDS]
    assert names[:2] == ["validate", "schema"] and len(set(names)) == len(names)


def test_the_command_line_is_built_without_the_engine() -> None:
    """Building every command's arguments (what `wbosc --help` and each command do first) imports
    no physics, model or runner: `wbosc --help` takes a fraction of a second. It took 1.9 s while
    the experiments were imported to list their names."""
    code = ("import sys; from wbosc.behaviors.cli import build_parser; build_parser(); "
            "print([m for m in ('wbosc.behaviors.runtime.runner', 'mujoco', 'pinocchio', 'numba') "
            "if m in sys.modules])")
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert result.stdout.strip() == "[]", result.stdout
