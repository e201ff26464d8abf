"""Hot reload from outside, against a real engine process over real zenoh: what the engine reads
and what its events say. A symlink out of the skill's folder is refused unread, a problem is told
by position without the file's text, a deleted file is reported, a validation over its time
budget is refused, and a newer version replaces a stale validation in progress."""

from __future__ import annotations

import pytest
from live_helpers import DEMO_SKILL, attach_probe, free_port, new_session, start_engine, task, wait_until

SECRET = "root:x:0:0:root:/root:/bin/bash"
BUDGET = 2.0  # CPU s: the engine's --reload-budget here (the demo skill takes 0.02 s, 0.8 s the first time)
#: ~1 MB of YAML, just under the reader's 1 MiB limit: 6.9 CPU s to validate on a fast core (3.5x
#: BUDGET; 200 KB took 5.6 s on a slow, loaded machine but only 1.5 s on a fast one)
HUGE = DEMO_SKILL + "padding:\n" + "".join(f"  entry_{i}: {{a: 1, b: [1, 2, 3]}}\n" for i in range(28_000))


@pytest.fixture(scope="module")
def engine(tmp_path_factory):
    folder = tmp_path_factory.mktemp("reload_guard")
    skill = folder / "gui_demo.yaml"
    skill.write_text(DEMO_SKILL, encoding="utf-8")
    port, session = free_port(), new_session()
    process = start_engine(skill, port, session, "--reload-budget", str(BUDGET))
    probe = attach_probe(process, port, session)
    yield probe, skill, tmp_path_factory.mktemp("elsewhere")
    probe.close()
    process.stop()


def next_event(probe, start: int, fragment: str, timeout: float = 60.0) -> dict:
    """The first event since index ``start`` whose message holds ``fragment``."""
    assert wait_until(lambda: any(fragment in e["message"] for e in probe.events[start:]), timeout), \
        f"no event with {fragment!r}; events: {[e['message'][:120] for e in probe.events[start:]]}"
    return next(e for e in probe.events[start:] if fragment in e["message"])


def restore(probe, skill, text: str = DEMO_SKILL) -> None:
    """Put a valid skill file back and wait until it is running."""
    start = len(probe.events)
    if skill.is_symlink() or not skill.exists():
        skill.unlink(missing_ok=True)
    skill.write_text(text, encoding="utf-8")
    next_event(probe, start, "reloaded")


def test_a_symlink_out_of_the_folder_is_refused_unread(engine):
    probe, skill, elsewhere = engine
    secret = elsewhere / "passwd"
    secret.write_text(SECRET + "\n", encoding="utf-8")
    start = len(probe.events)
    skill.unlink()
    skill.symlink_to(secret)
    refused = next_event(probe, start, "symbolic link out of the skill's folder")
    assert refused["kind"] == "error" and "still running the previous version" in refused["message"]
    assert not any("root:x" in e["message"] for e in probe.events)
    restore(probe, skill)
    inside = skill.parent / "edited.yaml"  # a link within the folder is followed
    inside.write_text(DEMO_SKILL.replace("kp: 400   # CoM stiffness", "kp: 300   # CoM stiffness"), encoding="utf-8")
    start = len(probe.events)
    skill.unlink()
    skill.symlink_to(inside)
    next_event(probe, start, "reloaded")
    assert probe.wait_telemetry(lambda m: task(m, "com")["gains"]["kp"][0] == 300.0)
    restore(probe, skill)


def test_a_problem_is_told_by_position_without_the_files_text(engine):
    probe, skill, _ = engine
    start = len(probe.events)
    skill.write_text(DEMO_SKILL.replace("type: com", f'type: "{SECRET}"'), encoding="utf-8")
    rejected = next_event(probe, start, "edit rejected")
    assert f"{skill.name}:" in rejected["message"] and ":" in rejected["message"].split("\n")[1]
    assert "root:x" not in rejected["message"] and "'…'" in rejected["message"], rejected["message"]
    restore(probe, skill)


def test_the_deadline_monitor_counts_the_late_tick_of_a_reload(engine):
    """Swapping in a reloaded skill builds its runtime between two ticks: longer than the 1 ms
    servo period, so the monitor counts it (and says what ran)."""
    probe, skill, _ = engine
    before = probe.wait_telemetry(lambda m: True)
    restore(probe, skill, DEMO_SKILL.replace("kp: 50", "kp: 55"))
    after = probe.wait_telemetry(lambda m: m["late_with"]["hot reload"] > before["late_with"]["hot reload"])
    assert after["deadline_misses"] > before["deadline_misses"] and after["worst_tick_ms"] > 1.0
    assert after["late"]["ms"] > 1.0 and after["late"]["state"] == "stand"
    restore(probe, skill)


def test_a_deleted_skill_file_is_reported(engine):
    probe, skill, _ = engine
    start = len(probe.events)
    skill.unlink()
    gone = next_event(probe, start, "the skill file is gone")
    assert gone["kind"] == "error" and "still running the previous version" in gone["message"]
    later = probe.wait_telemetry(lambda m: True)
    assert later["safety"] is None and later["state"] == "stand"
    restore(probe, skill)


def test_a_validation_over_its_budget_is_refused(engine):
    probe, skill, _ = engine
    start = len(probe.events)
    skill.write_text(HUGE, encoding="utf-8")
    refused = next_event(probe, start, "edit rejected")
    assert f"it took more than {BUDGET:g} s" in refused["message"], refused["message"]
    restore(probe, skill)


def test_a_newer_version_replaces_a_stale_validation(engine):
    probe, skill, _ = engine
    start = len(probe.events)
    skill.write_text(HUGE, encoding="utf-8")
    assert not wait_until(lambda: len(probe.events) > start, 1.0)  # its validation is under way
    skill.write_text(DEMO_SKILL.replace("kp: 400   # CoM stiffness", "kp: 250   # CoM stiffness"), encoding="utf-8")
    reloaded = next_event(probe, start, "reloaded")
    # the fix did not wait for the stale validation's verdict (nor for its budget to run out)
    assert not any("edit rejected" in e["message"] for e in probe.events[start:probe.events.index(reloaded)])
    assert probe.wait_telemetry(lambda m: task(m, "com")["gains"]["kp"][0] == 250.0)
    restore(probe, skill)


def test_save_gains_changes_only_what_was_tuned_in_the_state_that_was_tuned(engine):
    """In ``reach`` (base ``stand``, where com is written): kd of com tuned, pelvis kp set to the
    value it has. The save adds reach's own com entry; stand's text and pelvis are untouched."""
    probe, skill, _ = engine
    assert probe.answer(probe.link.send_command("force_transition", to="reach"))["kind"] == "ack"
    assert probe.answer(probe.link.send_command("set_gains", task="com", kd=45.0))["kind"] == "ack"
    assert probe.answer(probe.link.send_command("set_gains", task="pelvis", kp=400.0))["kind"] == "ack"
    start = len(probe.events)
    answer = probe.answer(probe.link.send_command("save_gains"), timeout=30.0)
    assert (answer["kind"] == "ack"
            and "added '- {name: com, kd: 45}' to the tasks of 'reach'" in answer["message"]), answer
    assert skill.read_text() == DEMO_SKILL.replace(
        "max_force: 1.0}   # a force task (ki, no kd), kept harmless\n",
        "max_force: 1.0}   # a force task (ki, no kd), kept harmless\n      - {name: com, kd: 45}\n")
    next_event(probe, start, "reloaded")  # the saved file is a valid skill, hot-reloaded
    restore(probe, skill)
