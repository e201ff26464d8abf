"""Tick blocks: the recorded samples of consecutive ticks as named arrays, one MCAP message each.

A block holds the samples of one *layout* (the active state with its tasks, contacts and
internal-force coordinates): a state change closes the block and the next sample opens a new one.
Within a layout every sample has the same columns, so a block is a set of arrays whose first axis
is the sample (``time`` (n,), ``q`` (n, nq), ``body_pos`` (n, bodies, 3)...), filled in place on
the servo thread (:class:`BlockBuilder`: preallocated, no allocation per sample) and handed to the
writer thread whole.

Wire form (message encoding :data:`ENCODING`): the magic ``WBB1``, a little-endian ``u32`` header
length, the header (UTF-8 JSON: ``layout``, ``count``, ``columns`` as ``[name, dtype, shape]``)
and then each column's ``count`` samples, little-endian, one column after the other. A column of
floats is stored *shuffled*: component by component over the samples (each component's time
series contiguous), then byte plane by byte plane (all first bytes, all second bytes...): slowly
varying signals then share their high bytes, which zstd compresses about twice as well as the
plain C-order samples (measured on reach.yaml: 1.2 MB vs 2.6 MB raw for 5 s, all float64).
Integer columns are stored in C order.
"""

from __future__ import annotations

import json
import math
import struct
from collections.abc import Collection, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

ENCODING = "wbosc-block"
MAGIC = b"WBB1"
_LENGTH = struct.Struct("<I")
#: Largest header a reader accepts (bytes): a file's blocks are data, checked at the boundary.
MAX_HEADER = 1 << 20
DTYPES = frozenset({"<f8", "<f4", "<i8", "<i4", "<i2", "|i1", "|u1"})


class BlockError(ValueError):
    """A block message that is not what this module writes."""


@dataclass(frozen=True)
class Column:
    """One recorded quantity: its name, dtype (``<f8``...) and the shape of one sample."""

    name: str
    dtype: str
    shape: tuple[int, ...] = ()


class BlockBuilder:
    """Preallocated arrays for up to ``capacity`` samples of one layout; :meth:`row` gives the
    arrays of the next sample to fill in place."""

    def __init__(self, layout: Mapping[str, Any], columns: Sequence[Column], capacity: int) -> None:
        self.layout = dict(layout)
        self.columns = list(columns)
        self.capacity = capacity
        self.arrays = {c.name: np.zeros((capacity, *c.shape), dtype=c.dtype) for c in self.columns}
        self.count = 0

    @property
    def full(self) -> bool:
        return self.count >= self.capacity

    def row(self) -> dict[str, np.ndarray]:
        """Views of the next sample's cells (a 0-d column is a (1,) view), counted as filled."""
        index = self.count
        self.count += 1
        return {name: array[index : index + 1] if array.ndim == 1 else array[index]
                for name, array in self.arrays.items()}

    def encode(self) -> bytes:
        """The block's wire form (its first ``count`` samples)."""
        header = json.dumps({"layout": self.layout, "count": self.count,
                             "columns": [[c.name, c.dtype, list(c.shape)] for c in self.columns]},
                            separators=(",", ":")).encode()
        parts = [MAGIC, _LENGTH.pack(len(header)), header]
        parts += [_shuffled(self.arrays[c.name][: self.count]) for c in self.columns]
        return b"".join(parts)


def _shuffled(samples: np.ndarray) -> bytes:
    """A column's wire bytes: floats component-major and byte-plane by byte-plane, others as they are."""
    if samples.dtype.kind != "f":
        return np.ascontiguousarray(samples).tobytes()
    components = np.ascontiguousarray(samples.reshape(samples.shape[0], -1).T)
    return np.ascontiguousarray(components.view(np.uint8).reshape(-1, samples.itemsize).T).tobytes()


def _unshuffled(raw: np.ndarray, dtype: np.dtype, count: int, shape: tuple[int, ...]) -> np.ndarray:
    """The inverse of :func:`_shuffled` for ``raw`` (uint8) holding ``count`` samples of ``shape``."""
    if dtype.kind != "f":
        return raw.view(dtype).reshape(count, *shape)
    planes = raw.reshape(dtype.itemsize, -1)
    components = np.ascontiguousarray(planes.T).view(dtype).reshape(-1, count)
    return np.ascontiguousarray(components.T).reshape(count, *shape)


@dataclass
class Block:
    """A decoded block: its layout, sample count and arrays (first axis: the sample)."""

    layout: dict
    count: int
    arrays: dict[str, np.ndarray]


def decode(payload: bytes, only: Collection[str] | None = None) -> Block:
    """A block message back as arrays (``only``: just these columns); :class:`BlockError` for
    anything malformed."""
    data = memoryview(payload)
    if bytes(data[:4]) != MAGIC or len(data) < 8:
        raise BlockError("not a wbosc tick block (bad magic)")
    (length,) = _LENGTH.unpack(data[4:8])
    if length > MAX_HEADER or 8 + length > len(data):
        raise BlockError(f"block header of {length} bytes does not fit the message")
    try:
        header = json.loads(bytes(data[8 : 8 + length]))
        layout, count, columns = header["layout"], int(header["count"]), header["columns"]
    except (ValueError, KeyError, TypeError) as exc:
        raise BlockError(f"unreadable block header: {exc}") from None
    if not isinstance(layout, dict) or count < 0 or not isinstance(columns, list):
        raise BlockError("block header has the wrong shape")
    offset, arrays = 8 + length, {}
    for entry in columns:
        try:
            name, dtype, shape = str(entry[0]), str(entry[1]), tuple(int(n) for n in entry[2])
        except (IndexError, TypeError, ValueError):
            raise BlockError(f"bad column entry {str(entry)[:60]}") from None
        if dtype not in DTYPES or any(n < 0 for n in shape):
            raise BlockError(f"column '{name}': unsupported dtype {dtype} or shape {shape}")
        size = count * math.prod(shape) * np.dtype(dtype).itemsize
        if offset + size > len(data):
            raise BlockError(f"column '{name}' runs past the end of the block")
        if only is None or name in only:
            raw = np.frombuffer(data, dtype=np.uint8, count=size, offset=offset)
            arrays[name] = _unshuffled(raw, np.dtype(dtype), count, shape)
        offset += size
    return Block(layout, count, arrays)
