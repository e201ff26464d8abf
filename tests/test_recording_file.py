"""The run recording (recording.mcap): what a real headless run recorded reads back equal, a killed
run's file opens, malformed block messages are refused, a live recording is finished off the
servo thread."""

from __future__ import annotations

import os
import signal
import subprocess
import time
from pathlib import Path

import numpy as np
import pytest
from live_helpers import attach_probe, free_port, new_session, start_engine, wbosc, write_demo_skill

from wbosc.behaviors.format.loader import load_skill
from wbosc.behaviors.headless.run import HeadlessOptions, run_skill
from wbosc.behaviors.live.recordings import START_INTERVAL, LiveRecordings
from wbosc.behaviors.recording.blocks import BlockBuilder, BlockError, Column, decode
from wbosc.behaviors.recording.reader import Recording
from wbosc.behaviors.runtime.runner import BehaviorRunner

REPO = Path(__file__).resolve().parents[1]
REACH = REPO / "yaml_skills" / "reach.yaml"


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    """reach.yaml for 1 s (its first transition at 0.67 s), every tick recorded, and what each tick
    really sent, taken from the runner as it ran."""
    out = tmp_path_factory.mktemp("recorded")
    ticks: list[tuple[float, str, np.ndarray, np.ndarray]] = []

    def probe(runner):
        ticks.append((runner.time, runner.current_state, runner.last_torques.copy(), runner.robot.q.copy()))

    run = run_skill(load_skill(REACH), HeadlessOptions(REACH, duration=1.0, out=out, plots=False, quiet=True,
                                                       record_every=1), probe=probe)
    return run, ticks


def test_what_was_recorded_reads_back_equal(recorded):
    run, ticks = recorded
    with Recording.open(run.out) as recording:
        assert recording.complete and recording.damaged == 0
        assert recording.info["skill"] == "reach" and recording.info["every"] == 1
        assert recording.skill_text == REACH.read_text()
        blocks = recording.blocks()
        tau = np.concatenate([block.arrays["tau"] for block in blocks])
        times = np.concatenate([block.arrays["time"] for block in blocks])
        q = np.concatenate([block.arrays["q"] for block in blocks])
        states = [block.layout["state"] for block in blocks for _ in range(block.count)]
        assert recording.sample_count == len(ticks) == len(tau) == 1000
        assert np.array_equal(tau, np.array([t[2] for t in ticks]))  # float64, bit for bit
        assert np.array_equal(times, np.array([t[0] for t in ticks]))
        assert np.array_equal(q, np.array([t[3] for t in ticks], dtype=np.float32))
        assert states == [t[1] for t in ticks]
        assert [(t["time"], t["from"], t["to"], t["cause"]) for t in recording.transitions] == \
            [(r.time, r.from_state, r.to_state, r.cause) for r in run.runner.log]
        assert [t["to"] for t in recording.transitions] == ["look", "lift"]
        assert len(recording.meshes()) == len(run.runner.plant.drawn_body_ids()) > 30
        frame = recording.frame(0.5)  # the sample at a time: the last one at or before it
        assert frame.time == pytest.approx(0.5) and frame.state == "look" and frame.index == 499
        assert np.array_equal(frame.cells["tau"], ticks[499][2])
        assert recording.frame(0.9).state == "lift"
        errors = [line["errors"]["gaze"] for line in recording.overview if "gaze" in line["errors"]]
        assert max(errors) == pytest.approx(float(np.max(np.concatenate(
            [b.arrays["err:gaze"] for b in blocks if "err:gaze" in b.arrays]))))


