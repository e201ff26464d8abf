"""Breakpoints in the skill (``pause_when``): a live engine pauses, step by step, in the tick a
condition starts to hold; the operator steps one tick or resumes; a headless run notes the hit."""

from __future__ import annotations

import pytest
from live_helpers import DEMO_SKILL, attach_probe, free_port, new_session, start_engine

from wbosc.behaviors.format.loader import SkillError, load_skill
from wbosc.behaviors.headless.run import HeadlessOptions, run_skill

#: The demo skill with a breakpoint in its first state: 0.2 s after entering it.
BREAKING_SKILL = DEMO_SKILL.replace(
    """    internal_forces: {kp: 0.0, ki: 0.0}   # the feedback on the sensed internal forces, off
    transitions:
      - to: reach""", """    internal_forces: {kp: 0.0, ki: 0.0}   # the feedback on the sensed internal forces, off
    pause_when:
      - {after: 0.2}
      - {fallen: true}   # never holds here
    transitions:
      - to: reach""", 1)


def test_a_breakpoint_pauses_the_live_run_step_by_step(tmp_path):
    assert BREAKING_SKILL != DEMO_SKILL
    skill = tmp_path / "breaking.yaml"
    skill.write_text(BREAKING_SKILL)
    port, session = free_port(), new_session()
    engine = start_engine(skill, port, session)
    probe = attach_probe(engine, port, session)
    try:
        hit = probe.wait_telemetry(lambda m: m["paused"], 120.0)
        assert hit["step_by_step"] and hit["breakpoint"] == {"time": pytest.approx(0.2, abs=1.5e-3), "state": "stand",
                                                             "condition": "after 0.2 s"}
        assert hit["time"] == pytest.approx(hit["breakpoint"]["time"], abs=1e-9)  # paused in that very tick
        still = probe.wait_telemetry(lambda m: m["seq"] > hit["seq"] + 5, 30.0)
        assert still["paused"] and still["time"] == hit["time"]  # nothing runs while paused
        assert probe.answer(probe.link.send_command("step"), 30.0)["kind"] == "ack"
        stepped = probe.wait_telemetry(lambda m: m["time"] > hit["time"], 30.0)
        assert stepped["paused"] and stepped["time"] == pytest.approx(hit["time"] + 0.001, abs=1e-9)  # one tick
        assert probe.answer(probe.link.send_command("resume"), 30.0)["kind"] == "ack"
        running = probe.wait_telemetry(lambda m: m["time"] > stepped["time"] + 0.05, 60.0)
        assert not running["paused"] and running["breakpoint"]["time"] == hit["breakpoint"]["time"]  # not again
    finally:
        probe.close()
        engine.stop()


def test_a_headless_run_notes_its_breakpoints_and_goes_on(tmp_path):
    skill = tmp_path / "breaking.yaml"
    skill.write_text(BREAKING_SKILL)
    run = run_skill(load_skill(skill), HeadlessOptions(skill, duration=0.3, out=tmp_path / "out", plots=False,
                                                       quiet=True, record=False))
    assert run.metrics["breakpoints"] == [{"time": pytest.approx(0.2, abs=1.5e-3), "state": "stand",
                                           "condition": "after 0.2 s"}]
    assert run.runner.time == pytest.approx(0.3, abs=1.5e-3)


def test_a_bad_breakpoint_names_its_line(tmp_path):
    skill = tmp_path / "bad.yaml"
    skill.write_text(BREAKING_SKILL.replace("{fallen: true}", "{converged: {task: nope, error: 1}}"))
    with pytest.raises(SkillError) as caught:
        load_skill(skill)
    line = next(i for i, text in enumerate(skill.read_text().splitlines(), 1) if "task: nope" in text)
    assert f"bad.yaml:{line}:" in str(caught.value) and "no task 'nope'" in str(caught.value)
