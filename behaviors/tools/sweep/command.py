"""``wbosc sweep FILE [--jobs N] [--ray [ADDRESS]] --out DIR [--json]``: a skill over many cases.

FILE is a skill with a ``sweep:`` block or a sweep file naming a skill
(:mod:`wbosc.behaviors.format.sweep_file`). Every case runs headless (on a local process pool, or
on Ray) with its variations and its expectations checked (:mod:`wbosc.behaviors.headless.case`);
a progress bar shows the cases done and the pass rate so far. DIR then holds:

* ``cases.parquet`` and ``cases.csv``: one row per case (:mod:`~wbosc.behaviors.tools.sweep.table`);
* ``summary.json``: pass rate, the failed cases, the worst case of each figure, timing;
* ``map-<x>-<y>[-<figure>].png``: margin maps (:mod:`~wbosc.behaviors.tools.sweep.maps`);
* ``cases/<index>/``: each failed case's run folder (metrics, log, plots, ``case.json``).

Exit code 0 when every case passed, 1 when one failed, 2 when FILE cannot be loaded or Ray cannot
be started or reached. ``--json`` prints ``cases``, ``passed``, ``wall_s``, ``cases_per_s``,
``workers`` (and ``pass_rate``, ``out``).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from datetime import datetime
from pathlib import Path

from tqdm import tqdm

from wbosc.behaviors.format.loader import SkillError
from wbosc.behaviors.format.sweep_file import load_sweep_target
from wbosc.behaviors.format.sweeps import case_label
from wbosc.behaviors.headless.case import CaseResult
from wbosc.behaviors.tools.sweep.executors import CaseJob, Executor, PoolExecutor, RayExecutor, RayUnavailable
from wbosc.behaviors.tools.sweep.maps import default_maps, draw_map, map_name
from wbosc.behaviors.tools.sweep.table import summary, table_rows, write_summary, write_table

CASES_FOLDER = "cases"


def main(args: argparse.Namespace) -> int:
    """Run the sweep of ``args.file``; the exit code (see the module docstring)."""
    try:
        skill, target = load_sweep_target(args.file)
    except SkillError as exc:
        print(exc, file=sys.stderr)
        return 2
    cases = target.sweep.cases()
    out = Path(args.out) if args.out else Path("runs") / f"{target.name}-sweep-{datetime.now():%Y%m%d-%H%M%S}"
    out.mkdir(parents=True, exist_ok=True)
    duration = args.duration or target.sweep.duration
    jobs = [CaseJob(str(Path(args.file).resolve()), index, case, str((out / CASES_FOLDER / str(index)).resolve()),
                    duration, args.keep) for index, case in enumerate(cases)]
    try:
        executor: Executor = RayExecutor(args.ray or None, args.jobs) if args.ray is not None \
            else PoolExecutor(args.jobs or 1)
    except RayUnavailable as exc:
        print(f"wbosc sweep: {exc}", file=sys.stderr)
        return 2
    if not args.quiet:
        print(f"sweeping {target.name}: {len(cases)} cases of {skill.name} on {executor.workers} "
              f"{'Ray CPUs' if args.ray is not None else 'workers'} -> {out}", file=sys.stderr)
    start = time.perf_counter()
    results = _run(executor, jobs, target.sweep.parameters, quiet=args.quiet)
    wall_s = time.perf_counter() - start
    columns, rows = table_rows(results, target.sweep.parameters)
    write_table(columns, rows, out)
    report = summary(columns, rows, wall_s, executor.workers)
    report.update({"sweep": target.name, "skill": skill.name, "out": str(out)})
    write_summary(report, out)
    grid = dict(target.sweep.grid)
    for margin_map in default_maps(target.sweep):
        title = f"{target.name}: {len(cases)} cases of {skill.name}"
        draw_map(margin_map, rows, grid, out / map_name(margin_map), title)
    if args.json:
        print(json.dumps({key: report[key] for key in ("cases", "passed", "pass_rate", "wall_s", "cases_per_s",
                                                       "workers", "out")}))
    else:
        _print_summary(report)
    return 0 if report["passed"] == report["cases"] else 1


def _run(executor: Executor, jobs: list[CaseJob], parameters: list[str], quiet: bool) -> list[CaseResult]:
    results: list[CaseResult] = []
    bar = tqdm(total=len(jobs), unit="case", disable=True if quiet else None, file=sys.stderr, dynamic_ncols=True)
    try:
        for result in executor.run(jobs):
            results.append(result)
            bar.update(1)
            bar.set_postfix_str(f"passed {sum(r.passed for r in results) / len(results):.0%}")
            if not result.passed and not quiet:
                bar.write(f"  case {result.index} failed ({case_label(result.case, parameters)})"
                          f"{': ' + result.error if result.error else ''}", file=sys.stderr)
    finally:
        bar.close()
        executor.close()
    return results


def _print_summary(report: dict) -> None:
    rate = report["pass_rate"]
    print(f"{report['sweep']}: {report['passed']}/{report['cases']} cases passed"
          f"{f' ({rate:.0%})' if rate is not None else ''} in {report['wall_s']:.1f} s "
          f"({report['cases_per_s']:.3g} cases/s on {report['workers']} workers); wrote {report['out']}")
    for failed in report["failed"][:10]:
        print(f"  failed: case {failed['case']} {failed['label']} -> {failed['out']}")
    if len(report["failed"]) > 10:
        print(f"  ... and {len(report['failed']) - 10} more (summary.json)")
