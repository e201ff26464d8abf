"""Headless recording in bounded memory: rows stream to log.csv, plots are read back from the file."""

from __future__ import annotations

import csv
import tracemalloc

import numpy as np
import pytest
from live_helpers import write_demo_skill

from wbosc.behaviors.format.loader import load_skill
from wbosc.behaviors.headless.csv_stream import CsvStream, RowLayout
from wbosc.behaviors.headless.plots import read_log
from wbosc.behaviors.headless.recorder import Recorder
from wbosc.behaviors.runtime.quantiles import LogHistogram
from wbosc.behaviors.runtime.runner import BehaviorRunner


@pytest.fixture(scope="module")
def runner(tmp_path_factory):
    runner = BehaviorRunner(load_skill(write_demo_skill(tmp_path_factory.mktemp("record"))))
    runner.tick()
    return runner


def test_recording_memory_does_not_grow_with_the_run(runner, tmp_path):
    recorder = Recorder(runner, every=1, directory=tmp_path)
    command = runner.last_command
    for _ in range(500):  # warm up (first rows, file buffers)
        recorder.record(command)
    tracemalloc.start()
    before = tracemalloc.get_traced_memory()[0]
    for _ in range(3_000):  # 3000 rows of ~50 columns: ~10 MB if they were kept as dicts
        recorder.record(command)
    grown = tracemalloc.get_traced_memory()[0] - before
    tracemalloc.stop()
    recorder.write_log(tmp_path)
    assert grown < 200_000, f"recording 3000 rows grew memory by {grown / 1e6:.1f} MB"
    with open(tmp_path / "log.csv", newline="") as handle:
        rows = list(csv.reader(handle))
    assert len(rows) == 1 + 3_500 and len(rows[1]) == len(rows[0]) > 40
    assert rows[0][:3] == ["time", "state", "err:com"] and rows[-1][1] == "stand"


def test_a_row_with_new_columns_widens_the_file_once(tmp_path):
    path = tmp_path / "log.csv"
    with CsvStream(path) as log:
        log.write({"time": 0.0, "a": 1.5})
        log.write({"time": 0.1, "a": 2.5})
        log.write({"time": 0.2, "b": "x", "a": 3.0})
        log.write({"time": 0.3})
    with open(path, newline="") as handle:
        assert list(csv.reader(handle)) == [["time", "a", "b"], ["0", "1.5", ""], ["0.1", "2.5", ""],
                                            ["0.2", "3", "x"], ["0.3", "", ""]]
    assert not (tmp_path / "log.csv.widen").exists()


def test_the_stream_writes_what_csv_writer_writes(tmp_path):
    """Rows formatted with one format string per layout give the file ``csv.writer`` gives the
    same rows (floats to 7 significant digits, header widened as columns appear): text that
    needs quoting, numpy floats, ints, None, empty strings, a column that is sometimes a float
    and sometimes text."""
    rng = np.random.default_rng(4)
    cells = [0.0, -0.0, 1.5, 1e-300, 12345678.9, float("nan"), float("inf"), np.float64(2.5), np.float32(1.25), 1,
             12345678901, True, None, "", "a", "a,b", 'say "hi"', "two\nlines", "cr\r", " padded ", "x;y:z", "é"]
    keys = [f"k{i}" for i in range(10)]
    rows = []
    for _ in range(400):
        chosen = rng.choice(keys, size=int(rng.integers(0, 6)), replace=False)
        rows.append({"time": float(rng.random()), **{str(k): cells[int(rng.integers(len(cells)))] for k in chosen}})
    path = tmp_path / "log.csv"
    with CsvStream(path) as log:
        for row in rows:
            log.write(row)
    columns = list(dict.fromkeys(key for row in rows for key in row))
    with open(tmp_path / "reference.csv", "w", newline="", encoding="utf-8") as handle:
        writer = csv.writer(handle)
        writer.writerow(columns)
        for row in rows:
            value = lambda v: f"{v:.7g}" if isinstance(v, float) else v
            writer.writerow([value(row[c]) if c in row else "" for c in columns])
    assert path.read_bytes() == (tmp_path / "reference.csv").read_bytes()
    with CsvStream(tmp_path / "one.csv") as log:  # csv.writer's one empty field is quoted
        log.write({"t": 1.0})
        log.write({})
        log.write({"t": ""})
    assert (tmp_path / "one.csv").read_bytes() == b't\r\n1\r\n""\r\n""\r\n'


def test_rows_given_with_their_layout_write_what_dictionaries_write(tmp_path):
    """``write_row`` (a kept layout, values as a list: the recorder's rows) and ``write`` (the
    same rows as dictionaries) give the same file: columns in new orders and missing, the file
    widened as they appear, text cells quoted."""
    rng = np.random.default_rng(11)
    texts = ["", "a", "a,b", 'say "hi"', "two\nlines", "x;y:z"]
    keys = [f"k{i}" for i in range(12)]
    kinds = {key: "text" if i % 4 == 0 else "number" for i, key in enumerate(keys)}
    shapes = [tuple(rng.choice(keys, size=int(rng.integers(1, 8)), replace=False).tolist()) for _ in range(20)]
    layouts = {shape: RowLayout(shape, tuple(i for i, key in enumerate(shape) if kinds[key] == "text"))
               for shape in shapes}
    rows = []
    for _ in range(600):
        shape = shapes[int(rng.integers(len(shapes)))]
        rows.append({key: texts[int(rng.integers(len(texts)))] if kinds[key] == "text" else float(rng.normal())
                     for key in shape})
    with CsvStream(tmp_path / "dicts.csv") as log:
        for row in rows:
            log.write(dict(row))
    with CsvStream(tmp_path / "layouts.csv") as log:
        for row in rows:
            log.write_row(layouts[tuple(row)], list(row.values()))
    assert (tmp_path / "layouts.csv").read_bytes() == (tmp_path / "dicts.csv").read_bytes()
    with open(tmp_path / "layouts.csv", newline="") as handle:
        records = list(csv.reader(handle))
    assert len(records) == 601 and len(records[0]) == len({key for row in rows for key in row})


def test_plots_read_a_long_log_in_buckets_that_keep_spikes(tmp_path):
    path = tmp_path / "log.csv"
    values = np.sin(np.arange(10_000) * 0.01)
    values[7_777] = 50.0  # one sample
    with CsvStream(path) as log:
        for i, value in enumerate(values):
            log.write({"time": i * 0.005, "state": "s", "err:x": float(value), "gap": "" if i % 2 else 1.0})
    series = read_log(path, max_points=100)
    assert set(series) == {"time", "err:x", "gap"} and len(series["time"]) == 200
    assert series["err:x"].max() == pytest.approx(50.0) and series["err:x"].min() == pytest.approx(values.min())
    assert np.all(np.diff(series["time"]) >= 0) and series["time"][-1] == pytest.approx(9_999 * 0.005)
    assert np.all(series["gap"] == 1.0)  # empty cells are skipped, not zeros
    short = read_log(path, max_points=20_000)
    np.testing.assert_allclose(short["err:x"], values, rtol=1e-6)


def test_tick_quantiles_in_constant_memory():
    samples = np.random.default_rng(1).lognormal(np.log(300.0), 0.4, 50_000)
    histogram = LogHistogram()
    for value in samples:
        histogram.add(float(value))
    for q in (0.5, 0.99):
        assert histogram.quantile(q) == pytest.approx(np.quantile(samples, q), rel=0.01)
    assert LogHistogram().quantile(0.99) == 0.0
