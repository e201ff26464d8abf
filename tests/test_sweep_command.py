"""``wbosc sweep`` on a local process pool and on a real Ray cluster: the same cases, the same table.

A short standing skill is pushed forward and backward, gently and hard (a sweep file that names it
and replaces its expectations with "no fall, completed"). The installed ``wbosc`` runs it with two
worker processes, then on a Ray head node this test starts (``ray start --head`` with token
authentication, stopped at the end: the processes it started, by their group), and:

* ``--json`` prints the counts and timing keys; the hard pushes fail (the robot falls), the gentle
  ones pass, measured on the plant;
* the table (Parquet and CSV) has one row per case with its parameters, figures and expectation
  outcomes; the summary has the pass rate and the worst case of each figure; a margin map is drawn;
  failed cases keep their run folder (metrics, log, plots, case.json), passed ones do not;
* Ray's table is the pool's, cell for cell (the run folders' paths aside).
"""

from __future__ import annotations

import csv
import json
import os
import secrets
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pyarrow.parquet as pq
import pytest
from console import WBOSC
from standing_skills import standing_skill

SKILL = standing_skill("short_stand", after=0.3) + """\
expect:
  tasks: {com: {err_max: 0.0001}}      # the nominal skill's; the sweep below replaces them
"""
SWEEP = """\
skill: short_stand.yaml
description: pushed at the pelvis, gently and hard
sweep:
  grid:
    push.magnitude: [20, 400]
    push.direction: [forward, backward]
  set: {push.start: 0.1, push.duration: 0.1}
  duration: 1.0
  maps: [{x: push.magnitude, y: push.direction, figure: tasks.com.err_max}]
expect:
  fell: false
  completed: true
"""
ENV = {**os.environ, "PYTHONWARNINGS": "ignore", "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1"}


def _sweep(folder: Path, out: Path, *extra: str, env: dict | None = None) -> dict:
    result = subprocess.run([*WBOSC, "sweep", str(folder / "push.yaml"), "--out", str(out), "--json",
                             *extra], capture_output=True, text=True, timeout=900, env=env or ENV)
    assert "Traceback" not in result.stderr, result.stderr
    assert result.returncode == 1, result.stderr  # some cases failed
    return json.loads(result.stdout.strip().splitlines()[-1])


def _table(out: Path) -> list[dict]:
    rows = pq.read_table(out / "cases.parquet").to_pylist()
    for row in rows:
        row.pop("out")  # where each case's folder is: the only cell that differs between sweeps
    return rows


@pytest.fixture(scope="module")
def folder(tmp_path_factory: pytest.TempPathFactory) -> Path:
    folder = tmp_path_factory.mktemp("sweep")
    (folder / "short_stand.yaml").write_text(SKILL)
    (folder / "push.yaml").write_text(SWEEP)
    return folder


@pytest.fixture(scope="module")
def pool_sweep(folder: Path) -> tuple[Path, dict]:
    out = folder / "pool"
    return out, _sweep(folder, out, "--jobs", "2")


def test_a_sweep_on_the_process_pool(pool_sweep: tuple[Path, dict]) -> None:
    out, report = pool_sweep
    assert {"cases", "passed", "wall_s", "cases_per_s", "workers"} <= set(report)
    assert (report["cases"], report["passed"], report["workers"]) == (4, 2, 2)
    assert report["cases_per_s"] == pytest.approx(4 / report["wall_s"], rel=1e-3)

    rows = pq.read_table(out / "cases.parquet").to_pylist()
    assert [row["case"] for row in rows] == [0, 1, 2, 3]
    assert [(row["param:push.magnitude"], row["param:push.direction"]) for row in rows] == [
        (20.0, "forward"), (20.0, "backward"), (400.0, "forward"), (400.0, "backward")]
    assert [row["passed"] for row in rows] == [True, True, False, False]
    assert [row["fell"] for row in rows] == [False, False, True, True]  # measured on the plant
    assert [row["expect:fell"] for row in rows] == [True, True, False, False]
    assert all(row["param:push.start"] == 0.1 for row in rows)
    assert all(isinstance(row["tasks.com.err_max"], float) for row in rows)
    with open(out / "cases.csv", newline="") as handle:
        assert [row["passed"] for row in csv.DictReader(handle)] == ["True", "True", "False", "False"]

    summary = json.loads((out / "summary.json").read_text())
    assert summary["pass_rate"] == 0.5 and [f["case"] for f in summary["failed"]] == [2, 3]
    worst = summary["worst"]["tasks.com.err_max"]
    assert worst["value"] == max(row["tasks.com.err_max"] for row in rows) and worst["case"] in (2, 3)
    assert (out / "map-push.magnitude-push.direction-tasks.com.err_max.png").stat().st_size > 1000
    for row in rows:
        kept = out / "cases" / str(row["case"])
        assert kept.exists() == (not row["passed"])
        if not row["passed"]:
            assert row["out"] == str(kept)
            assert {"metrics.json", "log.csv", "errors.png", "case.json"} <= {p.name for p in kept.iterdir()}
            assert json.loads((kept / "case.json").read_text())["case"]["push.magnitude"] == 400.0


def _free_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


def _wait_for(port: int, head: subprocess.Popen, log: Path, timeout: float = 180.0) -> None:
    """Until the Ray head's control store accepts connections (its log if it stopped or never did)."""
    deadline = time.monotonic() + timeout
    while True:
        try:
            socket.create_connection(("127.0.0.1", port), timeout=1.0).close()
            return
        except OSError:
            if head.poll() is not None or time.monotonic() > deadline:
                pytest.fail(f"the Ray head did not start:\n{log.read_text()}")
            time.sleep(0.5)


# A Ray head and its workers start for it: about a minute of the fast tier's 11 on 2 cores, so it
# runs in the slow tier (CI runs both).
@pytest.mark.slow
def test_the_same_sweep_on_a_ray_cluster_gives_the_same_table(folder: Path, pool_sweep: tuple[Path, dict],
                                                             tmp_path: Path) -> None:
    pytest.importorskip("ray")
    token = tmp_path / "ray_token"
    token.write_text(secrets.token_hex(32))
    env = {**ENV, "RAY_AUTH_TOKEN_PATH": str(token)}
    port = _free_port()
    # Ray's sockets live under its temporary folder: keep the path short (a socket path has at most 107 bytes)
    ray_temp = Path(tempfile.mkdtemp(prefix="wbosc-ray-", dir="/tmp"))
    log = tmp_path / "ray_head.log"
    with open(log, "w") as handle:
        head = subprocess.Popen(
            [str(Path(sys.executable).parent / "ray"), "start", "--head", "--block", f"--port={port}", "--num-cpus=2",
             "--include-dashboard=false", "--disable-usage-stats", f"--temp-dir={ray_temp}"],
            stdout=handle, stderr=subprocess.STDOUT, env=env, start_new_session=True)
    try:
        _wait_for(port, head, log)
        report = _sweep(folder, folder / "ray", "--ray", f"127.0.0.1:{port}", env=env)
    finally:
        os.killpg(head.pid, signal.SIGTERM)  # the head and every Ray process it started
        try:
            head.wait(timeout=120)
        except subprocess.TimeoutExpired:
            os.killpg(head.pid, signal.SIGKILL)
        shutil.rmtree(ray_temp, ignore_errors=True)
    assert (report["cases"], report["passed"], report["workers"]) == (4, 2, 2)
    assert _table(folder / "ray") == _table(pool_sweep[0])
