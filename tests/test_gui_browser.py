"""The browser GUI, driven by Debian Chromium through Playwright, on a real engine process.

Engine (``wbosc run --no-gui``) and GUI (``wbosc gui --connect``) are separate processes joined by
zenoh; a probe session reads the engine's telemetry to check what the GUI did.
"""

from __future__ import annotations

import re
import shutil
from collections.abc import Iterator
from contextlib import contextmanager

import pytest
from live_helpers import (
    Process,
    attach_probe,
    free_port,
    new_session,
    start_engine,
    task,
    wait_until,
    wbosc,
    write_demo_skill,
)
from playwright import sync_api

from wbosc.behaviors.live.zenoh_session import endpoint
from wbosc.gui.contact_view import ESTIMATED_COLOR, MARGIN_COLORS, SENSED_COLOR

CHROMIUM = shutil.which("chromium") or "/usr/bin/chromium"
#: WebGL and compositing both on SwiftShader through ANGLE. With ``--disable-gpu`` instead, the
#: software compositor read every WebGL frame back on the page's main thread (``ReadPixels``,
#: waiting for the GPU thread): measured 90 % of the main thread busy in long tasks at 8.8 frames
#: a second, which is what Playwright's actionability checks wait behind, against 30 % at 4.2
#: frames a second this way (same scene: 72 draw calls, 11,555 triangles).
CHROMIUM_ARGS = ["--no-sandbox", "--use-angle=swiftshader", "--enable-unsafe-swiftshader",
                 "--disable-background-networking", "--disable-component-update",
                 "--disable-sync", "--no-first-run", "--disable-quic"]
#: The real G1 meshes, simplified on a 2 cm grid: fewer triangles for software WebGL on 2 shared
#: cores (coarser grids barely lighten the page: 79 % of its main thread busy at 0.1 m against 93 %
#: at 0.02 m, both with ``--disable-gpu``).
ENGINE_OPTIONS = ("--mesh-cell", "0.02", "--watch")
VIEWPORT = {"width": 1000, "height": 700}


class Setup:
    def __init__(self, tmp_path) -> None:
        self.skill = write_demo_skill(tmp_path)
        self.port, self.session, self.http_port = free_port(), new_session(), free_port()
        self.engine = start_engine(self.skill, self.port, self.session, *ENGINE_OPTIONS)
        self.probe = attach_probe(self.engine, self.port, self.session)
        self.gui = Process([*wbosc("gui"), "--connect", endpoint(self.port), "--session", self.session,
                            "--port", str(self.http_port)])
        try:
            self.url = self.gui.wait_line("GUI: http://127.0.0.1:", 60.0).split()[1]
        except AssertionError:
            self.close()
            raise

    def restart_engine(self) -> None:
        self.engine = start_engine(self.skill, self.port, self.session, *ENGINE_OPTIONS)

    def close(self) -> None:
        self.probe.close()
        for process in (self.gui, self.engine):
            process.stop()


def require_chromium() -> None:
    """The GUI is tested or the suite fails: a machine without the browser must not pass quietly."""
    if not shutil.which(CHROMIUM):
        pytest.fail(f"Debian's chromium is required for the browser tests ({CHROMIUM} not found): "
                    "apt-get install chromium (make test does)", pytrace=False)


@pytest.fixture(scope="module")
def setup(tmp_path_factory):
    require_chromium()
    running = Setup(tmp_path_factory.mktemp("gui"))
    yield running
    running.close()


#: True on the third animation frame that has the robot's meshes in the scene tree (polled once
#: a frame). The first frames that draw them compile their shaders in SwiftShader: one frame took
#: 12 s with three busy processes on this 2-core machine (every other frame 0.3 to 2 s), and CI's
#: was longer than 30 s. Playwright's clicks wait on frames (their "stable" check), so a test that
#: clicks before that frame is over waits for it.
ROBOT_DRAWN = """(prefix) => { const tree = window.__viserSceneTree;
  if (!tree || !Object.keys(tree.getState()).some(name => name.startsWith(prefix))) return false;
  window.__wboscFramesWithRobot = (window.__wboscFramesWithRobot || 0) + 1;
  return window.__wboscFramesWithRobot >= 3; }"""
#: s: how long the first drawing of the robot may take (software WebGL on a loaded machine)
FIRST_DRAW_TIMEOUT = 180.0


