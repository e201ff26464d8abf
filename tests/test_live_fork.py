"""A live fork (``wbosc replay RUN --fork-at T --live``) of a real headless recording: the recorded
run again to T, then a live engine over real zenoh that goes on exactly where the recording was
(its telemetry matches the recorded poses tick for tick), recorded in ``RUN/fork-live-<T>/``; with
its GUI, a real headless Chromium shows the recorded robot as a ghost at the engine's time and the
recorded curves dashed beside the live ones."""

from __future__ import annotations

import re
import subprocess
from pathlib import Path

import numpy as np
import pytest
from live_helpers import Probe, Process, endpoint, free_port, new_session, wait_until, wbosc
from playwright import sync_api
from test_gui_browser import UPLOT_SERIES, browser_page, require_chromium
from test_replay_browser import NODE_POSITION, _set_time

from wbosc.behaviors.format.loader import load_skill
from wbosc.behaviors.headless.run import HeadlessOptions, run_skill
from wbosc.behaviors.live.service import POSE_DECIMALS
from wbosc.behaviors.recording.reader import Recording

REACH = Path(__file__).resolve().parents[1] / "yaml_skills" / "reach.yaml"
FORK_AT = 0.6  # in 'look', before 'lift' (0.673 s): the live engine must take that transition itself
HAND = "right_wrist_yaw_link"  # the body of the right hand
RECORDED_S = 3.0  # the original run: long enough that a probe's first telemetry (~1 s late) is still in it
LIVE_S = 2.0  # the live fork, in simulated seconds


