"""Opening a recording: the run's description, its timeline and the sample at any time.

A finished recording is opened from its summary (MCAP's footer, chunk and attachment indexes) and
its ``index.json`` attachment: nothing but those is read until a moment is asked for, then only
the chunk holding it is decompressed (and a few kept, :data:`CACHED_CHUNKS`). A recording whose
run was killed has no summary: its records are read in order up to the last complete one and
the index is rebuilt from the chunks (:attr:`Recording.complete` is then False).

Everything in the file is data from outside: records that are cut short or malformed end the
scan (what came before stays readable); a block or JSON message that does not decode is counted
(:attr:`Recording.damaged`) and skipped.
"""

from __future__ import annotations

import bisect
import io
import json
import struct
from collections import OrderedDict
from dataclasses import dataclass
from pathlib import Path
from typing import Any, cast

import numpy as np
from mcap.data_stream import ReadDataStream
from mcap.exceptions import McapError
from mcap.reader import SeekingReader
from mcap.records import Attachment, Channel, Chunk, DataEnd, Footer, Message, Metadata
from mcap.stream_reader import StreamReader, breakup_chunk

from wbosc.behaviors.live.geometry import decode as decode_geometry
from wbosc.behaviors.recording.blocks import Block, BlockError, decode
from wbosc.behaviors.recording.mcap_writer import (
    CHECKPOINTS,
    EVENTS,
    OVERVIEW,
    RECORDING_NAME,
    TICKS,
    TRANSITIONS,
)
from wbosc.controller.plant import BodyMesh

CACHED_CHUNKS = 16
#: Largest record the reader loads (bytes): a corrupt length field cannot exhaust memory.
RECORD_LIMIT = 256 * 2**20


class RecordingError(ValueError):
    """The file is not a wbosc recording (or not readable at all)."""


def recording_path(path: str | Path) -> Path:
    """The recording file of a run: ``path`` itself, or ``path/recording.mcap`` for a run folder."""
    path = Path(path)
    return path / RECORDING_NAME if path.is_dir() else path


@dataclass
class Frame:
    """One recorded sample: its time, tick and state, the block layout and the sample's cells."""

    time: float
    tick: int
    state: str
    layout: dict
    cells: dict[str, np.ndarray]
    index: int  # position of the sample on the recording's timeline (0-based)


@dataclass
class _ChunkRef:
    start: int  # ns, first message
    end: int  # ns, last message
    offset: int | None  # where the chunk record starts (summary), or
    chunk: Chunk | None  # the chunk itself (a scanned file)


@dataclass
class _Blocks:
    """The tick blocks of one chunk (decoded when first asked for), their sample times and where
    their samples start on the timeline."""

    payloads: list[bytes]
    times: list[np.ndarray]
    first_index: list[int]
    decoded: dict[int, Block]

    @property
    def starts(self) -> list[float]:
        return [float(times[0]) for times in self.times]

    def block(self, index: int) -> Block:
        found = self.decoded.get(index)
        if found is None:
            found = self.decoded[index] = decode(self.payloads[index])
        return found


