"""``wbosc teleop`` against a real engine process over real zenoh sessions."""

from __future__ import annotations

import os
import pty
import subprocess
import time

import numpy as np
import pytest
from live_helpers import attach_probe, free_port, new_session, start_engine, wait_until, wbosc, write_demo_skill

from wbosc.behaviors.live.zenoh_session import endpoint


@pytest.fixture(scope="module")
def engine(tmp_path_factory):
    skill = write_demo_skill(tmp_path_factory.mktemp("teleop"))
    port, session = free_port(), new_session()
    process = start_engine(skill, port, session)
    probe = attach_probe(process, port, session)
    yield probe, port, session
    probe.close()
    process.stop()


def _teleop(port: int, session: str, *args: str) -> subprocess.CompletedProcess:
    return subprocess.run([*wbosc("teleop"), "--connect", endpoint(port), "--session", session, *args],
                          capture_output=True, text=True, timeout=60)


def test_send_keys_moves_the_object_in_simulation(engine):
    probe, port, session = engine
    before = probe.latest["objects"]["target"]["pos"]
    result = _teleop(port, session, "--step", "0.02", "--send", "U", "u", "I")
    assert result.returncode == 0, result.stdout + result.stderr
    assert result.stdout.count("moved 'target'") == 3
    moved = probe.wait_telemetry(lambda m: m["objects"]["target"]["pos"][2] > before[2] + 0.039)["objects"]["target"]
    assert moved["pos"] == pytest.approx([before[0] + 0.02, before[1], before[2] + 0.04], abs=1e-6)


def test_interval_spaces_the_keys_on_the_engine_clock(engine):
    probe, port, session = engine
    seen = len(probe.telemetry)
    result = _teleop(port, session, "--interval", "0.3", "--send", "J", "J", "J")
    assert result.returncode == 0, result.stderr

    def moves() -> list[float]:
        """Engine times at which telemetry shows the target moved (since the keys were sent)."""
        stream = [(m["time"], m["objects"]["target"]["pos"][1]) for m in probe.telemetry[seen:]]
        return [t for (t, y), (_, y_before) in zip(stream[1:], stream) if y != y_before]

    # the last key's move reaches telemetry a tick or so after the teleop command has exited
    assert wait_until(lambda: len(moves()) >= 3, 10.0), moves()
    assert len(moves()) == 3
    assert min(np.diff(moves())) > 0.27  # 0.3 s of engine time apart (telemetry every 20 ms)


def test_yaw_keys_rotate_the_object(engine):
    probe, port, session = engine
    result = _teleop(port, session, "--yaw-step", "0.2", "--send", "N")
    assert result.returncode == 0, result.stderr
    quat = probe.wait_telemetry(lambda m: abs(m["objects"]["target"]["quat"][3]) > 0.05)["objects"]["target"]["quat"]
    assert quat[3] == pytest.approx(0.0998, abs=2e-3)  # sin(0.1): 0.2 rad about z


def test_bad_inputs_are_reported(engine):
    probe, port, session = engine
    rejected = probe.latest["rejected"]
    unknown_key = _teleop(port, session, "--send", "W")
    assert unknown_key.returncode == 1 and "unknown teleop key" in unknown_key.stderr
    unknown_target = _teleop(port, session, "--target", "table", "--send", "U")
    assert unknown_target.returncode == 1 and "not teleoperable" in unknown_target.stderr
    too_big = _teleop(port, session, "--step", "5", "--send", "U")
    assert too_big.returncode == 1 and "out of range" in too_big.stderr
    assert probe.latest["rejected"] == rejected  # refused by the client, nothing reached the engine


def test_no_engine_is_reported():
    result = _teleop(free_port(), new_session(), "--wait", "1", "--send", "U")
    assert result.returncode == 2 and "no wbosc engine" in result.stderr


def test_interactive_raw_keys_from_a_terminal(engine):
    probe, port, session = engine
    before = probe.latest["objects"]["target"]["pos"]
    controller, terminal = pty.openpty()
    client = subprocess.Popen([*wbosc("teleop"), "--connect", endpoint(port), "--session", session, "--step", "0.03"],
                              stdin=terminal, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    os.close(terminal)
    try:
        assert wait_until(lambda: probe.latest["clients"] >= 2, 20.0)
        time.sleep(0.5)  # the client reads the skill and switches the terminal to cbreak mode
        os.write(controller, b"j")  # +y, no Enter: raw key
        moved = probe.wait_telemetry(lambda m: m["objects"]["target"]["pos"][1] > before[1] + 0.029, 10.0)
        assert moved["objects"]["target"]["pos"][1] == pytest.approx(before[1] + 0.03, abs=1e-6)
        os.write(controller, b"q")
        assert client.wait(timeout=10) == 0
        assert "teleop 'target'" in client.stdout.read()
    finally:
        if client.poll() is None:
            client.kill()
        os.close(controller)
