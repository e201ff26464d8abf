"""``wbosc bench --skills [SKILL.yaml ...]``: how fast each skill runs headless, and where the time goes.

What a user waits for is a headless run of their skill, with its CSV/metrics log and its
recording, not the bench's standing-and-reaching loop. For each skill (default: every skill
shipped in ``yaml_skills/``) this runs ``--duration`` simulated seconds (less if the skill
completes first) the way ``wbosc run --headless`` does, both recorders attached, and times
every tick on the wall clock, in one run:

* ``control_us``: the servo loop's control tick (state read to safe torques), as it times itself;
* ``step_us``: the physics step;
* ``runner_us``: the rest of :meth:`BehaviorRunner.tick` (goals, scene drives, joint-limit and
  blocked checks, κ, transitions, the safety monitor);
* ``recorder_us``: the CSV/metrics recorder plus the recording (its compression and writing run on
  its own thread);
* ``rtf``: simulated seconds per wall second over the whole loop (all of the above).

Medians per skill (µs), the same parts' means (``control_us_mean`` ...: what a tick costs on
average, which the median hides for work done every few ticks, such as the log row written every
fifth) and ``rtf``; ``rtf`` >= 3 is the target for every shipped skill on the 2-core development
machine. Timing on a shared machine drifts: compare numbers of one run.
"""

from __future__ import annotations

import gc
import json
import statistics
import sys
import tempfile
import time
from pathlib import Path

from wbosc.behaviors.format.loader import load_skill
from wbosc.behaviors.headless.recorder import Recorder
from wbosc.behaviors.recording.mcap_writer import RECORDING_NAME
from wbosc.behaviors.recording.recorder import RunRecorder
from wbosc.behaviors.runtime.runner import BehaviorRunner

SKILLS = Path(__file__).resolve().parents[2] / "yaml_skills"
RTF_TARGET = 3.0


def shipped_skills() -> list[Path]:
    """The skill files shipped in ``yaml_skills/`` (not its sweep files)."""
    return sorted(SKILLS.glob("*.yaml"))


def measure(path: Path, duration: float) -> dict[str, float | int | str]:
    """One skill's medians (µs) and rtf over ``duration`` simulated seconds (or until it completes)."""
    runner = BehaviorRunner(load_skill(path))
    control, step, runner_us, recorder_us = [], [], [], []
    clock = time.perf_counter
    with tempfile.TemporaryDirectory(prefix="wbosc-skills-bench-") as folder:
        log = Recorder(runner, directory=Path(folder))
        recording = RunRecorder(runner, Path(folder) / RECORDING_NAME, skill_text=path.read_text(encoding="utf-8"))
        gc.collect()
        start = clock()
        while runner.time < duration - 1e-9 and not runner.completed and runner.failed is None:
            began = clock()
            command = runner.tick()
            ticked = clock()
            log.record(command)
            recording.record(command)
            done = clock()
            if command is not None:  # in safe mode the tick has no control part to set apart
                timing = runner.last_timing
                control.append(timing.control_us)
                step.append(timing.step_us)
                runner_us.append((ticked - began) * 1e6 - timing.control_us - timing.step_us)
            recorder_us.append((done - ticked) * 1e6)
        wall = clock() - start
        recording.close()
        log.write_log(Path(folder))  # closes its CSV stream
    result: dict[str, float | int | str] = {"simulated_s": round(runner.time, 3), "ticks": len(recorder_us)}
    parts = {"control_us": control, "step_us": step, "runner_us": runner_us, "recorder_us": recorder_us}
    for name, samples in parts.items():
        result[name] = statistics.median(samples) if samples else float("nan")
    for name, samples in parts.items():
        result[f"{name}_mean"] = statistics.fmean(samples) if samples else float("nan")
    result["rtf"] = runner.time / wall if wall > 0 else float("nan")
    result["final_state"] = runner.current_state
    return result


def main(skills: list[str], duration: float, as_json: bool) -> int:
    """Measure ``skills`` (all shipped ones when empty) and print the table or one JSON object."""
    paths = [Path(s) for s in skills] or shipped_skills()
    missing = [str(p) for p in paths if not p.is_file()]
    if missing:
        print(f"wbosc bench --skills: no such skill file: {', '.join(missing)}", file=sys.stderr)
        return 2
    results = {path.name: measure(path, duration) for path in paths}
    if as_json:
        print(json.dumps({"duration_s": duration, "rtf_target": RTF_TARGET, "skills": results}, indent=2))
        return 0
    print(f"{'skill':<22} {'sim s':>6} {'control µs':>11} {'step µs':>8} {'runner µs':>10} {'recorder µs':>12} "
          f"{'runner+recorder mean µs':>24} {'rtf':>6}")
    for name, r in results.items():
        overhead = float(r["runner_us_mean"]) + float(r["recorder_us_mean"])
        print(f"{name:<22} {r['simulated_s']:>6.2f} {r['control_us']:>11.1f} {r['step_us']:>8.1f} "
              f"{r['runner_us']:>10.1f} {r['recorder_us']:>12.1f} {overhead:>24.1f} {r['rtf']:>6.2f}")
    print("(medians, and the runner's and recorders' mean per tick: what they add to each tick on average)")
    below = [name for name, r in results.items() if not float(r["rtf"]) >= RTF_TARGET]
    print(f"rtf >= {RTF_TARGET:g}: {len(results) - len(below)} of {len(results)} skills"
          + (f" (below: {', '.join(below)})" if below else ""))
    return 0