def test_a_killed_run_leaves_a_readable_recording(tmp_path):
    out = tmp_path / "killed"
    process = subprocess.Popen([*wbosc("run"), str(REACH), "--headless", "--out", str(out), "--quiet",
                                "--duration", "60"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                               start_new_session=True)
    try:
        deadline = time.monotonic() + 240
        while time.monotonic() < deadline and _recorded_seconds(out / "recording.mcap") < 0.5:
            time.sleep(0.5)  # chunks of about a second each
    finally:
        os.killpg(process.pid, signal.SIGKILL)
        process.wait()
    with Recording.open(out) as recording:
        assert not recording.complete
        assert recording.info["skill"] == "reach" and recording.transitions[0]["to"] == "look"
        assert recording.sample_count > 0 and recording.end_time > 0.1
        frame = recording.frame(recording.end_time / 2)
        assert frame.state in ("look", "lift", "reach") and np.all(np.isfinite(frame.cells["tau"]))
        assert recording.frame(recording.end_time).index == recording.sample_count - 1


def _recorded_seconds(path: Path) -> float:
    """How much of a run the file being written holds already (0 before its first chunk)."""
    try:
        with Recording.open(path) as recording:
            return recording.end_time
    except (ValueError, OSError):
        return 0.0


def test_blocks_round_trip_and_malformed_ones_are_refused():
    builder = BlockBuilder({"state": "s"},
                           [Column("time", "<f8"), Column("x", "<f4", (2, 3)), Column("k", "|i1", (4,))], 3)
    rng = np.random.default_rng(0)
    for _ in range(2):
        row = builder.row()
        row["time"][0], row["x"][:], row["k"][:] = rng.random(), rng.random((2, 3)), rng.integers(-1, 2, 4)
    block = decode(builder.encode())
    assert block.count == 2 and block.layout == {"state": "s"}
    for name in ("time", "x", "k"):
        assert np.array_equal(block.arrays[name], builder.arrays[name][:2])
    payload = builder.encode()
    for bad in (b"nope" + payload[4:], payload[:20], payload[:-3], payload[:8] + b"[" + payload[9:]):
        with pytest.raises(BlockError):
            decode(bad)


def test_a_live_run_records_commands_as_they_were_applied(tmp_path):
    out = tmp_path / "live"
    port, session = free_port(), new_session()
    engine = start_engine(write_demo_skill(tmp_path), port, session, "--record", "--out", str(out))
    probe = attach_probe(engine, port, session)
    try:
        assert probe.wait_telemetry(lambda m: m.get("recording") == str(out / "recording.mcap"), 10.0)
        go = probe.answer(probe.link.send_command("event", name="go"), 20.0)
        bad = probe.answer(probe.link.send_command("force_transition", to="nowhere"), 20.0)
        assert go["kind"] == "ack" and bad["kind"] == "rejected"
        probe.wait_telemetry(lambda m: m["state"] == "reach" and m["time_in_state"] > 0.05, 60.0)
        stopped = probe.answer(probe.link.send_command("record", on=False), 60.0)
        assert stopped["kind"] == "ack" and "recording finished" in stopped["message"]
        assert probe.wait_telemetry(lambda m: m.get("recording") is None, 10.0)
    finally:
        probe.close()
        engine.stop()
    with Recording.open(out) as recording:
        assert recording.complete and recording.info["mode"] == "live"
        commands = [(e["op"], e["outcome"]) for e in recording.events if e["kind"] == "cmd"]
        assert commands[:2] == [("event", "ack"), ("force_transition", "rejected")]
        applied = next(e for e in recording.events if e.get("op") == "event")
        entered = next(t for t in recording.transitions if t["to"] == "reach")
        assert entered["tick"] == applied["tick"]  # the event took effect in the tick it was applied before
        assert recording.frame(recording.end_time).state == "reach"


def test_a_live_recording_is_finished_off_the_servo_thread_and_starts_are_rate_limited(tmp_path):
    """``LiveRecordings`` (what the live engine's ``record`` command drives), on a real runner: a
    stop returns at once and its answer comes when the writer thread has written the file (which
    then opens complete); a start while a file is still being written, or within START_INTERVAL of
    the last start, is refused with the reason, so a flood of record on/off bounds threads and disk."""
    runner = BehaviorRunner(load_skill(write_demo_skill(tmp_path)), seed=0)
    answers: list[tuple[str, str]] = []
    recordings = LiveRecordings(runner, tmp_path / "out", 5,
                                lambda message_id, text: answers.append((message_id, text)))
    first = recordings.start()
    for _ in range(200):
        recordings.active.record(runner.tick())
    began = time.perf_counter()
    assert recordings.stop(answer="off-1") == first
    assert time.perf_counter() - began < 0.05  # measured ~0.01 ms: the writer thread finishes the file
    assert recordings.active is None and answers == []
    with pytest.raises(ValueError, match="still being written|started .* ago"):
        recordings.start()
    deadline = time.monotonic() + 30.0
    while recordings.finishing and time.monotonic() < deadline:
        recordings.answer_finished()
        time.sleep(0.01)
    assert answers == [("off-1", f"recording finished: {first}")]
    with Recording.open(first) as recording:
        assert recording.complete and recording.end_time > 0.15
    with pytest.raises(ValueError, match=r"started \d\.\d s ago: wait 2 s between starts"):
        recordings.start()  # the file is written, but the last start was under START_INTERVAL ago
    time.sleep(START_INTERVAL)
    second = recordings.start()
    assert second != first and second.name == "recording-2.mcap"
    recordings.close()
    with Recording.open(second) as recording:
        assert recording.complete
