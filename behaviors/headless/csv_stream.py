"""A CSV file written row by row, in bounded memory, whose columns may grow.

Rows are dictionaries; the header is the columns in the order they first appeared. Rows go to
the file as they come (buffered, flushed every :data:`FLUSH_ROWS` rows), so a run of any length
keeps a few kilobytes in memory. A row with a column the header lacks widens the file once: it is
rewritten line by line with the new header and empty fields for the earlier rows (new columns
are always last, so earlier lines only gain trailing commas). Floats are written with 7
significant digits.
"""

from __future__ import annotations

import csv
import os
from pathlib import Path

FLUSH_ROWS = 200


class CsvStream:
    """Append rows (dicts) to ``path``; :meth:`close` when done (also a context manager)."""

    def __init__(self, path: Path) -> None:
        self.path = Path(path)
        self.columns: list[str] = []
        self.rows = 0
        self._handle = open(self.path, "w", newline="", encoding="utf-8")  # closed in close()
        self._writer = csv.writer(self._handle)
        self._index: dict[str, int] = {}
        #: the keys of the last row and where each goes: rows of one state share them
        self._last_keys: tuple[str, ...] = ()
        self._positions: list[int] = []

    def write(self, row: dict[str, object]) -> None:
        keys = tuple(row)
        if keys != self._last_keys:
            new = [key for key in keys if key not in self._index]
            if new:
                self._widen(new)
            self._last_keys, self._positions = keys, [self._index[key] for key in keys]
        cells: list[object] = [""] * len(self.columns)
        for position, value in zip(self._positions, row.values()):
            cells[position] = f"{value:.7g}" if isinstance(value, float) else value
        self._writer.writerow(cells)
        self.rows += 1
        if self.rows % FLUSH_ROWS == 0:
            self._handle.flush()

    def _widen(self, new: list[str]) -> None:
        """Add columns: a new header line, and ``len(new)`` empty fields on each earlier row."""
        old_count = len(self.columns)
        self.columns.extend(new)
        self._index = {name: i for i, name in enumerate(self.columns)}
        self._handle.close()
        padding = "," * len(new)
        widened = self.path.with_name(self.path.name + ".widen")
        with open(self.path, newline="", encoding="utf-8") as old, \
                open(widened, "w", newline="", encoding="utf-8") as out:
            csv.writer(out).writerow(self.columns)
            if old_count:
                next(old)  # the previous header
                for line in old:
                    out.write(line.rstrip("\r\n") + padding + "\r\n")
        os.replace(widened, self.path)
        self._handle = open(self.path, "a", newline="", encoding="utf-8")
        self._writer = csv.writer(self._handle)

    def close(self) -> None:
        if not self._handle.closed:
            self._handle.close()

    def __enter__(self) -> CsvStream:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