@contextmanager
def browser_page(url: str, timeout_ms: float | None = None, robot: bool = True) -> Iterator[sync_api.Page]:
    """Debian's Chromium, headless, on ``url`` (``timeout_ms``: Playwright's default wait).

    With ``robot``, the page is handed over once it has drawn the robot (:data:`ROBOT_DRAWN`)."""
    with sync_api.sync_playwright() as playwright:
        browser = playwright.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS)
        page = browser.new_page(viewport=VIEWPORT)
        if timeout_ms is not None:
            page.set_default_timeout(timeout_ms)
        page.goto(url)
        if robot:
            page.wait_for_function(ROBOT_DRAWN, arg="/world/", polling="raf", timeout=FIRST_DRAW_TIMEOUT * 1000)
        yield page
        browser.close()


@pytest.fixture(scope="module")
def page(setup):
    with browser_page(setup.url) as page:
        yield page


#: The browser's scene nodes under a prefix (viser's E2E hook), with their small props only.
SCENE_NODES = """(prefix) => { const out = {};
  if (!window.__viserSceneTree) return out;  // the page is still loading
  for (const [name, node] of Object.entries(window.__viserSceneTree.getState())) {
    if (!name.startsWith(prefix)) continue;
    const props = {};
    for (const [key, value] of Object.entries(node.message.props)) {
      if (["color", "text", "opacity"].includes(key)) props[key] = value;
      if (key === "colors") props[key] = Array.from(Object.values(value));
    }
    out[name] = {type: node.message.type, props};
  }
  return out; }"""


def _scene_nodes(page, prefix: str) -> dict:
    return page.evaluate(SCENE_NODES, prefix)


def _expect_text(page, text: str, timeout: float = 20.0) -> None:
    sync_api.expect(page.get_by_text(text).first).to_be_visible(timeout=timeout * 1000)


def test_state_panel_shows_the_running_state(page):
    _expect_text(page, "State machine")
    sync_api.expect(page.get_by_text("State:").first).to_contain_text("stand", timeout=20000)
    _expect_text(page, "0. com (com)")
    _expect_text(page, "→ reach when event 'go' · confirm")
    graph = page.locator("svg.wbosc-state-graph")  # the state machine as a graph, the active state filled
    sync_api.expect(graph.locator("g.state.active")).to_have_attribute("data-state", "stand", timeout=20000)
    sync_api.expect(graph.locator("g.state")).to_have_count(len(["stand", "reach"]))


def test_contacts_show_estimated_and_sensed_forces_and_friction_cones_with_margins(page):
    assert wait_until(lambda: "/contacts/labels/right_foot" in _scene_nodes(page, "/contacts"), 20.0)
    assert wait_until(lambda: "friction margin" in _scene_nodes(page, "/contacts")["/contacts/labels/right_foot"]
                      ["props"]["text"], 10.0)
    nodes = _scene_nodes(page, "/contacts")
    for foot in ("left_foot", "right_foot"):
        cone = nodes[f"/contacts/cones/{foot}"]
        assert cone["type"] == "MeshMessage" and cone["props"]["color"] == list(MARGIN_COLORS["ok"])  # standing: room
        text = nodes[f"/contacts/labels/{foot}"]["props"]["text"]
        match = re.fullmatch(rf"{foot}: (\d+) N · friction margin (0\.\d\d)", text)
        assert match and 120 < int(match[1]) < 210 and 0.6 < float(match[2]) <= 0.8, text  # half the weight, μ = 0.8
    colors = nodes["/contacts/forces"]["props"]["colors"]  # 2 estimated arrows, then 2 sensed ones
    assert colors == [*ESTIMATED_COLOR, *ESTIMATED_COLOR, *SENSED_COLOR, *SENSED_COLOR]


def test_kp_number_box_changes_the_engine_gain(page, setup):
    label = page.get_by_text("kp", exact=True).first  # first task row: com, priority 0
    slider = page.locator(f"[id='{label.get_attribute('for')}']")
    box = slider.locator("xpath=..").locator("input.mantine-NumberInput-input")
    box.fill("512")
    changed = setup.probe.wait_telemetry(lambda m: task(m, "com")["gains"]["kp"][0] == 512.0, 10.0)
    assert task(changed, "com")["gains"]["kp"] == [512.0] * 3
    sync_api.expect(slider.get_by_role("slider")).to_have_attribute("aria-valuenow", "512", timeout=10000)