@pytest.fixture(scope="module")
def original(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("original")
    run_skill(load_skill(REACH), HeadlessOptions(REACH, duration=RECORDED_S, out=out, plots=False, quiet=True,
                                                 record_mesh_cell=0.02))  # light enough for software WebGL
    return out


def _live_fork(original: Path, port: int, session: str, *options: str) -> Process:
    return Process([*wbosc("replay"), str(original), "--fork-at", str(FORK_AT), "--live", "--listen", endpoint(port),
                    "--session", session, *options])


def _samples(path: Path) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Ticks, torques and body positions of a recording's samples."""
    with Recording.open(path) as recording:
        blocks = recording.blocks()
        return tuple(np.concatenate([b.arrays[key] for b in blocks]) for key in ("tick", "tau", "body_pos"))


def test_a_live_fork_goes_on_from_the_recorded_state_and_is_recorded(original: Path) -> None:
    """No edit: from the fork point on, the live engine is the recorded run, continued. Its own
    recording has the original's torques bit for bit on the ticks both sampled, and its telemetry
    (poses rounded for the wire) the original's poses on recorded ticks."""
    port, session = free_port(), new_session()
    engine = _live_fork(original, port, session, "--no-gui", "--duration", str(LIVE_S))
    probe = Probe(port, session)
    try:
        said = engine.wait_line("live from t = ", 90.0)
        assert "live from t = 0.600 s in 'look'" in said and "6 physics checkpoints matched" in engine.output()
        assert probe.link.wait_engine(30.0), engine.output()
        assert wait_until(lambda: not engine.alive(), 60.0), "the fork did not stop after --duration"
        assert engine.stop() == 0, engine.output()
    finally:
        probe.close()
        engine.stop()
    telemetry = probe.telemetry
    assert telemetry and all(m["time"] >= FORK_AT for m in telemetry)  # from the fork point, not the start
    assert telemetry[-1]["time"] == pytest.approx(FORK_AT + LIVE_S, abs=0.03)
    with Recording.open(original) as recording:  # through the recorded transitions, to the state recorded then
        assert telemetry[-1]["state"] == recording.frame(telemetry[-1]["time"]).state != "look"
    forked = original / f"fork-live-{FORK_AT:.3f}"
    with Recording.open(forked) as recording:
        assert recording.start_time == pytest.approx(FORK_AT, abs=0.006) and recording.info["mode"] == "live"
    ticks, tau, _ = _samples(original)
    fork_ticks, fork_tau, _ = _samples(forked)
    common, mine, theirs = np.intersect1d(fork_ticks, ticks, return_indices=True)
    assert len(common) >= 300 and common[0] <= 610  # 0.6-2.6 s, sampled on both sides
    assert np.array_equal(fork_tau[mine], tau[theirs])  # float64 torques, bit for bit
    compared = 0
    with Recording.open(original) as recording:
        for message in telemetry:
            if message["time"] > recording.end_time:
                break
            frame = recording.frame(message["time"])
            if abs(frame.time - message["time"]) > 1e-9:  # not a recorded sample's tick
                continue
            np.testing.assert_allclose(message["bodies"]["pos"], frame.cells["body_pos"],
                                       atol=2 * 10.0 ** -POSE_DECIMALS)
            compared += 1
    assert compared >= 1, [m["time"] for m in telemetry[:10]]


def test_the_live_fork_gui_draws_the_recording_over_the_engine(original: Path) -> None:
    require_chromium()
    port, session = free_port(), new_session()
    engine = _live_fork(original, port, session, "--port", str(free_port()))
    probe = Probe(port, session)
    try:
        url = engine.wait_line("GUI: http://127.0.0.1:", 120.0).split()[1]
        assert probe.link.wait_engine(30.0), engine.output()
        paused = probe.link.send_command("pause")  # hold the engine inside the recorded time
        assert probe.answer(paused, 10.0)["kind"] == "ack"
        at = probe.wait_telemetry(lambda m: m.get("paused"), 10.0)["time"]
        assert at < RECORDED_S
        with Recording.open(original) as recording:
            index, mesh = next((i, m) for i, m in enumerate(recording.meshes()) if m.name == HAND)
            expected = recording.frame(at).cells["body_pos"][index]
        with browser_page(url, timeout_ms=60000) as page:
            ghost = f"/ghost/{mesh.body_id}_{mesh.name}"
            assert wait_until(lambda: (p := page.evaluate(NODE_POSITION, ghost)) is not None
                              and np.allclose(p, expected, atol=1e-4), 90.0), page.evaluate(NODE_POSITION, ghost)
            sync_api.expect(page.get_by_text("drawn against the recording").first).to_be_visible(timeout=30000)
            assert wait_until(lambda: any("left_foot (recorded)" in chart["labels"] and "left_foot" in chart["labels"]
                                          for chart in page.evaluate(UPLOT_SERIES, "contact normal force")), 60.0)
    finally:
        probe.close()
        engine.stop()


def test_go_live_from_here_in_the_replay_starts_a_live_fork_with_its_gui(original: Path) -> None:
    """The replay's button: the live fork starts in a process of its own (it outlives the replay)
    and the replay says where its GUI is; that GUI shows the engine and the recording's ghost."""
    require_chromium()
    replay = Process([*wbosc("replay"), str(original), "--port", str(free_port())])
    try:
        url = replay.wait_line("replay: http://127.0.0.1:", 90.0).split()[1]
        with browser_page(url, timeout_ms=60000) as page:
            sync_api.expect(page.get_by_text("Timeline").first).to_be_visible(timeout=120000)
            _set_time(page, FORK_AT)
            page.get_by_role("button", name="Go live from here").click()
            note = page.get_by_text("open http://127.0.0.1:").first
            sync_api.expect(note).to_be_visible(timeout=120000)
            text = note.inner_text()
            live_url = text.split("open ", 1)[1].split()[0]
            shown = re.search(r"live from t = (\d+\.\d+) s", text)
            assert shown and abs(float(shown[1]) - FORK_AT) < 0.01, text  # the replay's sample at that time
        with browser_page(live_url, timeout_ms=60000) as live:
            sync_api.expect(live.get_by_text("drawn against the recording").first).to_be_visible(timeout=120000)
        log = (original / f"fork-live-{shown[1]}.log").read_text()
        assert re.search(r"live from t = 0\.59\d s in 'look'", log) and "GUI: http://127.0.0.1:" in log, log
    finally:
        replay.stop()
        fork = f"replay {original / 'recording.mcap'} --fork-at"
        subprocess.run(["pkill", "-f", fork], check=False)  # the live fork runs in a session of its own


def test_live_needs_a_fork_time(original: Path) -> None:
    done = subprocess.run([*wbosc("replay"), str(original), "--live"], capture_output=True, text=True, timeout=120)
    assert done.returncode == 2 and "--live needs --fork-at T" in done.stderr
