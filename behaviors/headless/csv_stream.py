"""A CSV file written row by row, in bounded memory, whose columns may grow.

Rows are dictionaries; the header is the columns in the order they first appeared. Rows go to
the file as they come (buffered, flushed every :data:`FLUSH_ROWS` rows), so a run of any length
keeps a few kilobytes in memory. A row with a column the header lacks widens the file once: it is
rewritten record by record with the new header and empty fields for the earlier rows (new
columns are always last, so earlier records only gain trailing empty fields). Floats are written with 7
significant digits; the file is what :func:`csv.writer` would write (its default dialect).

A row is formatted with one ``%`` of a format string made once per row layout (its keys and
which of its values are text: rows of one state share it) rather than cell by cell through
``csv.writer``: a 200-column row took 105 µs that way and takes about a third of it now. A writer
that knows its layouts (the recorder) passes a :class:`RowLayout` and the values as a list
(:meth:`CsvStream.write_row`), which spares building a dictionary and deriving its layout.
"""

from __future__ import annotations

import csv
import os
from dataclasses import dataclass
from pathlib import Path

FLUSH_ROWS = 200
MAX_LAYOUTS = 256  # row layouts kept (a run has a few per state)


@dataclass(frozen=True, eq=False)
class RowLayout:
    """The columns of a row, in the order of its values, and the positions of those that are
    text (written with ``str``, quoted as ``csv.writer`` would; the others are numbers, written
    with 7 significant digits). Compared by identity: keep one per layout."""

    keys: tuple[str, ...]
    text: tuple[int, ...]


class CsvStream:
    """Append rows (dicts, or a :class:`RowLayout` and values) to ``path``; :meth:`close` when
    done (also a context manager)."""

    def __init__(self, path: Path) -> None:
        self.path = Path(path)
        self.columns: list[str] = []
        self.rows = 0
        self._handle = open(self.path, "w", newline="", encoding="utf-8")  # closed in close()
        self._index: dict[str, int] = {}
        #: per dictionary layout (keys, value types): its row layout
        self._dict_layouts: dict[tuple[tuple[str, ...], tuple[type, ...]], RowLayout] = {}
        #: per row layout: its line's format and its values' order in it
        self._lines: dict[RowLayout, _Line] = {}

    def write(self, row: dict[str, object]) -> None:
        """Append a row given as a dictionary (floats are numbers, any other value text)."""
        values = list(row.values())
        signature = (tuple(row), tuple(map(type, values)))
        layout = self._dict_layouts.get(signature)
        if layout is None:
            if len(self._dict_layouts) >= MAX_LAYOUTS:
                self._dict_layouts.clear()
            layout = self._dict_layouts[signature] = RowLayout(
                signature[0], tuple(i for i, kind in enumerate(signature[1]) if not issubclass(kind, float)))
        self.write_row(layout, values)

    def write_row(self, layout: RowLayout, values: list[object]) -> None:
        """Append a row: ``values`` in the order of ``layout.keys`` (its text cells may be
        rewritten in place, quoted)."""
        line = self._lines.get(layout)
        if line is None:
            line = self._line(layout)
        cells = values if line.order is None else [values[i] for i in line.order]
        if line.text:
            for i in line.text:
                cells[i] = _text_cell(cells[i])
        text = line.format % tuple(cells)
        if text == "\r\n" and self.columns:
            text = '""\r\n'  # csv.writer's one empty field
        self._handle.write(text)
        self.rows += 1
        if self.rows % FLUSH_ROWS == 0:
            self._handle.flush()

    def _line(self, layout: RowLayout) -> _Line:
        """The line of rows of ``layout`` (widening the file for new keys)."""
        keys = layout.keys
        new = [key for key in dict.fromkeys(keys) if key not in self._index]
        if new:
            self._widen(new)
            self._lines.clear()  # their formats lack the new columns
        where = {key: i for i, key in enumerate(keys)}
        present = [column for column in self.columns if column in where]
        order = [where[column] for column in present]
        text = set(layout.text)
        formats = {column: "%s" if where[column] in text else "%.7g" for column in present}
        line_format = ",".join(formats.get(column, "") for column in self.columns) + "\r\n"
        in_order = order == list(range(len(keys)))
        line = _Line(line_format, None if in_order else order, [k for k, i in enumerate(order) if i in text])
        if len(self._lines) >= MAX_LAYOUTS:
            self._lines.clear()
        self._lines[layout] = line
        return line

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
class _Line:
    """One row layout's line: its ``%`` format over the header's columns (``%.7g`` for a number,
    ``%s`` for text, nothing for a column the row lacks), the row's values in the header's order
    (indices into the row; None when they are in that order already) and which of those are text."""

    format: str
    order: list[int] | None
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
