"""``wbosc bench --recording``: what recording a run costs, and a long recording to time the replay on.

Runs a skill headless for ``--duration`` simulated seconds with both recorders, timing on the servo
thread, tick by tick and in the same run: the runner's tick, the CSV/metrics recorder
(:class:`~wbosc.behaviors.headless.recorder.Recorder`) and the recording
(:class:`~wbosc.behaviors.recording.recorder.RunRecorder`: sampling into tick blocks, checkpoints;
compression and writing happen on its own thread). Prints the medians and means, the recording's
bytes per simulated minute (its attachments apart), and writes ``long.mcap``: the run's tick
blocks repeated, shifted in time, until ``--minutes`` of simulated time, through the same writer,
to time ``wbosc replay long.mcap --measure`` on a recording of that length.
"""

from __future__ import annotations

import json
import time
from pathlib import Path
from typing import cast

import numpy as np

from wbosc.behaviors.format.loader import load_skill
from wbosc.behaviors.headless.recorder import Recorder
from wbosc.behaviors.recording.blocks import BlockBuilder, Column
from wbosc.behaviors.recording.mcap_writer import RECORDING_NAME, RecordingWriter
from wbosc.behaviors.recording.reader import Recording
from wbosc.behaviors.recording.recorder import RunRecorder
from wbosc.behaviors.runtime.runner import BehaviorRunner


def _stats(seconds: list[float]) -> dict[str, float]:
    values = np.array(seconds) * 1e6
    return {"median_us": float(np.median(values)), "mean_us": float(np.mean(values)),
            "p99_us": float(np.percentile(values, 99))}


def _tiled(source: Path, target: Path, minutes: float) -> Path:
    """``target``: the blocks of ``source`` repeated until ``minutes`` of simulated time."""
    with Recording.open(source) as recording:
        blocks, info, attachments = recording.blocks(), dict(recording.info), dict(recording.attachments)
        transitions, span = (list(recording.transitions),
                             recording.end_time - recording.start_time + recording.sample_period)
    writer = RecordingWriter(target, {**info, "tiled_from": str(source)})
    for name in ("skill.yaml", "skill_info.json", "scene.json"):
        writer.put("attach", (name, "application/octet-stream", attachments.get(name, b"")))
    repeats = int(np.ceil(minutes * 60.0 / span))
    dt = float(info.get("timestep", 0.001))
    for repeat in range(repeats):
        shift = repeat * span
        for record in transitions:
            writer.put("transition", {**record, "time": record["time"] + shift,
                                      "tick": int(record["tick"]) + round(shift / dt)})
        for block in blocks:
            columns = [Column(name, array.dtype.str, array.shape[1:]) for name, array in block.arrays.items()]
            copy = BlockBuilder(block.layout, columns, block.count)
            for name, array in block.arrays.items():
                copy.arrays[name][:] = array
            copy.arrays["time"] += shift
            copy.arrays["tick"] += round(shift / dt)
            copy.count = block.count
            writer.put("block", copy)
    writer.close()
    return target


def main(skill_path: str, duration: float, minutes: float, out: Path | None, as_json: bool) -> int:
    out = out or Path("runs") / f"recording-bench-{time.strftime('%Y%m%d-%H%M%S')}"
    out.mkdir(parents=True, exist_ok=True)
    runner = BehaviorRunner(load_skill(skill_path))
    csv_recorder = Recorder(runner, directory=out)
    recording = RunRecorder(runner, out / RECORDING_NAME, skill_text=runner.skill.source)
    tick, csv, mcap = [], [], []
    clock = time.perf_counter
    while runner.time < duration - 1e-9:
        start = clock()
        command = runner.tick()
        ticked = clock()
        csv_recorder.record(command)
        logged = clock()
        recording.record(command)
        tick.append(ticked - start)
        csv.append(logged - ticked)
        mcap.append(clock() - logged)
    recording.close()
    csv_recorder.write_log(out)
    with Recording.open(out) as written:
        attached = sum(len(data) for data in written.attachments.values())
    size = (out / RECORDING_NAME).stat().st_size
    per_minute = (size - attached) / runner.time * 60.0
    long = _tiled(out / RECORDING_NAME, out / "long.mcap", minutes)
    result = {"skill": runner.skill.name, "simulated_s": round(runner.time, 3), "ticks": len(tick),
              "every": recording.every, "tick": _stats(tick), "csv_recorder": _stats(csv), "recording": _stats(mcap),
              "recording_bytes": size, "attachments_bytes": attached, "mb_per_simulated_minute": per_minute / 1e6,
              "long_recording": str(long), "long_minutes": minutes, "long_bytes": long.stat().st_size}
    if as_json:
        print(json.dumps(result, indent=2))
    else:
        print(f"{result['skill']}: {result['ticks']} ticks, recording every {recording.every}th")
        for key in ("tick", "csv_recorder", "recording"):
            stats = cast(dict, result[key])
            print(f"  {key:13s} median {stats['median_us']:7.1f} µs  mean {stats['mean_us']:7.1f} µs  "
                  f"p99 {stats['p99_us']:7.1f} µs")
        print(f"  recording.mcap: {size / 1e6:.2f} MB ({attached / 1e6:.2f} MB attachments): "
              f"{per_minute / 1e6:.2f} MB per simulated minute")
        print(f"  {minutes:g}-minute recording: {long} ({long.stat().st_size / 1e6:.1f} MB); "
              f"time its replay with: wbosc replay {long} --measure")
    return 0
