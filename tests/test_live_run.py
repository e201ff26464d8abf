"""``wbosc run SKILL.yaml`` (the default, live path): engine plus GUI child, URL printed, clean exit;
and ``wbosc bench --latency`` numbers over real zenoh sessions."""

from __future__ import annotations

import os
import signal
import socket
import sys
import urllib.request

from live_helpers import Process, free_port, new_session, wait_until, write_demo_skill

from wbosc.behaviors.live.zenoh_session import endpoint
from wbosc.gui.latency_bench import DEFAULT_SKILL, measure


def test_run_starts_engine_and_gui_and_says_which_port(tmp_path):
    skill = write_demo_skill(tmp_path)
    taken = socket.socket()
    taken.bind(("127.0.0.1", 0))
    taken.listen()
    port = taken.getsockname()[1]
    run = Process([sys.executable, "-m", "wbosc.gui.cli", "run", str(skill), "--port", str(port),
                   "--listen", endpoint(free_port()), "--session", new_session()])
    try:
        line = run.wait_line("GUI: http://127.0.0.1:", 60.0)
        assert f"port {port} was taken; using" in line
        url = line.split()[1]
        assert url != f"http://127.0.0.1:{port}"
        with urllib.request.urlopen(url, timeout=10) as response:
            assert response.status == 200 and b"<html" in response.read().lower()
        assert "engine: skill 'gui_demo'" in run.output()
        os.kill(run.popen.pid, signal.SIGTERM)  # the engine process only: it must stop its GUI child
        assert run.popen.wait(timeout=20) == 0
        assert wait_until(lambda: not _listening(url), 5.0), "the GUI child outlived `wbosc run`"
    finally:
        taken.close()
        run.stop()


def test_a_sigkilled_engine_leaves_no_gui_serving(tmp_path):
    run = Process([sys.executable, "-m", "wbosc.gui.cli", "run", str(write_demo_skill(tmp_path)), "--port",
                   str(free_port()), "--listen", endpoint(free_port()), "--session", new_session()])
    try:
        url = run.wait_line("GUI: http://127.0.0.1:", 60.0).split()[1]
        assert _listening(url)
        os.kill(run.popen.pid, signal.SIGKILL)  # the engine only: no cleanup of its own runs
        assert wait_until(lambda: not _listening(url), 10.0), "the GUI child outlived its SIGKILLed engine"
    finally:
        run.stop()
        try:
            os.killpg(run.popen.pid, signal.SIGKILL)  # a GUI child left behind (its group outlives the engine)
        except ProcessLookupError:
            pass


def _listening(url: str) -> bool:
    try:
        urllib.request.urlopen(url, timeout=0.5)
    except OSError:
        return False
    return True


def test_latency_bench_reports_numbers():
    result = measure(DEFAULT_SKILL, 1.5)
    assert result["lost"] == 0 and result["rejected"] == 0 and result["messages"] >= 100
    for key in ("command_ms", "teleop_ms", "round_trip_ms"):
        assert 0.0 < result[key]["median"] <= result[key]["p99"] < 1000.0
    # rates are what the bench reports; asserted here only as a count over the window (at least
    # 30 of the 50 Hz stream's messages per second arrive) and pacing (the engine keeps to real
    # time on an absolute schedule: it runs faster only to catch up after a slow tick, measured up
    # to 1.025 over the 1 s window), which do not depend on how loaded the machine is
    assert result["telemetry_hz"] > 30.0
    assert 0.0 < result["rtf"] <= 1.05
