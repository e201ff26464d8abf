"""The rule by which telemetry may overwrite a widget a user edits (``gui.edit_guard``), on real
viser handles. A browser's edit is what viser's message handler does before it runs the widget's
callback on its thread pool: the handle's value changes (``_impl.value``), nothing else yet."""

from __future__ import annotations

import time

import pytest
import viser
from live_helpers import free_port

from wbosc.gui.edit_guard import EditGuard


@pytest.fixture(scope="module")
def server():
    running = viser.ViserServer(host="127.0.0.1", port=free_port(), verbose=False)
    yield running
    running.stop()


def browser_edit(slider: viser.GuiSliderHandle, value: float) -> None:
    slider._impl.value = value  # what viser applies on a client's message, before the callback runs


def test_telemetry_follows_the_engine_while_nobody_edits(server):
    slider = server.gui.add_slider("kp", 0.0, 100.0, 1.0, 10.0)
    guard = EditGuard()
    guard.track("kp", slider)
    for value in (10.0, 12.0, 30.0):
        guard.assign("kp", slider, value)
        assert slider.value == value


def test_an_edit_whose_callback_has_not_run_is_not_overwritten_and_is_kept_until_echoed(server):
    slider = server.gui.add_slider("tension", -50.0, 50.0, 0.5, 0.0)
    guard = EditGuard()
    guard.track("tension", slider)
    browser_edit(slider, 15.0)
    guard.assign("tension", slider, 0.0)  # telemetry still shows the old reference
    assert slider.value == 15.0  # the callback will read and send 15, not 0
    guard.edited("tension", 15.0)  # the callback sent it
    guard.assign("tension", slider, 0.0)  # the engine has not applied it yet
    assert slider.value == 15.0
    guard.assign("tension", slider, 15.0)  # applied: telemetry echoes it
    guard.assign("tension", slider, 20.0)  # from now on telemetry leads again
    assert slider.value == 20.0


def test_an_edit_the_engine_never_confirms_gives_way_to_the_engines_value(server):
    slider = server.gui.add_slider("ki", 0.0, 100.0, 0.5, 5.0)
    guard = EditGuard(limit=0.05)
    guard.track("ki", slider)
    browser_edit(slider, 99.0)
    guard.edited("ki", 99.0)
    guard.assign("ki", slider, 5.0)
    assert slider.value == 99.0
    time.sleep(0.06)  # rejected (out of range, say): after the limit the widget shows the engine's value
    guard.assign("ki", slider, 5.0)
    assert slider.value == 5.0
