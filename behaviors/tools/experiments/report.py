"""The experiments' report: ``report.md`` (the seed's result next to ours, targets, plots) and
the ``--json`` object."""

from __future__ import annotations

import json
import os
from collections.abc import Sequence
from datetime import datetime
from pathlib import Path
from typing import Any

from wbosc.behaviors.tools.experiments.registry import EXPERIMENTS
from wbosc.behaviors.tools.experiments.result import ExperimentResult, format_value, lookup


def verdict(result: ExperimentResult) -> str:
    if not result.available:
        return "NOT AVAILABLE"
    if result.error:
        return "ERROR"
    return "PASS" if result.passed else "FAIL"


def _cell(text: str) -> str:
    return text.replace("|", "\\|").replace("\n", " ")


def summary_table(results: Sequence[ExperimentResult]) -> list[str]:
    """The markdown table of the report's head: experiment, seed figure and result, ours, verdict."""
    lines = ["| experiment | seed | the seed's result | ours, measured in MuJoCo | result |",
             "|---|---|---|---|---|"]
    for result in results:
        experiment = EXPERIMENTS[result.name]
        ours = result.summary if result.available else result.reason
        if result.error:
            ours = result.error
        lines.append(f"| {result.name}: {experiment.title} | {experiment.seed_figure} "
                     f"| {_cell(experiment.seed_result)} | {_cell(ours)} | **{verdict(result)}** |")
    return lines


def _figure_rows(figures: dict[str, Any], prefix: str = "") -> list[str]:
    rows = []
    for key, value in figures.items():
        if isinstance(value, dict):
            rows += _figure_rows(value, f"{prefix}{key}.")
        else:
            rows.append(f"| `{prefix}{key}` | {format_value(value)} |")
    return rows


def _section(result: ExperimentResult, root: Path) -> list[str]:
    experiment = EXPERIMENTS[result.name]
    lines = [f"## {result.name}: {experiment.title} (seed {experiment.seed_figure})", "",
             f"**{verdict(result)}** · skill `{experiment.skill}` · outputs in `{_relative(result.out, root)}/`", ""]
    if not result.available or result.error:
        return lines + [result.reason or result.error, ""]
    lines += ["| target | measured | met |", "|---|---|---|"]
    for target in result.targets:
        measured = format_value(lookup(result.figures, target.figure))
        if isinstance(target.bound, str):
            measured += f" vs {format_value(target.bound_value(result.figures))}"
        lines.append(f"| `{target.describe()}` | {measured} | {'yes' if target.holds(result.figures) else '**no**'} |")
    lines += ["", "<details><summary>all figures</summary>", "", "| figure | value |", "|---|---|",
              *_figure_rows(result.figures), "", "</details>", ""]
    for plot in result.plots:
        lines += [f"![{result.name}]({_relative(plot, root)})", ""]
    recordings = recordings_of(result)
    if recordings:
        lines += ["Recordings (open one in the browser with `wbosc replay PATH`, from this folder):", "",
                  *(f"- [`{_relative(path, root)}`]({_relative(path, root)}): `wbosc replay {_relative(path, root)}`"
                    for path in recordings), ""]
    return lines


def recordings_of(result: ExperimentResult) -> list[Path]:
    """The recording of each run of an experiment (``recording*.mcap`` in its output folder)."""
    return sorted(Path(result.out).rglob("recording*.mcap")) if result.out is not None else []


def _relative(path: Path, root: Path) -> str:
    return os.path.relpath(path, root)


def write_report(results: Sequence[ExperimentResult], root: Path) -> Path:
    """``root/report.md``: the summary table, then one section per experiment."""
    passed = sum(r.passed for r in results)
    lines = ["# wbosc experiments: the seed's figures reproduced", "",
             f"{datetime.now():%Y-%m-%d %H:%M} · {passed}/{len(results)} passed · every figure is measured on the "
             "plant (MuJoCo contacts, positions) unless its name says otherwise.", "",
             *summary_table(results), ""]
    for result in results:
        lines += _section(result, root)
    path = root / "report.md"
    path.write_text("\n".join(lines) + "\n")
    return path


def as_json(results: Sequence[ExperimentResult]) -> str:
    return json.dumps({r.name: {**r.as_json(), "recordings": [str(p) for p in recordings_of(r)]} for r in results},
                      indent=2)