def test_save_gains_button_writes_the_file_and_reports_it(page, setup):
    if task(setup.probe.latest, "com")["gains"]["kp"][0] != 512.0:  # run alone: the kp test's edit, over the wire
        setup.probe.answer(setup.probe.link.send_command("set_gains", task="com", kp=512.0))
        setup.probe.wait_telemetry(lambda m: task(m, "com")["gains"]["kp"][0] == 512.0, 10.0)
    page.get_by_role("button", name="Save gains").click()
    _expect_text(page, "saved gains to gui_demo.yaml", 20.0)  # written off the servo thread, by a helper process
    assert "        kp: 512   # CoM stiffness" in setup.skill.read_text()
    _expect_text(page, "gui_demo.yaml: reloaded", 10.0)  # the engine's hot reload saw the new file


def test_hot_reload_results_appear_as_notifications(page, setup):
    _expect_text(page, "State machine")  # the page is connected: a notification sent before would be missed
    text = setup.skill.read_text()
    setup.skill.write_text(text.replace("type: orientation", "type: orientatoin"))
    try:
        _expect_text(page, "edit rejected", 10.0)
        # the previous test's "reloaded" notice must be gone, or it would pass this check by itself
        sync_api.expect(page.get_by_text("reloaded")).to_have_count(0, timeout=15000)
    finally:  # the later tests restart the engine on this file
        setup.skill.write_text(text)
    sync_api.expect(page.get_by_text("reloaded").last).to_be_visible(timeout=10000)


def test_force_transition_button_changes_the_state(page, setup):
    target = page.locator(f"[id='{page.get_by_text('Target state').first.get_attribute('for')}']")
    target.click()
    page.get_by_role("option", name="reach").click()
    page.get_by_role("button", name="Force transition").click()
    setup.probe.wait_telemetry(lambda m: m["state"] == "reach", 10.0)
    sync_api.expect(page.get_by_text("State:").first).to_contain_text("reach", timeout=10000)
    active = page.locator("svg.wbosc-state-graph g.state.active")
    sync_api.expect(active).to_have_attribute("data-state", "reach", timeout=10000)
    _expect_text(page, "1. pelvis (orientation)")


def test_a_force_task_shows_the_gains_it_has_and_its_ki_reaches_the_engine(page, setup):
    sync_api.expect(page.get_by_text("3. squeeze (dual_hand_tension)", exact=True)).to_be_visible(timeout=20000)
    row = page.get_by_text("3. squeeze (dual_hand_tension)", exact=True).locator("xpath=ancestor::*[.//label][1]")
    labels = [text.strip() for text in row.locator("label").all_inner_texts()]
    assert [label for label in labels if label in ("ki", "kp", "kv", "kd")] == ["ki", "kp", "kv"], labels
    slider = page.locator(f"[id='{row.get_by_text('ki', exact=True).get_attribute('for')}']")
    engine_ki = task(setup.probe.latest, "squeeze")["gains"]["ki"][0]  # the row shows it before we type
    sync_api.expect(slider.get_by_role("slider")).to_have_attribute("aria-valuenow", f"{engine_ki:g}", timeout=10000)
    slider.locator("xpath=..").locator("input.mantine-NumberInput-input").fill("33")
    changed = setup.probe.wait_telemetry(lambda m: task(m, "squeeze")["gains"]["ki"] == [33.0], 20.0)
    sync_api.expect(slider.get_by_role("slider")).to_have_attribute("aria-valuenow", "33", timeout=10000)
    assert set(task(changed, "squeeze")["gains"]) == {"ki", "kp", "kv"}


UPLOT_SERIES = """(title) => Object.values(window.__viserTestpoints.uplots || {})
  .filter(t => t.chart.root.textContent.includes(title))
  .map(t => ({labels: t.chart.series.map(s => s.label), last: t.chart.data.map(d => d[d.length - 1])}))"""


