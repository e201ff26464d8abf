"""Nothing compiles on the servo thread, even from an empty numba cache (issue 24): a live engine
(the service ``wbosc run --no-gui`` runs) starts in a process whose ``NUMBA_CACHE_DIR`` is a new,
empty folder, so every kernel it calls is compiled, not loaded; a client then drives it through
every COMMAND op and a teleop step over real zenoh while the skill changes its contact set (two
feet, then both hands on a table with automatic tensions, the internal-force planner) and is
reset to run it again. The engine process reports which compiled kernels gained a signature after
its first ticks (none may: a compile there froze the loop for 19 s in the issue) and its worst
servo-loop iteration from then on.

Slow (compiling every kernel takes about a minute): in the slow tier (``make test-slow``)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
from live_helpers import Probe, free_port, new_session

from wbosc.behaviors.live.protocol import teleop_for_key
from wbosc.behaviors.runtime.commands import COMMANDS

pytestmark = pytest.mark.slow

REPO = Path(__file__).resolve().parents[1]
SKILL = REPO / "yaml_skills" / "lean_on_table.yaml"
#: The worst servo-loop iteration allowed after the start (ms): a kernel loaded from numba's cache
#: took 110-160 ms in the issue, one compiled 19.1 s; the loop's own worst case is a few ms.
WORST_ITERATION_MS = 60.0

ENGINE = """
import json, sys, threading
from pathlib import Path
from numba.core.registry import CPUDispatcher
from wbosc.behaviors.live.service import LiveService
from wbosc.behaviors.live.zenoh_session import endpoint

def signatures():  # the engine freezes its setup objects (gc.freeze): gc.get_objects() would miss them
    return {f"{name}.{attribute}": len(value.signatures) for name, module in list(sys.modules.items())
            if name.startswith("wbosc.") for attribute, value in list(vars(module).items())
            if isinstance(value, CPUDispatcher)}

skill, port, session, out = sys.argv[1], int(sys.argv[2]), sys.argv[3], Path(sys.argv[4])
service = LiveService(skill, listen=[endpoint(port)], session=session, watch=True, out=out)
loaded = None

def on_tick(runner):
    global loaded
    if loaded is None and runner.time > 0.01:  # the first ticks load (here: compile) every kernel
        loaded = signatures()
        service.deadlines.worst, service.deadlines.misses = 0.0, 0
        print("loaded", sum(loaded.values()), "signatures of", len(loaded), "kernels", flush=True)

threading.Thread(target=lambda: (sys.stdin.readline(), service.stop()), daemon=True).start()
service.open()
try:
    service.run(on_tick=on_tick)
finally:
    service.close()
late = {name: count for name, count in signatures().items() if count > (loaded or {}).get(name, 0)}
print(json.dumps({"late": late, "worst_ms": service.deadlines.worst * 1e3, "misses": service.deadlines.misses,
                  "last_late": service.deadlines.late, "time": service.runner.time}), flush=True)
