"""The support governor seen live: a guarded low reach into the joint limits, run by a real engine
process (``wbosc run --no-gui``), reports the governor's scale in telemetry (``support_scale_min``,
held for a second: telemetry samples one tick in twenty) and the GUI's state panel says so; the
robot keeps both feet down and the skill completes."""

from __future__ import annotations

import pytest
import viser
from live_helpers import attach_probe, free_port, new_session, start_engine
from test_support_governor import LOW_REACH_HELD

from wbosc.gui.panels import StatePanel

#: The guarded low reach, waiting in a state of its own for the event ``go`` (so that the probe is
#: attached before the reach starts).
WAITING_REACH = LOW_REACH_HELD.replace("initial_state: reach", "initial_state: wait").replace(
    "  reach:\n", "  wait:\n    base: stand\n    transitions:\n      - {to: reach, when: {event: go}}\n  reach:\n", 1)


@pytest.fixture(scope="module")
def governed(tmp_path_factory):
    """The engine's telemetry from the event ``go`` until the skill is done, and its skill info."""
    skill = tmp_path_factory.mktemp("governor") / "low_reach.yaml"
    skill.write_text(WAITING_REACH)
    port, session = free_port(), new_session()
    engine = start_engine(skill, port, session)
    probe = attach_probe(engine, port, session)
    try:
        info = probe.link.skill_info()
        probe.wait_telemetry(lambda m: m["state"] == "wait", 20.0)
        start = len(probe.telemetry)
        assert probe.answer(probe.link.send_command("event", name="go"))["kind"] == "ack"
        done = probe.wait_telemetry(lambda m: m["state"] == "done" or m["safety"] is not None, 60.0)
        probe.wait_telemetry(lambda m: m["time"] > done["time"] + 1.5, 30.0)  # past the second a dip is held
        yield probe.telemetry[start:], info
    finally:
        probe.close()
        engine.stop()


def test_telemetry_reports_the_governor_and_the_robot_stays_up(governed) -> None:
    messages, _ = governed
    assert messages[-1]["state"] == "done" and messages[-1]["safety"] is None
    scales = [m["support_scale_min"] for m in messages]
    assert min(scales) < 1.0  # the governor slowed the reach (0.43-0.5 s into it, headless)
    assert all(0.0 <= scale <= 1.0 for scale in scales)
    assert scales[-1] == 1.0  # 1.5 s into done: nothing governed in the last second
    held = [m for m in messages if m["support_scale_min"] < 1.0]
    assert held[-1]["wall"] - held[0]["wall"] >= 0.9  # a dip of some ticks stays on screen for a second
    for contact in messages[-1]["contacts"]:  # both soles loaded on the plant at the end
        assert contact["normal_force"] > 50.0, contact


def test_the_gui_state_panel_says_the_governor_slowed_the_motion(governed) -> None:
    messages, info = governed
    server = viser.ViserServer(host="127.0.0.1", port=free_port(), verbose=False)
    try:
        panel = StatePanel(server, lambda *args, **kwargs: None, info)
        for message in messages:
            panel.update(message)
            if message["support_scale_min"] < 1.0:
                scale = message["support_scale_min"]
                said = "held still" if scale < 0.005 else f"slowed to {100 * scale:.0f} %"
                assert f"**support governor**: motion {said}" in panel.counters.content
        panel.update(messages[-1])
        assert "support governor" not in panel.counters.content
    finally:
        server.stop()
