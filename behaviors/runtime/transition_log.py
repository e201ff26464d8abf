"""A run's transition log, bounded: the start and the newest entries, with a count of all.

Every state entry is logged (:class:`TransitionRecord`).
A skill makes a few dozen; an operator's ``force_transition`` is a valid command, and a client
sending it in a loop (one applied per 1 ms tick, :meth:`~wbosc.behaviors.live.inbox.Inbox.take`)
would grow an unbounded list by about 6 MB a minute (measured: ~100 bytes an entry). So the log
holds the first entry (the start, where every timeline begins) and the newest :data:`CAPACITY` - 1,
and counts every entry ever made
(:attr:`TransitionLog.total`); readers that follow the log as it grows keep that count as their
cursor (:meth:`TransitionLog.since`), and a headless run reports how many entries were dropped.

Entries are held as plain tuples, handed out as records: the garbage collector stops tracking a
tuple of plain values, not an object, and 10,000 records as objects were most of what a full
collection walked in a live engine changing state every tick (9,700 of 9,900 objects, 3-26 ms a
collection, the servo loop waiting).
"""

from __future__ import annotations

from collections import deque
from collections.abc import Iterator, Sequence
from itertools import islice
from typing import NamedTuple, overload

#: Entries a log holds at most (the start and the newest others).
CAPACITY = 10_000

Entry = tuple[float, "str | None", str, str]  # a record as the log holds it


class TransitionRecord(NamedTuple):
    """One entry into a state: when, from where (None for the start), to where, and why."""

    time: float
    from_state: str | None
    to_state: str
    cause: str


class TransitionLog(Sequence["TransitionRecord"]):
    """The entries held, oldest first: a read-only sequence (index, slice, iterate, compare)."""

    def __init__(self, records: Sequence[TransitionRecord] = (), capacity: int = CAPACITY) -> None:
        if capacity < 2:
            raise ValueError(f"a transition log holds at least 2 entries, not {capacity}")
        self._first: Entry | None = None
        self._newest: deque[Entry] = deque(maxlen=capacity - 1)
        self.total = 0  # entries ever appended
        for record in records:
            self.append(record)

    def copy(self) -> TransitionLog:
        """A log holding the same entries and the same count (a reloaded machine goes on from it)."""
        copied = TransitionLog(capacity=(self._newest.maxlen or 0) + 1)
        copied._first, copied._newest = self._first, self._newest.copy()
        copied.total = self.total
        return copied

    def append(self, record: TransitionRecord) -> None:
        entry = (record.time, record.from_state, record.to_state, record.cause)  # a plain tuple, untracked
        if self._first is None:
            self._first = entry
        else:
            self._newest.append(entry)
        self.total += 1

    @property
    def dropped(self) -> int:
        """Entries appended but no longer held (between the start and the newest)."""
        return self.total - len(self)

    def since(self, count: int) -> list[TransitionRecord]:
        """The entries appended after the first ``count`` (a reader's cursor: ``total`` when it
        last looked) that are still held."""
        new = self.total - max(count, 0)
        if new <= 0:
            return []
        if new > len(self._newest):  # the start too (count 0), or entries dropped meanwhile
            return list(self) if count == 0 else [TransitionRecord._make(entry) for entry in self._newest]
        return [TransitionRecord._make(entry) for entry in islice(self._newest, len(self._newest) - new, None)]

    def tail(self, count: int) -> list[TransitionRecord]:
        """The newest ``count`` entries held, oldest first (without copying the whole log)."""
        if count <= 0:
            return []
        newest = [TransitionRecord._make(entry) for entry in islice(reversed(self._newest), count)][::-1]
        if len(newest) < count and self._first is not None:
            newest.insert(0, TransitionRecord._make(self._first))
        return newest

    def __len__(self) -> int:
        return len(self._newest) + (self._first is not None)

    def __iter__(self) -> Iterator[TransitionRecord]:
        if self._first is not None:
            yield TransitionRecord._make(self._first)
            yield from map(TransitionRecord._make, self._newest)

    @overload
    def __getitem__(self, index: int) -> TransitionRecord: ...

    @overload
    def __getitem__(self, index: slice) -> list[TransitionRecord]: ...

    def __getitem__(self, index: int | slice) -> TransitionRecord | list[TransitionRecord]:
        if isinstance(index, slice):
            return list(self)[index]
        size = len(self)
        if not -size <= index < size:
            raise IndexError("transition log index out of range")
        position = index % size
        if position == 0:
            assert self._first is not None  # size > 0
            return TransitionRecord._make(self._first)
        return TransitionRecord._make(self._newest[position - 1])

    def __eq__(self, other: object) -> bool:
        if isinstance(other, (TransitionLog, list, tuple)):
            return list(self) == list(other)
        return NotImplemented

    __hash__ = None  # type: ignore[assignment]  # mutable: not hashable, as a list
