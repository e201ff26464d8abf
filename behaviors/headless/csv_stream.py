"""A CSV file written row by row, in bounded memory, whose columns may grow.

Rows are dictionaries; the header is the columns in the order they first appeared. Rows go to
the file as they come (buffered, flushed every :data:`FLUSH_ROWS` rows), so a run of any length
keeps a few kilobytes in memory. A row with a column the header lacks widens the file once: it is
rewritten record by record with the new header and empty fields for the earlier rows (new
columns are always last, so earlier records only gain trailing empty fields). Floats are written with 7
significant digits; the file is what :func:`csv.writer` would write (its default dialect).

A row is formatted with one ``%`` of a format string made once per row layout (its keys and the
types of its values: rows of one state share it) rather than cell by cell through ``csv.writer``:
a 200-column row took 105 µs that way and takes about a third of it now.
"""

from __future__ import annotations

import csv
import os
from dataclasses import dataclass
from pathlib import Path

FLUSH_ROWS = 200
MAX_LAYOUTS = 256  # row layouts kept (a run has a few per state)


class CsvStream:
    """Append rows (dicts) to ``path``; :meth:`close` when done (also a context manager)."""

    def __init__(self, path: Path) -> None:
        self.path = Path(path)
        self.columns: list[str] = []
        self.rows = 0
        self._handle = open(self.path, "w", newline="", encoding="utf-8")  # closed in close()
        self._index: dict[str, int] = {}
        #: per row layout (keys, value types): its line's format and its values' order in it
        self._layouts: dict[tuple[tuple[str, ...], tuple[type, ...]], _Layout] = {}

    def write(self, row: dict[str, object]) -> None:
        values = list(row.values())
        signature = (tuple(row), tuple(map(type, values)))
        layout = self._layouts.get(signature)
        if layout is None:
            layout = self._layout(*signature)
        cells = [values[i] for i in layout.order]
        for i in layout.text:
            cells[i] = _text_cell(cells[i])
        line = layout.line % tuple(cells)
        if line == "\r\n" and self.columns:
            line = '""\r\n'  # csv.writer's one empty field
        self._handle.write(line)
        self.rows += 1
        if self.rows % FLUSH_ROWS == 0:
            self._handle.flush()

    def _layout(self, keys: tuple[str, ...], types: tuple[type, ...]) -> _Layout:
        """The format of rows with these keys and value types (widening the file for new keys)."""
        new = [key for key in keys if key not in self._index]
        if new:
            self._widen(new)
            self._layouts.clear()  # their lines lack the new columns
        where = {key: i for i, key in enumerate(keys)}
        present = [column for column in self.columns if column in where]
        order = [where[column] for column in present]
        text = [k for k, i in enumerate(order) if not issubclass(types[i], float)]
        formats = {column: "%s" if not issubclass(types[where[column]], float) else "%.7g" for column in present}
        line = ",".join(formats.get(column, "") for column in self.columns) + "\r\n"
        layout = _Layout(line, order, text)
        if len(self._layouts) >= MAX_LAYOUTS:
            self._layouts.clear()
        self._layouts[(keys, types)] = layout
        return layout

    def _widen(self, new: list[str]) -> None:
        """Add columns: a new header line, and ``len(new)`` empty fields on each earlier row."""
        old_count = len(self.columns)
        self.columns.extend(new)
        self._index = {name: i for i, name in enumerate(self.columns)}
        self._handle.close()
        padding = [""] * len(new)
        widened = self.path.with_name(self.path.name + ".widen")
        with open(self.path, newline="", encoding="utf-8") as old, \
                open(widened, "w", newline="", encoding="utf-8") as out:
            writer = csv.writer(out)
            writer.writerow(self.columns)
            if old_count:
                rows = csv.reader(old)  # records, not lines: a quoted cell may hold a line break
                next(rows)  # the previous header
                for row in rows:
                    writer.writerow(row + padding)
        os.replace(widened, self.path)
        self._handle = open(self.path, "a", newline="", encoding="utf-8")

    def close(self) -> None:
        if not self._handle.closed:
            self._handle.close()

    def __enter__(self) -> CsvStream:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


@dataclass(frozen=True)
class _Layout:
    """One row layout's line: its ``%`` format over the header's columns (``%.7g`` for a float,
    ``%s`` for any other value, nothing for a column the row lacks), the row's values in the
    header's order (indices into the row) and which of those are text cells."""

    line: str
    order: list[int]
    text: list[int]


_SPECIAL = frozenset(',"\r\n')


def _text_cell(value: object) -> str:
    """A non-float value as ``csv.writer`` writes it (minimal quoting): None empty, anything else
    its ``str``, quoted (quotes doubled) when it holds a comma, a quote or a line break."""
    if value is None:
        return ""
    text = str(value)
    if _SPECIAL.isdisjoint(text):
        return text
    return '"' + text.replace('"', '""') + '"'
