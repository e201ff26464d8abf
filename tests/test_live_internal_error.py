"""A bug that raises inside a live engine's tick sends the robot to safe mode and leaves the engine
up: real engine (in this process), real zenoh sessions, a real client."""

from __future__ import annotations

import threading
from pathlib import Path

from live_helpers import Probe, new_session, write_demo_skill

from wbosc.behaviors.live.service import LiveService
from wbosc.behaviors.live.zenoh_session import endpoint, free_port


def test_an_exception_in_a_tick_trips_safe_mode_and_the_engine_serves_on(tmp_path: Path) -> None:
    port, session = free_port(), new_session()
    service = LiveService(write_demo_skill(tmp_path), listen=[endpoint(port)], session=session)
    service.open()
    failures: list[BaseException] = []

    def serve() -> None:
        try:
            service.run(until=60.0)
        except BaseException as exc:  # reported by the test
            failures.append(exc)

    servo = threading.Thread(target=serve, daemon=True)
    servo.start()
    probe = Probe(port, session)
    try:
        assert probe.link.wait_engine(20.0)
        probe.wait_telemetry(lambda m: m["safety"] is None, 20.0)

        def broken(*_args: object) -> None:  # stands in for a bug in the tasks' evaluation
            raise RuntimeError("injected fault")

        service.runner.primitive.evaluate = broken  # what every tick calls
        tripped = probe.wait_telemetry(lambda m: m["safety"] is not None, 10.0)
        assert tripped["safety"]["reason"] == "internal error"
        assert "RuntimeError: injected fault" in tripped["safety"]["detail"]
        later = probe.wait_telemetry(lambda m: m["time"] > tripped["time"] + 0.2, 10.0)  # still ticking
        assert later["safety"]["reason"] == "internal error"
        assert any(e["kind"] == "error" and "internal error" in e["message"] for e in probe.events)
        assert servo.is_alive() and not failures
    finally:
        service.stop()
        servo.join(10.0)
        probe.close()
        service.close()
    assert not failures, failures
