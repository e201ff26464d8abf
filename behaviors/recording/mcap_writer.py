"""The recording file: MCAP, written by a thread of its own as the run goes.

Why MCAP: it is the open, indexed, chunked container robotics tools read (Foxglove and Lichtblick
open it, the ``mcap`` command line inspects it, libraries exist for Python, C++, Rust, Go and
TypeScript); chunks are compressed (zstd) and indexed by time, so a reader seeks to any moment
without reading the rest; and it is written append-only, so a run killed half-way leaves a file
whose complete chunks read back (:mod:`~wbosc.behaviors.recording.reader` recovers them).

Channels (``log_time``: simulated time in ns):

* ``/wbosc/ticks``: tick blocks (:mod:`~wbosc.behaviors.recording.blocks`, encoding
  ``wbosc-block``), about :data:`BLOCK_SECONDS` of samples each;
* ``/wbosc/overview``: one JSON message per block for plots (Foxglove's too): ``time``, ``state``,
  ``errors`` (each task's largest error norm in the block), ``forces`` (each contact's estimated
  normal force, last sample), ``com``;
* ``/wbosc/transitions``: JSON ``{time, from, to, cause}``, one per state change;
* ``/wbosc/events``: JSON, what the operator and the engine did as it arrived (commands with their
  outcome, teleop steps, hot reloads), with the ``tick`` and ``time`` it was applied at;
* ``/wbosc/checkpoints``: the plant's complete physics state every 0.1 s
  (:mod:`~wbosc.behaviors.recording.checkpoint`).

Attachments: ``skill.yaml`` (the skill file as run), ``scene.json`` (the drawn meshes,
:func:`wbosc.behaviors.live.geometry.encode`, built off the servo thread), and at the end
``index.json`` (transitions, events and the overview again, so that opening a finished file reads
no chunk). Metadata ``wbosc.run``: skill, seed, timestep, the sampling rate (``every``), the
format version.

The servo thread only hands over finished blocks and small dicts (:meth:`RecordingWriter.put`);
encoding, compression and writes happen here. A headless run waits when the queue is full (it
has no deadline); a live run drops and counts instead (``dropped``), so the servo loop never
waits on the disk.
"""

from __future__ import annotations

import json
import queue
import threading
from pathlib import Path
from typing import Any

import numpy as np
from mcap.writer import CompressionType, Writer

from wbosc.behaviors.recording.blocks import ENCODING, BlockBuilder
from wbosc.behaviors.recording.checkpoint import ENCODING as CHECKPOINT_ENCODING

FORMAT_VERSION = 1
PROFILE = "wbosc"
TICKS, OVERVIEW, TRANSITIONS, EVENTS, CHECKPOINTS = (
    "/wbosc/ticks", "/wbosc/overview", "/wbosc/transitions", "/wbosc/events", "/wbosc/checkpoints")
#: Simulated seconds of samples per tick block.
BLOCK_SECONDS = 0.1
#: Uncompressed bytes after which a chunk is compressed and written: about a second of a run
#: recorded at 200 Hz, so a killed run loses about that much.
CHUNK_BYTES = 256 * 1024
QUEUE_ITEMS = 512
#: Seconds the writer thread waits for an item before it looks whether it was closed.
CLOSE_POLL = 0.2
RECORDING_NAME = "recording.mcap"

_JSON_SCHEMAS = {
    OVERVIEW: {"type": "object", "properties": {"time": {"type": "number"}, "state": {"type": "string"},
                                                "errors": {"type": "object"}, "forces": {"type": "object"},
                                                "com": {"type": "array", "items": {"type": "number"}}}},
    TRANSITIONS: {"type": "object", "properties": {"time": {"type": "number"}, "from": {"type": ["string", "null"]},
                                                   "to": {"type": "string"}, "cause": {"type": "string"}}},
    EVENTS: {"type": "object", "properties": {"tick": {"type": "integer"}, "time": {"type": "number"},
                                              "kind": {"type": "string"}}},
}


def nanoseconds(seconds: float) -> int:
    return max(0, int(round(seconds * 1e9)))


def overview(block: BlockBuilder) -> dict[str, Any]:
    """The block's line of the overview: what the whole-run plots show."""
    n, arrays, layout = block.count, block.arrays, block.layout
    errors = {name: float(np.max(arrays[f"err:{name}"][:n])) for name, *_ in layout["tasks"]}
    forces = ({name: float(arrays["normal_force"][n - 1, i]) for i, name in enumerate(layout["contacts"])}
              if layout["contacts"] else {})
    return {"t0": float(arrays["time"][0]), "time": float(arrays["time"][n - 1]), "state": layout["state"],
            "errors": errors, "forces": forces, "com": arrays["com"][n - 1].tolist()}


