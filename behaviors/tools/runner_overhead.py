"""What a behavior runner adds to each servo tick: ``python -m wbosc.behaviors.tools.runner_overhead``.

Runs skills headless (no recorder) and times every tick of :meth:`BehaviorRunner.tick` on the wall
clock, minus the servo loop's own work as it times it (the control tick, state read to torques,
and the physics step: :attr:`BehaviorRunner.last_timing`). What remains is the runner's: scene
drives, goal sampling, joint-limit arrivals, κ, the fall check, transitions and the safety
monitor. Prints medians per skill (and the ratio to the control tick) from one run; timing on a
shared machine drifts, so compare numbers of one run only.
"""

from __future__ import annotations

import argparse
import gc
import json
import statistics
import time
from pathlib import Path

from wbosc.behaviors.format.loader import load_skill
from wbosc.behaviors.runtime.runner import BehaviorRunner

SKILLS = Path(__file__).resolve().parents[2] / "yaml_skills"
DEFAULT_SKILLS = ("reach.yaml",)


def measure(path: Path, seconds: float) -> dict[str, float]:
    """Median control tick, physics step and runner overhead (µs) over ``seconds`` of ``path``."""
    runner = BehaviorRunner(load_skill(path))
    overhead, control, step = [], [], []
    clock = time.perf_counter
    gc.disable()  # a collection inside one tick would be counted as the runner's
    try:
        for _ in range(int(round(seconds / runner.dt))):
            start = clock()
            command = runner.tick()
            wall = (clock() - start) * 1e6
            if command is None:  # paused or in safe mode: no control tick to compare with
                continue
            timing = runner.last_timing
            overhead.append(wall - timing.control_us - timing.step_us)
            control.append(timing.control_us)
            step.append(timing.step_us)
    finally:
        gc.enable()
    median = statistics.median
    return {"ticks": len(control), "control_us": median(control), "step_us": median(step),
            "runner_us": median(overhead), "runner_per_control": median(overhead) / median(control)}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m wbosc.behaviors.tools.runner_overhead", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("skills", nargs="*", metavar="SKILL.yaml",
                        help=f"skill files (default: {', '.join(DEFAULT_SKILLS)} of yaml_skills/)")
    parser.add_argument("--seconds", type=float, default=8.0, help="simulated seconds per skill (default 8)")
    parser.add_argument("--json", action="store_true", help="print one JSON object keyed by skill")
    args = parser.parse_args(argv)
    paths = [Path(p) for p in args.skills] or [SKILLS / name for name in DEFAULT_SKILLS]
    results = {path.name: measure(path, args.seconds) for path in paths}
    if args.json:
        print(json.dumps(results, indent=2))
        return 0
    print(f"{'skill':<24} {'ticks':>6} {'control µs':>11} {'step µs':>8} {'runner µs':>10} {'runner/control':>15}")
    for name, r in results.items():
        print(f"{name:<24} {r['ticks']:>6} {r['control_us']:>11.1f} {r['step_us']:>8.1f} {r['runner_us']:>10.1f} "
              f"{r['runner_per_control']:>15.3f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