def test_a_tension_slider_squeezes_the_feet_and_the_panel_plots_it_sensed(page, setup):
    label = page.get_by_text("tension left_foot-right_foot (N)", exact=True)
    sync_api.expect(label).to_be_visible(timeout=20000)
    slider = page.locator(f"[id='{label.get_attribute('for')}']")
    slider.locator("xpath=..").locator("input.mantine-NumberInput-input").fill("15")
    # sensed on the soles in MuJoCo, once the request is 15 N (the reach moves the body: the sensed
    # tension can pass 15 N on its own while the reference still ramps up to it)
    setup.probe.wait_telemetry(lambda m: m["tensions"][0]["reference"] == 15.0
                               and abs(m["tensions"][0]["sensed"] - 15.0) < 0.5, 10.0)
    _expect_text(page, "sensed 15.0", 10.0)

    seen: list[dict] = []  # the chart at the moment it matched (later points move on)

    def chart_at_15_newtons() -> bool:  # the chart's latest point: reference and sensed tension at 15 N
        charts = page.evaluate(UPLOT_SERIES, "internal tension (N)")
        if charts and charts[0]["last"][1] == 15.0 and abs(charts[0]["last"][2] - 15.0) < 0.5:
            seen.append(charts[0])
        return bool(seen)

    assert wait_until(chart_at_15_newtons, 10.0)
    assert seen[0]["labels"] == ["t (s)", "left_foot-right_foot reference", "left_foot-right_foot sensed"]
    # every internal-force coordinate as a task row (reference, model, sensed, correction) and the
    # request's feasibility: the tension row shows the 15 N requested
    row = page.get_by_text("tension:left_foot-right_foot", exact=True).locator("xpath=..")
    sync_api.expect(row).to_contain_text("15.00", timeout=10000)
    sync_api.expect(page.get_by_text("normal_moment:left_foot", exact=True)).to_be_visible(timeout=10000)
    _expect_text(page, "feasible", 10.0)


def test_an_internal_force_gain_slider_reaches_the_engine(page, setup):
    label = page.get_by_text("feedback ki", exact=True)
    sync_api.expect(label).to_be_visible(timeout=20000)
    slider = page.locator(f"[id='{label.get_attribute('for')}']")
    before = setup.probe.latest["internal_forces"]["gains"]
    engine_ki = before["ki"]  # the slider shows it before we type
    sync_api.expect(slider.get_by_role("slider")).to_have_attribute("aria-valuenow", f"{engine_ki:g}", timeout=10000)
    slider.locator("xpath=..").locator("input.mantine-NumberInput-input").fill("12")
    changed = setup.probe.wait_telemetry(lambda m: m["internal_forces"]["gains"]["ki"] == 12.0, 20.0)
    assert changed["internal_forces"]["gains"]["kp"] == before["kp"]  # only the slider moved was sent
    sync_api.expect(slider.get_by_role("slider")).to_have_attribute("aria-valuenow", "12", timeout=10000)


def test_teleop_hotkey_moves_the_object_in_simulation(page, setup):
    before = setup.probe.latest["objects"]["target"]["pos"]
    page.mouse.click(300, 650)  # focus the 3D view, below where notifications stack (top left)
    assert page.evaluate("document.activeElement.tagName") not in ("INPUT", "TEXTAREA")  # the key is not typed
    page.keyboard.press("u")
    moved = setup.probe.wait_telemetry(lambda m: m["objects"]["target"]["pos"][2] > before[2] + 0.009, 10.0)
    assert moved["objects"]["target"]["pos"][2] == pytest.approx(before[2] + 0.01, abs=1e-6)
    page.get_by_role("button", name="+x", exact=True).click()
    setup.probe.wait_telemetry(lambda m: m["objects"]["target"]["pos"][0] > before[0] + 0.009, 10.0)


def test_rejected_input_appears_as_a_notification(page, setup):
    before = setup.probe.latest["rejected"]
    setup.probe.link.send_raw("cmd", b'{"v":1,"id":"bad","op":"set_gains","task":"com","kp":-3}')
    _expect_text(page, "is out of range", 10.0)
    setup.probe.wait_telemetry(lambda m: m["rejected"] >= before + 1, 10.0)


def test_killing_the_engine_shows_disconnected_then_reconnects(page, setup):
    setup.engine.kill()
    _expect_text(page, "disconnected", 10.0)
    setup.restart_engine()
    _expect_text(page, "Engine: connected", 30.0)
    sync_api.expect(page.get_by_text("State:").first).to_contain_text("stand", timeout=20000)


def test_killing_the_gui_leaves_the_engine_running(setup):
    assert setup.probe.link.wait_engine(20.0)
    with_gui = setup.probe.wait_telemetry(lambda m: m["clients"] >= 2, 20.0)
    setup.gui.kill()
    after = setup.probe.wait_telemetry(lambda m: m["clients"] == with_gui["clients"] - 1, 10.0)
    assert wait_until(lambda: setup.probe.latest["time"] > after["time"] + 0.3, 10.0)
    assert setup.engine.alive()