class RecordingWriter:
    """Writes one MCAP recording on a background thread (see the module docstring).

    ``blocking``: wait for room when the queue is full (headless) instead of dropping (live)."""

    def __init__(self, path: Path, run_info: dict[str, Any], blocking: bool = True) -> None:
        self.path = Path(path)
        self.blocking = blocking
        self.dropped = 0
        self.failed: str | None = None  # the first write error, if any (the run goes on)
        self._queue: queue.Queue[tuple[str, Any]] = queue.Queue(QUEUE_ITEMS)
        self._index: dict[str, list] = {"transitions": [], "events": [], "overview": []}
        self._stream = open(self.path, "wb")  # closed by the thread
        self._writer = Writer(self._stream, chunk_size=CHUNK_BYTES, compression=CompressionType.ZSTD)
        self._writer.start(profile=PROFILE, library=f"wbosc recording v{FORMAT_VERSION}")
        self._writer.add_metadata("wbosc.run", {key: json.dumps(value) for key, value in
                                                {**run_info, "format": FORMAT_VERSION}.items()})
        self._channels = {TICKS: self._writer.register_channel(TICKS, ENCODING, 0)}
        for topic in (OVERVIEW, TRANSITIONS, EVENTS):
            schema = self._writer.register_schema(topic.rsplit("/", 1)[-1], "jsonschema",
                                                  json.dumps(_JSON_SCHEMAS[topic]).encode())
            self._channels[topic] = self._writer.register_channel(topic, "json", schema)
        self._channels[CHECKPOINTS] = self._writer.register_channel(CHECKPOINTS, CHECKPOINT_ENCODING, 0)
        self._stream.flush()
        self._closing = threading.Event()
        self._thread = threading.Thread(target=self._run, name="wbosc-recording", daemon=True)
        self._thread.start()

    # -- any thread -------------------------------------------------------------------------------
    def put(self, kind: str, payload: Any) -> None:
        """Hand over ``("block", BlockBuilder)``, ``("transition" | "event", dict)``,
        ``("checkpoint", (time, bytes))`` or ``("attach", (name, media type, bytes or a function
        making them))``."""
        try:
            self._queue.put((kind, payload), block=self.blocking)
        except queue.Full:
            self.dropped += 1

    def close(self, wait: bool = True) -> None:
        """Write what is queued, the index and the summary; close the file. ``wait=False`` (a
        live run's servo thread) returns at once: the writer thread finishes the file by itself
        (:meth:`finished` says when), so a recording stopped right after it started (its scene
        meshes still being encoded) costs the servo loop nothing."""
        self._closing.set()
        try:
            self._queue.put_nowait(("close", None))  # wakes the thread now; a full queue wakes it anyway
        except queue.Full:
            pass
        if wait:
            self._thread.join()

    def finished(self) -> bool:
        """Whether the file is complete (closed and its writer thread ended)."""
        return self._closing.is_set() and not self._thread.is_alive()

    def join(self) -> None:
        """Wait for the writer thread (after :meth:`close`)."""
        self._thread.join()

    # -- the writer thread --------------------------------------------------------------------
    def _run(self) -> None:
        while True:
            try:
                kind, payload = self._queue.get(timeout=CLOSE_POLL)
            except queue.Empty:
                if self._closing.is_set():
                    break
                continue
            if kind == "close":
                break
            try:
                self._write(kind, payload)
                self._stream.flush()
            except Exception as exc:  # a full disk must not end the run: say so at the end
                self.failed = self.failed or f"{type(exc).__name__}: {exc}"
        try:
            self._writer.add_attachment(0, 0, "index.json", "application/json", json.dumps(self._index).encode())
            self._writer.finish()
        except Exception as exc:
            self.failed = self.failed or f"{type(exc).__name__}: {exc}"
        self._stream.close()

    def _write(self, kind: str, payload: Any) -> None:
        writer, channels = self._writer, self._channels
        if kind == "block":
            block: BlockBuilder = payload
            stamp = nanoseconds(float(block.arrays["time"][0]))
            writer.add_message(channels[TICKS], stamp, block.encode(), stamp)
            line = overview(block)
            self._index["overview"].append(line)
            writer.add_message(channels[OVERVIEW], stamp, json.dumps(line).encode(), stamp)
        elif kind in ("transition", "event"):
            topic = TRANSITIONS if kind == "transition" else EVENTS
            self._index[f"{kind}s"].append(payload)
            stamp = nanoseconds(float(payload["time"]))
            writer.add_message(channels[topic], stamp, json.dumps(payload).encode(), stamp)
        elif kind == "checkpoint":
            time, data = payload
            writer.add_message(channels[CHECKPOINTS], nanoseconds(time), data, nanoseconds(time))
        elif kind == "attach":
            name, media_type, data = payload
            writer.add_attachment(0, 0, name, media_type, data() if callable(data) else data)
        else:
            raise ValueError(f"unknown recording item '{kind}'")