"""


def _command(probe: Probe, op: str, **fields) -> dict:
    return probe.answer(probe.link.send_command(op, **fields), 30.0)


def test_every_command_and_contact_change_from_an_empty_kernel_cache(tmp_path: Path) -> None:
    skill = tmp_path / SKILL.name
    skill.write_text(SKILL.read_text(encoding="utf-8"), encoding="utf-8")  # save_gains writes it
    cache = tmp_path / "numba-cache"
    cache.mkdir()
    port, session = free_port(), new_session()
    engine = subprocess.Popen([sys.executable, "-c", ENGINE, str(skill), str(port), session, str(tmp_path / "out")],
                              stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                              cwd=REPO, env={**os.environ, "NUMBA_CACHE_DIR": str(cache), "PYTHONUNBUFFERED": "1"})
    probe = Probe(port, session)
    try:
        assert probe.link.wait_engine(600.0), "the engine did not start"
        probe.wait_telemetry(lambda m: m["state"] == "track", 600.0)  # four contacts, automatic tensions
        assert any(cache.rglob("*.nbi")), "numba wrote no cache entry: the cache folder was not used"
        ops = []
        for op, fields in (("ping", {}), ("set_gains", {"task": "com", "kp": 410.0}),
                           ("set_goal", {"task": "pelvis", "value": [0.0, 0.0, 0.0]}),
                           ("set_goal", {"task": "pelvis", "value": [100.0, 0.0, 0.0]}),
                           ("set_tension", {"pair": "left_hand_flat-right_foot", "value": 2.0}),
                           ("set_internal_force_gains", {"kp": 0.1}), ("step_by_step", {"on": True}),
                           ("step_by_step", {"on": False}), ("event", {"name": "nothing"}), ("confirm", {}),
                           ("pause", {}), ("step", {}), ("step", {}), ("resume", {}), ("record", {"on": True}),
                           ("save_gains", {}), ("record", {"on": False}), ("force_transition", {"to": "lower"})):
            ops.append(op)
            _command(probe, op, **fields)
        for key in "IK":  # the table a step forth and back
            assert probe.answer(probe.link.send_teleop(teleop_for_key("table_top", key)), 30.0)["kind"] == "ack"
        assert set(COMMANDS) - {"reset"} <= set(ops), "an op is not exercised"
        _command(probe, "reset")  # and the skill again from the start: two feet, then four contacts
        probe.wait_telemetry(lambda m: m["state"] == "track", 120.0)
        engine.stdin.write("stop\n")
        engine.stdin.flush()
        output, _ = engine.communicate(timeout=120.0)
    finally:
        probe.close()
        if engine.poll() is None:
            engine.kill()
    loaded = next(line for line in output.splitlines() if line.startswith("loaded"))
    assert int(loaded.split()[1]) > 50, loaded  # the kernels were found (and compiled at the start)
    result = json.loads(output.strip().splitlines()[-1])
    print(f"after the start: worst iteration {result['worst_ms']:.1f} ms, {result['misses']} deadline misses, "
          f"last late {result['last_late']}")
    assert result["late"] == {}, f"kernels compiled on the servo thread: {result['late']}"
    assert result["worst_ms"] < WORST_ITERATION_MS, result


RECORDED = """
import json, sys, tempfile
from pathlib import Path
from numba.core.registry import CPUDispatcher
from wbosc.behaviors.format.loader import load_skill
from wbosc.behaviors.headless.recorder import Recorder
from wbosc.behaviors.recording.recorder import RunRecorder
from wbosc.behaviors.runtime.runner import BehaviorRunner

def signatures():
    return {f"{name}.{attribute}": len(value.signatures) for name, module in list(sys.modules.items())
            if name.startswith("wbosc.") for attribute, value in list(vars(module).items())
            if isinstance(value, CPUDispatcher)}

seconds, results = float(sys.argv[1]), {}
for path in map(Path, sys.argv[2:]):
    runner = BehaviorRunner(load_skill(path), seed=0)
    folder = Path(tempfile.mkdtemp())
    log, recording = Recorder(runner, directory=folder), RunRecorder(runner, folder / "recording.mcap")
    def tick():
        command = runner.tick()
        log.record(command)
        recording.record(command)
    for _ in range(10):
        tick()
    loaded = signatures()
    while runner.time < seconds and not runner.completed and runner.failed is None:
        tick()
    recording.close()
    late = {name: count for name, count in signatures().items() if count > loaded.get(name, 0)}
    results[path.name] = {"late": late, "time": runner.time}
    print(path.name, json.dumps(results[path.name]), file=sys.stderr, flush=True)
print(json.dumps(results))
"""


def test_every_shipped_skill_recorded_from_an_empty_kernel_cache(tmp_path: Path) -> None:
    """Each shipped skill, run and recorded as ``wbosc run --headless`` does, in one process whose
    numba cache starts empty: no kernel gains a signature after a skill's first ten ticks (each
    would be compiled mid-run: a servo freeze of seconds in a live run). Found this way: the
    plant's contact kernels at the first tick and at the first single-contact tick, an infeasible
    task's singular directions, a gaze's error alone, a joint-limit lock's PD policy."""
    skills = sorted(str(path) for path in (REPO / "yaml_skills").glob("*.yaml"))
    done = subprocess.run([sys.executable, "-c", RECORDED, "4.0", *skills], capture_output=True, text=True,
                          cwd=REPO, timeout=1800,
                          env={**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "numba"), "PYTHONUNBUFFERED": "1"})
    assert done.returncode == 0, done.stderr[-3000:]
    results = json.loads(done.stdout.strip().splitlines()[-1])
    assert len(results) == len(skills) >= 18
    late = {skill: result["late"] for skill, result in results.items() if result["late"]}
    assert late == {}, f"kernels first called mid-run: {late}"
    assert all(result["time"] > 1.0 for result in results.values()), results
