"""``wbosc replay`` in a real headless Chromium on the recording of a real headless run: the timeline
moves the robot, the state-machine graph follows the time, the transition buttons jump."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from live_helpers import Process, free_port, wait_until, wbosc
from playwright import sync_api
from test_gui_browser import browser_page, require_chromium

from wbosc.behaviors.format.loader import load_skill
from wbosc.behaviors.headless.run import HeadlessOptions, run_skill
from wbosc.behaviors.recording.reader import Recording

REACH = Path(__file__).resolve().parents[1] / "yaml_skills" / "reach.yaml"
HAND = "right_wrist_yaw_link"  # the body of the right hand (the rubber hand is fused into it)
#: Where the browser keeps a scene node's pose (viser's E2E hooks).
NODE_POSITION = """(name) => { const pose = window.__viserMutable && window.__viserMutable.nodePoseData[name];
  return pose ? Array.from(pose.position) : null; }"""
#: From now, the page's clock when a scene node first holds a position (checked every animation
#: frame): ``window.__wboscSeen`` minus ``window.__wboscAsked`` is the time from the input to the
#: pose in the browser, measured by the browser.
WATCH_POSE = """([name, expected]) => { window.__wboscAsked = performance.now(); window.__wboscSeen = null;
  const check = () => { const pose = window.__viserMutable && window.__viserMutable.nodePoseData[name];
    if (pose && Math.hypot(...Array.from(pose.position).map((v, i) => v - expected[i])) < 1e-4) {
      window.__wboscSeen = performance.now(); } else { requestAnimationFrame(check); } };
  requestAnimationFrame(check); }"""


@pytest.fixture(scope="module")
def replay(tmp_path_factory):
    """reach.yaml for 1.5 s (look, then lift from 0.67 s: the hand rises), replayed on a free port."""
    require_chromium()
    out = tmp_path_factory.mktemp("replayed")
    run_skill(load_skill(REACH), HeadlessOptions(REACH, duration=1.5, out=out, plots=False, quiet=True,
                                                 record_mesh_cell=0.02))  # light enough for software WebGL
    process = Process([*wbosc("replay"), str(out), "--port", str(free_port())])
    try:
        url = process.wait_line("replay: http://127.0.0.1:", 90.0).split()[1]
        yield out, url
    finally:
        process.stop()


@pytest.fixture(scope="module")
def page(replay):
    with browser_page(replay[1], timeout_ms=60000) as page:  # software WebGL on a shared 2-core machine
        sync_api.expect(page.get_by_text("Timeline").first).to_be_visible(timeout=120000)
        yield page


def _hand_node(out: Path) -> tuple[str, int]:
    with Recording.open(out) as recording:
        index, mesh = next((i, m) for i, m in enumerate(recording.meshes()) if m.name == HAND)
    return f"/world/{mesh.body_id}_{mesh.name}", index


def _set_time(page, seconds: float) -> None:
    label = page.get_by_text("time (s)", exact=True).first
    slider = page.locator(f"[id='{label.get_attribute('for')}']")
    slider.locator("xpath=..").locator("input.mantine-NumberInput-input").fill(f"{seconds:g}")


def _position(page, node: str) -> np.ndarray | None:
    found = page.evaluate(NODE_POSITION, node)
    return None if found is None else np.array(found)


def _active_state(page) -> sync_api.Locator:
    return page.locator("svg.wbosc-state-graph g.state.active")


def test_the_slider_moves_the_robot_and_the_graph_shows_the_state_of_that_time(page, replay):
    out, _ = replay
    node, index = _hand_node(out)
    with Recording.open(out) as recording:
        early, late = (recording.frame(t).cells["body_pos"][index] for t in (0.2, 1.45))
    assert np.linalg.norm(late - early) > 0.02  # the hand rose between the two times
    for seconds, expected, state in ((0.2, early, "look"), (1.45, late, "lift"), (0.2, early, "look")):
        page.evaluate(WATCH_POSE, [node, expected.tolist()])
        _set_time(page, seconds)
        assert wait_until(lambda: page.evaluate("window.__wboscSeen") is not None, 20.0), \
            (seconds, _position(page, node), expected)
        latency = page.evaluate("window.__wboscSeen - window.__wboscAsked")
        print(f"replay scrub to {seconds} s: the browser had the new hand pose {latency:.0f} ms after the input "
              "(browser clock; typing the time included)")
        sync_api.expect(_active_state(page)).to_have_attribute("data-state", state, timeout=20000)
        sync_api.expect(page.get_by_text("t = ").first).to_contain_text(f"state {state}", timeout=20000)


def test_the_transition_log_jumps_to_a_transition(page):
    _set_time(page, 0.1)
    sync_api.expect(_active_state(page)).to_have_attribute("data-state", "look", timeout=20000)
    page.get_by_role("button", name="next transition ▶").click()
    sync_api.expect(page.get_by_text("t = ").first).to_contain_text("state lift", timeout=20000)
    sync_api.expect(page.get_by_text("t = ").first).to_contain_text("t = 0.67", timeout=20000)
    sync_api.expect(_active_state(page)).to_have_attribute("data-state", "lift", timeout=20000)