class Recording:
    """A recording opened for reading (see the module docstring); :meth:`open` it."""

    _starts: list[int]  # each chunk's first message time (ns), set by open()

    def __init__(self, path: Path) -> None:
        self.path = path
        self.info: dict[str, Any] = {}
        self.complete = False
        self.damaged = 0
        self.attachments: dict[str, bytes] = {}
        self.transitions: list[dict[str, Any]] = []
        self.events: list[dict[str, Any]] = []
        self.overview: list[dict[str, Any]] = []
        self._chunks: list[_ChunkRef] = []
        self._topics: dict[int, str] = {}  # channel id -> topic
        self._cache: OrderedDict[int, _Blocks] = OrderedDict()
        self._handle: io.BufferedReader | None = None

    # -- opening --------------------------------------------------------------------------------
    @classmethod
    def open(cls, path: str | Path) -> Recording:
        """Open a recording file or a run folder holding ``recording.mcap``."""
        file = recording_path(path)
        if not file.is_file():
            raise RecordingError(f"{file}: no such recording (a run folder holds {RECORDING_NAME})")
        recording = cls(file)
        recording._handle = open(file, "rb")  # closed by close()
        try:
            if not recording._open_indexed():
                recording._scan()
            if not recording._chunks and not recording.info:
                raise RecordingError(f"{file}: holds no wbosc run")
            recording._starts = [chunk.start for chunk in recording._chunks]
            recording._index_samples()
        except RecordingError:
            recording.close()
            raise
        except (McapError, OSError, ValueError, EOFError, struct.error, KeyError, TypeError) as exc:
            recording.close()
            raise RecordingError(f"{file}: not a readable wbosc recording ({type(exc).__name__}: {exc})") from None
        return recording

    def close(self) -> None:
        if self._handle is not None:
            self._handle.close()
            self._handle = None

    def __enter__(self) -> Recording:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def _open_indexed(self) -> bool:
        """Open from the summary and ``index.json``; False when the file has none (a killed run)."""
        handle = self._handle
        assert handle is not None
        try:
            reader = SeekingReader(handle, record_size_limit=RECORD_LIMIT)
            summary = reader.get_summary()
        except (McapError, ValueError, EOFError, OSError, struct.error):
            return False
        if summary is None:
            return False
        names = {index.name: index for index in summary.attachment_indexes}
        if "index.json" not in names:
            return False
        for name, index in names.items():
            handle.seek(index.offset + 1 + 8)
            self.attachments[name] = Attachment.read(ReadDataStream(handle)).data
        for metadata_index in summary.metadata_indexes:
            handle.seek(metadata_index.offset + 1 + 8)
            self._metadata(Metadata.read(ReadDataStream(handle)))
        self._topics = {channel.id: channel.topic for channel in summary.channels.values()}
        self._chunks = [_ChunkRef(i.message_start_time, i.message_end_time, i.chunk_start_offset, None)
                        for i in sorted(summary.chunk_indexes, key=lambda i: i.message_start_time)]
        index = json.loads(self.attachments["index.json"])
        self.transitions, self.events, self.overview = index["transitions"], index["events"], index["overview"]
        self.complete = True
        return True

    def _scan(self) -> None:
        """Read the records in order up to the last complete one, rebuilding the index."""
        handle = self._handle
        assert handle is not None
        handle.seek(0)
        records = StreamReader(handle, emit_chunks=True, record_size_limit=RECORD_LIMIT).records
        chunks = []
        while True:
            try:
                record = next(records)
            except StopIteration:
                break
            except (McapError, ValueError, EOFError, OSError, IndexError, struct.error):
                break  # cut short: keep what came before
            if isinstance(record, Chunk):
                chunks.append(_ChunkRef(record.message_start_time, record.message_end_time, None, record))
            elif isinstance(record, Attachment):
                self.attachments[record.name] = record.data
            elif isinstance(record, Metadata):
                self._metadata(record)
            elif isinstance(record, (DataEnd, Footer)):
                break
        self._chunks = sorted(chunks, key=lambda c: c.start)
        for chunk in self._chunks:  # channels are declared in the chunk of their first message
            held = cast(Chunk, chunk.chunk)  # a scanned file's chunks are held
            self._topics.update({record.id: record.topic for record in breakup_chunk(held)
                                 if isinstance(record, Channel)})
        for position in range(len(self._chunks)):
            for topic, message in self._messages(position):
                if topic == TICKS:
                    continue
                try:
                    payload = json.loads(message.data)
                except ValueError:
                    self.damaged += 1
                    continue
                {TRANSITIONS: self.transitions, EVENTS: self.events,
                 OVERVIEW: self.overview}.get(topic, []).append(payload)
        if "index.json" in self.attachments:  # the run finished but the summary is damaged
            self.complete = True

    def _metadata(self, record: Metadata) -> None:
        if record.name == "wbosc.run":
            for key, value in record.metadata.items():
                try:
                    self.info[key] = json.loads(value)
                except ValueError:
                    self.damaged += 1

    # -- chunks and blocks ----------------------------------------------------------------------
    def _load_chunk(self, position: int) -> Chunk:
        ref = self._chunks[position]
        if ref.chunk is not None:
            return ref.chunk
        assert self._handle is not None and ref.offset is not None
        self._handle.seek(ref.offset + 1 + 8)
        return Chunk.read(ReadDataStream(self._handle))

    def _messages(self, position: int) -> list[tuple[str, Message]]:
        """The messages of a chunk with their topics."""
        return [(self._topics[record.channel_id], record) for record in breakup_chunk(self._load_chunk(position))
                if isinstance(record, Message) and record.channel_id in self._topics]

    def _blocks(self, position: int) -> _Blocks:
        cached = self._cache.get(position)
        if cached is not None:
            self._cache.move_to_end(position)
            return cached
        payloads, times = [], []
        for topic, message in self._messages(position):
            if topic != TICKS:
                continue
            try:
                sampled = decode(message.data, only=("time",)).arrays["time"]
            except BlockError:
                self.damaged += 1
                continue
            if len(sampled):
                payloads.append(message.data)
                times.append(sampled)
        entry = _Blocks(payloads, times, [self._first_sample.get(float(t[0]), 0) for t in times], {})
        self._cache[position] = entry
        while len(self._cache) > CACHED_CHUNKS:
            self._cache.popitem(last=False)
        return entry

    def _index_samples(self) -> None:
        """Where each block's samples start on the timeline, from the overview (one line per block:
        its first and last sample time)."""
        every, dt = int(self.info.get("every", 1)), float(self.info.get("timestep", 0.001))
        self.sample_period = every * dt
        counts = [int(round((line["time"] - line["t0"]) / self.sample_period)) + 1 for line in self.overview]
        firsts = np.concatenate([[0], np.cumsum(counts)]).astype(int) if counts else np.zeros(1, int)
        self._first_sample = {float(line["t0"]): int(first) for line, first in zip(self.overview, firsts)}
        self._sample_count = int(firsts[-1])

    # -- the timeline ---------------------------------------------------------------------------
    @property
    def start_time(self) -> float:
        return float(self.overview[0]["t0"]) if self.overview else 0.0

    @property
    def end_time(self) -> float:
        return float(self.overview[-1]["time"]) if self.overview else 0.0

    @property
    def sample_count(self) -> int:
        return self._sample_count

    def frame(self, time: float) -> Frame:
        """The last sample at or before ``time`` (the first one before the recording starts)."""
        if not self._chunks:
            raise RecordingError(f"{self.path}: holds no recorded tick")
        target = time + 1e-9
        position = max(0, bisect.bisect_right(self._starts, int(target * 1e9)) - 1)
        while True:
            blocks = self._blocks(position)
            index = bisect.bisect_right(blocks.starts, target) - 1
            if index >= 0 or position == 0:
                break
            position -= 1
        if index < 0:
            if not blocks.payloads:
                raise RecordingError(f"{self.path}: holds no recorded tick")
            index = 0
        try:
            block = blocks.block(index)
        except BlockError as exc:
            raise RecordingError(f"{self.path}: damaged tick block at {blocks.starts[index]:.3f} s ({exc})") from None
        row = max(0, int(np.searchsorted(blocks.times[index], target, side="right")) - 1)
        cells = {name: array[row] for name, array in block.arrays.items()}
        return Frame(float(cells["time"]), int(cells["tick"]), str(block.layout["state"]), block.layout, cells,
                     blocks.first_index[index] + row)

    def step(self, time: float, samples: int) -> float:
        """The time of the sample ``samples`` recorded samples after (or before, < 0) the one at ``time``."""
        target = time + samples * self.sample_period
        return min(max(target, self.start_time), self.end_time)

    # -- the run's description --------------------------------------------------------------------
    @property
    def skill_text(self) -> str:
        return self.attachments.get("skill.yaml", b"").decode("utf-8", errors="replace")

    @property
    def skill_info(self) -> dict[str, Any]:
        """The state machine (:func:`~wbosc.behaviors.runtime.skill_info.skill_info`), or an
        empty one when the file has none."""
        try:
            return json.loads(self.attachments["skill_info.json"])
        except (KeyError, ValueError):
            return {"name": self.info.get("skill", "?"), "states": [], "initial_state": None, "terminal": [],
                    "transitions": [], "teleop_targets": []}

    def meshes(self) -> list[BodyMesh]:
        """The drawn bodies' meshes (empty when the run ended before they were written)."""
        data = self.attachments.get("scene.json")
        return decode_geometry(data) if data else []

    def checkpoint_messages(self) -> list[tuple[float, bytes]]:
        """Every checkpoint (time, payload), in time order (reads every chunk)."""
        found = []
        for position in range(len(self._chunks)):
            found += [(message.log_time / 1e9, message.data) for topic, message in self._messages(position)
                      if topic == CHECKPOINTS]
        return found

    def blocks(self) -> list[Block]:
        """Every tick block in time order (reads every chunk; for exports and tests)."""
        found = []
        for position in range(len(self._chunks)):
            blocks = self._blocks(position)
            found += [blocks.block(index) for index in range(len(blocks.payloads))]
        return found
