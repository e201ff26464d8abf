"""``wbosc experiments [--only NAME] [--out DIR] [--json]``: run the seed's experiments headless
on MuJoCo (fig14 live, over zenoh, as a user would), write ``DIR/report.md`` and each run's
usual outputs, print the table (or, with ``--json``, one object keyed by experiment). Exit code
1 when any experiment misses a target, could not run, or broke."""

from __future__ import annotations

import sys
import time
import traceback
from collections.abc import Sequence
from datetime import datetime
from pathlib import Path

from wbosc.behaviors.tools.experiments.registry import EXPERIMENTS
from wbosc.behaviors.tools.experiments.report import as_json, summary_table, verdict, write_report
from wbosc.behaviors.tools.experiments.result import ExperimentResult


def default_out() -> Path:
    return Path("runs") / f"experiments-{datetime.now():%Y%m%d-%H%M%S}"


def run_experiment(name: str, root: Path, quiet: bool) -> ExperimentResult:
    """One experiment into ``root/name``; an internal error becomes a failed result (with the
    traceback in ``error.txt``), never an exception."""
    out = root / name
    out.mkdir(parents=True, exist_ok=True)
    try:
        return EXPERIMENTS[name].run(out, quiet)
    except Exception as exc:  # one broken experiment must not lose the others' results
        (out / "error.txt").write_text(traceback.format_exc())
        return ExperimentResult(name, {}, [], "", out,
                                error=f"internal error: {type(exc).__name__}: {exc} (traceback in {out / 'error.txt'})")


def main(only: Sequence[str] | None, out: Path | None, as_json_output: bool, quiet: bool = False) -> int:
    names = list(dict.fromkeys(only)) if only else list(EXPERIMENTS)
    root = out or default_out()
    root.mkdir(parents=True, exist_ok=True)
    results = []
    for name in names:
        if not quiet:
            print(f"{name}: {EXPERIMENTS[name].title} (seed {EXPERIMENTS[name].seed_figure}) …",
                  file=sys.stderr, flush=True)
        start = time.perf_counter()
        result = run_experiment(name, root, quiet=True)
        results.append(result)
        if not quiet:
            print(f"{name}: {verdict(result)} in {time.perf_counter() - start:.0f} s", file=sys.stderr, flush=True)
    report = write_report(results, root)
    if as_json_output:
        print(as_json(results))
    else:
        print("\n".join(summary_table(results)))
        print(f"\nreport: {report}")
    return 0 if all(r.passed for r in results) else 1
