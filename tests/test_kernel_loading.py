"""No compiled kernel is compiled or loaded mid-run (after the first 10 ticks): numba does either
on a kernel's first call (up to 78 ms measured from its cache; it compiles on a fresh clone), so
the engine loads the kernels a later tick may call at its first model tick, and a runner evaluates
one throwaway task of each type its states use, and samples each kind of trajectory, at its start.
Each skill runs in a fresh process (a kernel loaded by an earlier test would hide a late load) past
the events that used to load one: avoid.yaml's first one-sided re-solve (~0.57 s) and its first
infeasible task's directions (~0.68 s, read by the log row: the runs are recorded as headless runs
are), reach.yaml's hand ramp (~0.7 s), carry.yaml's first object task (~1.8 s), screws.yaml's
first joint-limit lock (~1.03 s) and first tick on a single contact (~3.5 s)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]

SCRIPT = """
import gc, json, sys, tempfile
from pathlib import Path
from numba.core.registry import CPUDispatcher
from wbosc.behaviors.format.loader import load_skill
from wbosc.behaviors.headless.recorder import Recorder
from wbosc.behaviors.recording.recorder import RunRecorder
from wbosc.behaviors.runtime.runner import BehaviorRunner

def signatures():
    return {f"{d.py_func.__module__}.{d.py_func.__name__}": len(d.signatures)
            for d in gc.get_objects() if issubclass(type(d), CPUDispatcher)}  # type(): some objects refuse __class__

runner = BehaviorRunner(load_skill(sys.argv[1]), seed=0)
folder = Path(tempfile.mkdtemp())  # recorded as a headless run is: the log row reads infeasible tasks' directions
log, recording = Recorder(runner, directory=folder), RunRecorder(runner, folder / "recording.mcap")
def tick():
    command = runner.tick()
    log.record(command)
    recording.record(command)
for _ in range(10):  # the start: a support's motion estimate, for one, needs two samples
    tick()
loaded = signatures()
for _ in range(int(sys.argv[2])):
    tick()
recording.close()
late = {name: count for name, count in signatures().items() if count > loaded.get(name, 0)}
print(json.dumps({"late": late, "time": runner.time, "log": [r.to_state for r in runner.log]}))
"""


@pytest.mark.parametrize(("skill", "ticks"), [("avoid.yaml", 1500), ("reach.yaml", 1500), ("carry.yaml", 2000),
                                             ("screws.yaml", 4000)])
def test_no_kernel_is_loaded_after_the_first_ticks(skill: str, ticks: int) -> None:
    done = subprocess.run([sys.executable, "-c", SCRIPT, str(REPO / "yaml_skills" / skill), str(ticks)],
                          capture_output=True, text=True, cwd=REPO, timeout=600)
    assert done.returncode == 0, done.stderr
    result = json.loads(done.stdout.strip().splitlines()[-1])
    assert result["time"] > ticks * 0.001
    assert result["late"] == {}, f"kernels first called mid-run: {result['late']}"


RELOAD_SCRIPT = """
import gc, json, sys, yaml
from numba.core.registry import CPUDispatcher
from wbosc.behaviors.format.loader import load_skill
from wbosc.behaviors.runtime.runner import BehaviorRunner

def signatures():
    return {f"{d.py_func.__module__}.{d.py_func.__name__}": len(d.signatures)
            for d in gc.get_objects() if issubclass(type(d), CPUDispatcher)}  # type(): some objects refuse __class__

reach_path, first_path = sys.argv[1], sys.argv[2]
reach = yaml.safe_load(open(reach_path))
first = {"name": "stand_first", "robot": reach["robot"], "scene": reach["scene"],
         "states": {"stand": reach["states"]["stand"], "balance": {"base": "stand"}},
         "initial_state": "balance"}
open(first_path, "w").write(yaml.safe_dump(first))
runner = BehaviorRunner(load_skill(first_path), seed=0)
for _ in range(10):
    runner.tick()
message = runner.reload(load_skill(reach_path))
loaded = signatures()
for _ in range(int(sys.argv[3])):
    runner.tick()
late = {name: count for name, count in signatures().items() if count > loaded.get(name, 0)}
print(json.dumps({"late": late, "message": message, "log": [r.to_state for r in runner.log]}))
"""


def test_a_reload_loads_the_kernels_of_the_task_types_it_adds(tmp_path: Path) -> None:
    """A skill reloaded live (``BehaviorRunner.reload``) whose states use task types the running
    skill had none of (here gaze and position, entered by reach.yaml's look and lift states) has
    their kernels loaded at the reload, not at the first tick of the state that uses them."""
    done = subprocess.run([sys.executable, "-c", RELOAD_SCRIPT, str(REPO / "yaml_skills" / "reach.yaml"),
                           str(tmp_path / "first.yaml"), "1500"],
                          capture_output=True, text=True, cwd=REPO, timeout=600)
    assert done.returncode == 0, done.stderr
    result = json.loads(done.stdout.strip().splitlines()[-1])
    assert "lift" in result["log"], result  # the position task's state was entered after the reload
    assert result["late"] == {}, f"kernels first called after the reload: {result['late']}"
