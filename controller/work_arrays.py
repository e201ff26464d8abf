"""Named work arrays packed in preallocated buffers, shared by the interpreter and compiled kernels.

A control tick computes dozens of small intermediate and result arrays. Allocating each of them,
and handing each back to the interpreter, costs more than the arithmetic at these sizes (an
allocation in compiled code about 0.1 µs, an array returned to the interpreter about 0.4 µs, an
array argument about 0.1 µs). So a kernel family keeps its arrays in one float64 buffer and one
int64 buffer, allocated once per shape (a contact set, a stack of levels) and described by one
table of ``(offset, d0, d1, d2)`` rows, one per field:

* compiled code unpacks the buffers into a named tuple of views (``vector``, ``matrix``, ``cube``
  and their ``int_`` variants, by table row: no copy, no allocation), written by hand next to
  the named tuple it fills. The views are ``numba.carray``s over the buffers' memory: no
  reference counting and no reshape (whose checks cost more than the view), so they live only
  inside the compiled call that made them, whose caller holds the buffers; none is ever returned.
  The accessors are inlined where they are called: called by numba with a constant field number,
  each would be compiled once per number;
* the interpreter gets the same named tuple of numpy views once (``WorkArrays.views``), so reading
  a result costs an attribute access, never a boxed array.

A field's table row is its record's ``base`` plus its position in the named tuple; its kind (float
or int) and shape come from the layout given to ``WorkArrays``. Several records can share one
buffer (a tick's results, its level operators, its internal-force arrays): one set of three
arrays crosses into compiled code for all of them.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, NamedTuple

import numpy as np
from numba import carray, types
from numba.core.extending import intrinsic

from wbosc.controller.kernel_cache import njit

#: Each field starts on a cache line (8 doubles): fields written by different loops share none.
ALIGNMENT = 8


class WorkArrays:
    """The arrays of one or more record types for one set of shapes, in one float buffer and one
    int buffer: ``floats``, ``ints`` and their ``table`` (the three arrays compiled code takes), and
    per record its numpy views (``views[record]``) and the table row of its first field
    (``base[record]``: compiled code unpacks a record from ``base + field``).

    ``parts`` gives each record type with a map of every one of its fields to ``(kind, shape)``,
    kind ``float`` or ``int``, shape of 1 to 3 dimensions (a scalar is a shape ``(1,)`` vector).
    The buffers are laid out in the order of ``parts``, so the first record's float fields are one
    contiguous prefix of ``floats`` (``prefix``: what to copy to keep them).
    """

    def __init__(self, *parts: tuple[type[NamedTuple], Mapping[str, tuple[type, tuple[int, ...]]]]) -> None:
        rows: list[tuple[type, tuple[int, ...]]] = []
        self.base: dict[type, int] = {}
        for record, shapes in parts:
            fields = record._fields
            if set(shapes) != set(fields):
                raise ValueError(f"{record.__name__}: layout fields {sorted(shapes)} differ from {sorted(fields)}")
            self.base[record] = len(rows)
            for name in fields:
                kind, shape = shapes[name]
                if kind not in (float, int) or not 1 <= len(shape) <= 3 or min(shape) < 0:
                    raise ValueError(f"{record.__name__}.{name}: bad layout {kind!r}, {shape!r}")
                rows.append((kind, tuple(int(size) for size in shape)))
        table = np.zeros((len(rows), 4), dtype=np.int64)
        sizes = {float: 0, int: 0}
        for index, (kind, shape) in enumerate(rows):
            table[index, 0] = sizes[kind]
            table[index, 1 : 1 + len(shape)] = shape
            sizes[kind] += -(-int(np.prod(shape)) // ALIGNMENT) * ALIGNMENT
            if index + 1 == len(parts[0][0]._fields):
                self.prefix = (sizes[float], sizes[int])
        self.floats = np.zeros(max(sizes[float], 1))
        self.ints = np.zeros(max(sizes[int], 1), dtype=np.int64)
        self.table = table
        self.views: dict[type, Any] = {}
        for record, _ in parts:
            views = []
            for index in range(self.base[record], self.base[record] + len(record._fields)):
                kind, shape = rows[index]
                buffer = self.floats if kind is float else self.ints
                start = int(table[index, 0])
                views.append(buffer[start : start + int(np.prod(shape))].reshape(shape))
            self.views[record] = record(*views)  # type: ignore[call-overload]  # a NamedTuple class, not typing.NamedTuple

        #: what compiled code takes: ``(floats, ints, table)``
        self.arrays = (self.floats, self.ints, self.table)
        #: per record, each field's (buffer kind, start, end, shape): views of copies of the buffers
        self.locations: dict[type, dict[str, tuple[type, int, int, tuple[int, ...]]]] = {}
        for record, _ in parts:
            located = self.locations[record] = {}
            for i, name in enumerate(record._fields):
                kind, shape = rows[self.base[record] + i]
                start = int(table[self.base[record] + i, 0])
                located[name] = (kind, start, start + int(np.prod(shape)), shape)
        self.first = self.locations[parts[0][0]]  # the first record's, what ``PrefixCopy`` copies


class PrefixCopy:
    """A copy of the first record of a ``WorkArrays`` (its buffers' prefixes: one copy each), whose
    fields are views of the copy built on first access (``field``)."""

    __slots__ = ("floats", "ints", "_locations", "_views")

    def __init__(self, work: WorkArrays) -> None:
        floats, ints = work.prefix
        self.floats = work.floats[:floats].copy()
        self.ints = work.ints[:ints].copy()
        self._locations = work.first
        self._views: dict[str, np.ndarray] = {}

    def field(self, name: str) -> np.ndarray:
        """The field ``name`` (a view of the copy, built once)."""
        view = self._views.get(name)
        if view is None:
            kind, start, end, shape = self._locations[name]
            view = self._views[name] = (self.floats if kind is float else self.ints)[start:end].reshape(shape)
        return view

    def scalar(self, name: str, index: int = 0) -> float | int:
        """Entry ``index`` of the field ``name`` (without a view)."""
        kind, start, _, _ = self._locations[name]
        return (self.floats if kind is float else self.ints)[start + index].item()


@intrinsic
def _element_pointer(typingctx, array, index):
    """A pointer to ``array.flat[index]`` of a contiguous 1-d array (no bounds check)."""
    signature = types.CPointer(array.dtype)(array, index)

    def codegen(context, builder, sig, args):
        data = context.make_array(sig.args[0])(context, builder, args[0]).data
        return builder.gep(data, [args[1]])

    return signature, codegen


@njit(cache=True, inline="always")
def vector(floats: np.ndarray, table: np.ndarray, field: int) -> np.ndarray:
    """Float field ``field`` of ``table`` as a 1-d view."""
    return carray(_element_pointer(floats, table[field, 0]), (table[field, 1],))


@njit(cache=True, inline="always")
def matrix(floats: np.ndarray, table: np.ndarray, field: int) -> np.ndarray:
    """Float field ``field`` as a 2-d (C-contiguous) view."""
    return carray(_element_pointer(floats, table[field, 0]), (table[field, 1], table[field, 2]))


@njit(cache=True, inline="always")
def cube(floats: np.ndarray, table: np.ndarray, field: int) -> np.ndarray:
    """Float field ``field`` as a 3-d (C-contiguous) view."""
    return carray(_element_pointer(floats, table[field, 0]), (table[field, 1], table[field, 2], table[field, 3]))


@njit(cache=True, inline="always")
def int_vector(ints: np.ndarray, table: np.ndarray, field: int) -> np.ndarray:
    """Int field ``field`` as a 1-d view."""
    return carray(_element_pointer(ints, table[field, 0]), (table[field, 1],))


@njit(cache=True, inline="always")
def int_matrix(ints: np.ndarray, table: np.ndarray, field: int) -> np.ndarray:
    """Int field ``field`` as a 2-d (C-contiguous) view."""
    return carray(_element_pointer(ints, table[field, 0]), (table[field, 1], table[field, 2]))


@njit(cache=True, inline="always")
def square(row: np.ndarray, size: int) -> np.ndarray:
    """The first size² entries of a contiguous 1-d array as a size x size matrix."""
    return carray(_element_pointer(row, 0), (size, size))


@njit(cache=True, inline="always")
def block(row: np.ndarray, rows: int, columns: int) -> np.ndarray:
    """The first rows · columns entries of a contiguous 1-d array as a rows x columns matrix."""
    return carray(_element_pointer(row, 0), (rows, columns))
