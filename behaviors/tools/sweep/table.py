"""A sweep's results as a table: one row per case (parameters, every figure, expectations passed),
written as Parquet and CSV, and its summary (pass rate, the worst case of each figure).

Columns: ``case`` (index), ``passed``, ``exit_code``, ``error``, ``out`` (the run folder, kept
for failed cases), one ``param:<name>`` column per swept parameter, then every figure of the run's
``metrics.json`` flattened to ``a.b.c`` names (numbers, true/false, text; a list becomes its
count; each state's first entry time is ``entered:<state>``), and one ``expect:<key>`` column per
expectation (passed or not). Timing figures (``tick_us``, ``rtf``) measure the machine, not the
case: they stay in the kept runs' ``metrics.json`` and out of the table, so the same sweep gives
the same table on any executor.
"""

from __future__ import annotations

import csv
import json
import math
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import cast

import pyarrow as pa
import pyarrow.parquet as pq

from wbosc.behaviors.format.expectations import TIMING_FIGURES
from wbosc.behaviors.format.sweeps import case_label
from wbosc.behaviors.headless.case import CaseResult

PARQUET_NAME, CSV_NAME, SUMMARY_NAME = "cases.parquet", "cases.csv", "summary.json"
#: Metrics that are lists of events: the table keeps their count.
COUNTED = ("joint_limit_hits", "transitions")
#: Metrics the table leaves out: timing (machine noise), and what other columns already say.
LEFT_OUT = (*TIMING_FIGURES, "expectations", "states", "skill", "seed")


def parameter_text(value: object) -> object:
    """A parameter as a table cell: vectors as text (``[1 0 0]``), the rest as is."""
    if isinstance(value, (list, tuple)):
        return "[" + " ".join(f"{v:g}" for v in value) + "]"
    return value


def flatten(metrics: Mapping[str, object]) -> dict[str, object]:
    """The figures of a run's metrics as ``{dotted.name: scalar}`` (see the module docstring)."""
    row: dict[str, object] = {}

    def walk(prefix: str, value: object) -> None:
        if isinstance(value, Mapping):
            for key, sub in value.items():
                walk(f"{prefix}.{key}" if prefix else str(key), sub)
        elif isinstance(value, (list, tuple)):
            row[prefix] = len(value)
        else:
            row[prefix] = value

    for key, value in metrics.items():
        if key in LEFT_OUT:
            continue
        walk(key, value)
    for state in cast("list[dict]", metrics.get("states", [])):
        row.setdefault(f"entered:{state['name']}", state["t_enter"])
    return row


def case_row(result: CaseResult, parameters: Sequence[str]) -> dict[str, object]:
    """One case's row."""
    row: dict[str, object] = {"case": result.index, "passed": result.passed, "exit_code": result.exit_code,
                              "error": result.error, "out": None if result.passed else result.out,
                              "label": case_label(result.case, list(parameters))}
    for name, value in result.case.items():
        row[f"param:{name}"] = parameter_text(value)
    row.update(flatten(result.metrics))
    for outcome in result.metrics.get("expectations", []):
        key = f"expect:{outcome['key']}"
        while key in row:  # the same figure bounded twice (e.g. min and max)
            key += "'"
        row[key] = outcome["passed"]
    return row


def table_rows(results: Iterable[CaseResult], parameters: Sequence[str]) -> tuple[list[str], list[dict]]:
    """Column names (in first-seen order) and the rows, by case index."""
    rows = [case_row(result, parameters) for result in sorted(results, key=lambda r: r.index)]
    columns: dict[str, None] = {}
    for row in rows:
        columns.update(dict.fromkeys(row))
    return list(columns), rows


def write_table(columns: list[str], rows: list[dict], folder: Path) -> tuple[Path, Path]:
    """``cases.parquet`` and ``cases.csv`` in ``folder``."""
    data = {name: [_cell(row.get(name)) for row in rows] for name in columns}
    table = pa.table({name: _column(values) for name, values in data.items()})
    parquet = folder / PARQUET_NAME
    pq.write_table(table, parquet)
    with open(folder / CSV_NAME, "w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(columns)
        for row in rows:
            writer.writerow(["" if row.get(name) is None else row.get(name) for name in columns])
    return parquet, folder / CSV_NAME


def _cell(value: object) -> object:
    return value if not isinstance(value, (list, tuple, dict)) else json.dumps(value)


def _column(values: list) -> pa.Array:
    """One typed column: numbers stay numbers when ints and floats mix (or cells are empty), true/false
    stays boolean, anything else mixed becomes text."""
    kinds = {type(v) for v in values if v is not None}
    if kinds and kinds <= {int, float}:
        return pa.array(values, type=pa.float64() if float in kinds else pa.int64())
    if kinds == {bool}:
        return pa.array(values, type=pa.bool_())
    if len(kinds) > 1 or (kinds and not kinds <= {str}):
        return pa.array([None if v is None else str(v) for v in values], type=pa.string())
    return pa.array(values, type=pa.string() if kinds else pa.null())


def worst_first(column: str) -> bool:
    """Whether the lowest value of ``column`` is its worst (margins and minimum forces), else the highest."""
    return column.endswith("_min") or "margin" in column


def summary(columns: list[str], rows: list[dict], wall_s: float, workers: int) -> dict[str, object]:
    """Pass rate, failed cases and, for every numeric figure, its worst value and the case it came from."""
    passed = sum(bool(row["passed"]) for row in rows)
    worst: dict[str, dict[str, object]] = {}
    for column in columns:
        if column in ("case", "exit_code") or column.startswith("param:"):
            continue
        values = [(row[column], row) for row in rows
                  if isinstance(row.get(column), (int, float)) and not isinstance(row.get(column), bool)
                  and not (isinstance(row[column], float) and math.isnan(row[column]))]
        if not values:
            continue
        value, row = (min if worst_first(column) else max)(values, key=lambda item: item[0])
        worst[column] = {"value": value, "case": row["case"], "label": row["label"]}
    cases = len(rows)
    return {
        "cases": cases,
        "passed": passed,
        "pass_rate": passed / cases if cases else None,
        "failed": [{"case": row["case"], "label": row["label"], "out": row["out"], "error": row["error"]}
                   for row in rows if not row["passed"]],
        "wall_s": round(wall_s, 3),
        "cases_per_s": cases / wall_s if wall_s > 0 else None,
        "workers": workers,
        "worst": worst,
    }


def write_summary(report: Mapping[str, object], folder: Path) -> Path:
    path = folder / SUMMARY_NAME
    path.write_text(json.dumps(report, indent=2, default=str) + "\n")
    return path
