"""The engine <-> client wire protocol: zenoh key expressions and JSON message schemas.

Both sides (the engine in :mod:`wbosc.behaviors.live.service`, the GUI in :mod:`wbosc.gui.app`, the terminal
teleop client in :mod:`wbosc.gui.teleop`, the latency benchmark) import this module; nothing else
defines a key or a message field, except the fields of a COMMAND and a TELEOP step, which are the
operator command table's (:mod:`wbosc.behaviors.runtime.commands`). Version ``v1``; a change to a
key or a field that an old peer would misread bumps :data:`PROTOCOL_VERSION` (and therefore every key).

Key expressions (``<s>`` = session name, default ``default``)::

    wbosc/v1/<s>/telemetry        engine -> clients  ~50 Hz   TELEMETRY
    wbosc/v1/<s>/cmd              clients -> engine           COMMAND
    wbosc/v1/<s>/teleop           clients -> engine           TELEOP
    wbosc/v1/<s>/events           engine -> clients           EVENT (acks, rejections, saves, reloads)
    wbosc/v1/<s>/scene            engine queryable            scene geometry (behaviors.live.geometry.encode)
    wbosc/v1/<s>/skill            engine queryable            SKILL_INFO
    wbosc/v1/<s>/alive/engine     liveliness token of the engine
    wbosc/v1/<s>/alive/client/<id> liveliness token of each GUI / teleop client

Every message is a UTF-8 JSON object with ``"v": 1``. Non-finite numbers (``NaN``,
``Infinity``) and a key repeated within an object are refused at parse time. The engine refuses
a COMMAND or TELEOP whose ``id`` it accepted on the same channel in the last
:data:`~wbosc.behaviors.live.inbox.REPLAY_WINDOW` seconds (a replay: each message has a new id). Messages:

COMMAND ``{"v", "id", "sent", "op", ...}``; ``id`` a client-chosen string echoed in the EVENT,
``sent`` the sender's ``time.time()`` (for latency measurement). ``op`` and its fields are the
operator command table's (:data:`wbosc.behaviors.runtime.commands.COMMANDS`: one entry per op with
its fields, their bounds and what the engine does with it; the limits named here are its
constants):

* ``set_gains``: ``task`` and one or more of ``GAIN_NAMES`` (``kp``, ``kd`` for motion
  tasks; ``ki``, ``kp``, ``kv`` for force tasks: the task's ``gains`` in telemetry), each a number
  or list of numbers in ``[0, MAX_GAIN]``;
* ``set_goal``: ``task``, ``value`` (list of 1..MAX_GOAL_SIZE numbers, each ``|x| <= MAX_GOAL_ABS``);
* ``set_tension``: ``pair`` (``"a-b"``, two contacts of the state), ``value`` (N, ``|x| <= MAX_TENSION``);
* ``set_internal_force_gains``: one or more of ``kp``, ``ki``, ``limit`` (the PI feedback on the
  sensed internal forces of the state, ``internal_forces`` in telemetry), each a number in
  ``[0, MAX_INTERNAL_FORCE_GAINS[name]]``;
* ``force_transition``: ``to`` (state name);
* ``confirm``, ``pause``, ``resume``, ``step`` (one tick of a paused run), ``reset``, ``save_gains``,
  ``ping``: no fields;
* ``step_by_step``: ``on`` (bool);
* ``record``: ``on`` (bool): start recording the run into a new ``recording.mcap`` (in the
  engine's output folder) or stop (the file is finished off the servo thread, and the command
  acknowledged once it is written; a new recording is refused until then); telemetry's
  ``recording`` names the file;
* ``event``: ``name`` (string); a state visit holds at most ``MAX_PENDING_EVENTS`` distinct
  names (posted events clear when the state changes), one more is refused.

TELEOP ``{"v", "id", "sent", "target", "delta": [dx, dy, dz], "yaw"}``: world-frame step (m, each
``|d| <= MAX_TELEOP_STEP``) and yaw step (rad, ``|yaw| <= MAX_TELEOP_YAW``) of a teleoperable
target (:data:`wbosc.behaviors.runtime.commands.TELEOP`). The browser and ``wbosc teleop`` send
exactly this, built by :func:`teleop_for_key`.

EVENT ``{"v", "kind", "id", "message", "applied"}``: ``kind`` is ``ack`` (applied, between two
servo ticks, at engine wall time ``applied``; for ``save_gains``: written), ``rejected`` (never
reached the controller; the reason quotes at most ``PREVIEW_CHARS`` characters of a bad
value), ``info`` (save / reload results) or ``error``. ``message`` is at most
:data:`MAX_EVENT_TEXT` characters.

Limits: a COMMAND or TELEOP payload is at most :data:`MAX_MESSAGE_BYTES` (larger ones are dropped
by zenoh before the engine reads them, unanswered); the version ``v`` is the JSON integer ``1``.

TELEMETRY: :func:`wbosc.behaviors.runtime.telemetry.snapshot` (``time``, ``state``,
``time_in_state``, ``pending``, ``paused``, ``step_by_step``, ``tasks``, ``contacts``,
``objects``, ``com``, ``fault``, ``safety`` (null, or ``{"reason", "detail", "time", "mode"}`` once
the run is in safe mode), ``torque_max`` (largest joint torque sent in the last tick, N m),
``log``, ``breakpoint`` (the last ``pause_when`` hit: ``{time, state, condition}``, or null),
``events_pending`` (distinct events posted in this visit of the state; at most
:data:`~wbosc.behaviors.runtime.runner.MAX_PENDING_EVENTS`, more are refused),
``tensions``: ``[{pair, reference, estimate, sensed}]`` per contact pair (N)...; each task
has ``gains``: ``{name: [values]}``, the gains its policy really has, ``condition_number`` (κ, Eq 45;
null when infinite), ``infeasible`` (κ above the skill's ``infeasible`` condition on it, default
1000), ``uncontrollable`` (``[[...], ...]``: while infeasible, the unit task-space directions it
cannot move in, weakest first, seed Fig. 10; else ``[]``) and ``at`` (its frame's world position
while it has such directions, else null)) plus
``v``, ``seq``, ``wall`` (engine ``time.time()`` at the end of the tick the message reports),
``rtf`` (simulated / wall seconds over the last second, from the ``time`` and ``wall`` of that
second's messages: a client that received them all computes the same), ``tick_gap_ms`` (longest wall-clock
gap between two servo ticks since the previous telemetry message), ``support_scale_min`` (the smallest
factor the support governor of a ``guard: true`` skill scaled the motion references by over the last
second, 1 when it did not: :mod:`wbosc.controller.support_governor`), ``rejected`` (count of
rejected inputs since start), ``queries`` (``{"scene"|"skill": {"answered", "busy", "failed"}}``:
queries sent the answer, told to ask again (BUSY), whose reply failed, since start),
``deadline_misses``, ``worst_tick_ms``, ``late``, ``worst_late``,
``late_with`` and ``gc_worst_ms`` (servo loop iterations over the servo period, the longest, the
last and the longest late one with what ran in it, the misses by what ran, and the longest garbage
collection of each generation:
:mod:`wbosc.behaviors.live.deadlines`), ``dropped`` (inputs and events the engine had no room or budget
for: queues full, more events than it publishes per second), ``clients`` (live GUI / teleop
sessions), ``recording`` (the file the run is being recorded into, or null), ``teleop_targets``,
``bodies`` (``{"pos": [[x, y, z]...], "quat": [[w, x, y, z]...]}`` for the bodies of the scene
geometry, in its order), ``goals`` (``{task: [x, y, z]}`` for tasks with a point
goal). Each contact has ``name``, ``normal_force`` (N), ``cop``, ``force`` (the controller's estimate,
world force vector on the robot, N), ``sensed_force`` (what the plant senses, same frame),
``normal`` (surface normal, world), ``friction`` (μ), ``friction_margin`` (``μ - |f_t| / f_n`` of the
estimate: <= 0 outside the friction cone) and ``feasible``.

SKILL_INFO ``{"v", "name", "path", "initial_state", "states": [...], "terminal": [...],
"transitions": [[from, to, condition text, confirm]], "teleop_targets": [...]}``.

BUSY ``{"v", "busy", "retry_after"}``: the error reply of a queryable to a query over its rate
(:mod:`wbosc.behaviors.live.queryables`: the scene a few times a second, the skill more often);
``busy`` says what is limited, ``retry_after`` the seconds to wait before asking again.
"""

from __future__ import annotations

import json
import time
import uuid
from collections.abc import Iterator, Mapping
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Any

from wbosc.behaviors.runtime.commands import (
    COMMANDS,
    MAX_NAME_LENGTH,
    TELEOP,
    ArgumentError,
    name,
    number,
    parse_arguments,
    preview,
)

PROTOCOL_VERSION = 1
KEY_ROOT = f"wbosc/v{PROTOCOL_VERSION}"
DEFAULT_SESSION = "default"

MAX_MESSAGE_BYTES = 64 * 1024
#: Characters of an event's text.
MAX_EVENT_TEXT = 400
#: Longest wait (s) a client takes from a BUSY reply.
MAX_RETRY_AFTER = 5.0

#: Every COMMAND op (the command table's, in its order).
OPS = tuple(COMMANDS)
EVENT_KINDS = ("ack", "rejected", "info", "error")

#: Teleop keys shared by the browser hotkeys and the terminal client:
#: key -> (unit direction x, y, z, yaw sign). Steps are scaled by the client's step sizes.
#: (Not W/A/S/D/Q/E: the viser viewer uses those to fly the camera.)
TELEOP_KEYS: dict[str, tuple[float, float, float, float]] = {
    "I": (1.0, 0.0, 0.0, 0.0),
    "K": (-1.0, 0.0, 0.0, 0.0),
    "J": (0.0, 1.0, 0.0, 0.0),
    "L": (0.0, -1.0, 0.0, 0.0),
    "U": (0.0, 0.0, 1.0, 0.0),
    "O": (0.0, 0.0, -1.0, 0.0),
    "N": (0.0, 0.0, 0.0, 1.0),
    "M": (0.0, 0.0, 0.0, -1.0),
}
TELEOP_KEY_HELP = "I/K: +x/-x  J/L: +y/-y  U/O: +z/-z  N/M: +yaw/-yaw"
DEFAULT_TELEOP_STEP = 0.01  # m
DEFAULT_TELEOP_YAW_STEP = 0.05  # rad


class ProtocolError(ValueError):
    """A message that does not follow the protocol (malformed, out of range, non-finite)."""


# -- keys ---------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Keys:
    """All key expressions of one session."""

    session: str = DEFAULT_SESSION

    def __post_init__(self) -> None:
        if not self.session or any(c in self.session for c in "/*$?#"):
            raise ProtocolError(f"session name must be a non-empty key chunk, got {self.session!r}")

    @property
    def root(self) -> str:
        """The prefix of every key of the session."""
        return f"{KEY_ROOT}/{self.session}"

    def _key(self, suffix: str) -> str:
        return f"{self.root}/{suffix}"

    @property
    def telemetry(self) -> str:
        return self._key("telemetry")

    @property
    def cmd(self) -> str:
        return self._key("cmd")

    @property
    def teleop(self) -> str:
        return self._key("teleop")

    @property
    def events(self) -> str:
        return self._key("events")

    @property
    def scene(self) -> str:
        return self._key("scene")

    @property
    def skill(self) -> str:
        return self._key("skill")

    @property
    def engine_alive(self) -> str:
        return self._key("alive/engine")

    def client_alive(self, client_id: str) -> str:
        return self._key(f"alive/client/{client_id}")

    @property
    def clients_alive(self) -> str:
        return self._key("alive/client/*")


def new_id() -> str:
    """A short unique id for a client or a message."""
    return uuid.uuid4().hex[:12]


# -- encoding -----------------------------------------------------------------------------------
def _refuse_constant(name: str) -> float:
    raise ProtocolError(f"non-finite number {name} is not allowed")


def _unique_keys(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
    """A JSON object whose keys are all different: ``{"op": "ping", "op": "pause"}`` is
    ambiguous (readers disagree on which one wins), so it is refused, not read last-wins."""
    message = dict(pairs)
    if len(message) < len(pairs):  # rare: find the key for the message
        seen: set[str] = set()
        for key, _ in pairs:
            if key in seen:
                raise ProtocolError(f"duplicate key {preview(key)}: each field may appear once")
            seen.add(key)
    return message


def encode(message: Mapping[str, Any]) -> bytes:
    """JSON bytes of ``message`` with the protocol version; refuses non-finite numbers."""
    try:
        return json.dumps({"v": PROTOCOL_VERSION, **message}, allow_nan=False, separators=(",", ":")).encode()
    except ValueError as exc:
        raise ProtocolError(f"cannot encode message: {exc}") from None


def decode(payload: bytes, max_bytes: int | None = MAX_MESSAGE_BYTES) -> dict[str, Any]:
    """Parse a message: a JSON object of this protocol version (the integer ``1``, not ``true``
    or ``1.0``), without NaN/Infinity or a key repeated in any object, at most ``max_bytes`` long (None: no limit, for
    engine-produced telemetry, skill info and scene). Every failure is a :class:`ProtocolError`,
    including nesting too deep for the parser and integers too long to read."""
    if max_bytes is not None and len(payload) > max_bytes:
        raise ProtocolError(f"message too large ({len(payload)} bytes > {max_bytes})")
    try:
        message = json.loads(payload.decode("utf-8"), parse_constant=_refuse_constant, object_pairs_hook=_unique_keys)
    except ProtocolError:
        raise
    except RecursionError:
        raise ProtocolError("not valid JSON: nested too deeply") from None
    except (UnicodeDecodeError, ValueError) as exc:  # JSONDecodeError; an integer over 4300 digits
        raise ProtocolError(f"not valid JSON: {preview(str(exc))}") from None
    if not isinstance(message, dict):
        raise ProtocolError("a message must be a JSON object")
    version = message.get("v")
    if type(version) is not int or version != PROTOCOL_VERSION:
        raise ProtocolError(f"protocol version {preview(version)} is not {PROTOCOL_VERSION}")
    return message


def message_id(message: object) -> str | None:
    """The client-chosen ``id`` of a parsed message, if it is a usable one."""
    value = message.get("id") if isinstance(message, dict) else None
    return value if isinstance(value, str) and len(value) <= MAX_NAME_LENGTH else None


def message_id_of(payload: bytes) -> str | None:
    """Best-effort ``id`` of a payload that :func:`decode` refused, so the rejection can name it.

    An oversized payload is not parsed at all, and whatever the parse raises means "no id"."""
    if len(payload) > MAX_MESSAGE_BYTES:
        return None
    try:
        return message_id(json.loads(payload.decode("utf-8")))
    except (ValueError, RecursionError):  # UnicodeDecodeError and JSONDecodeError are ValueErrors
        return None


def decode_large(payload: bytes) -> dict[str, Any]:
    """:func:`decode` without the size limit (engine-produced telemetry, skill info, scene)."""
    return decode(payload, max_bytes=None)


def busy_reply(key: str, rate: float) -> bytes:
    """A queryable's error reply to a query over its rate (BUSY): what is limited and the wait (s)
    before asking again."""
    return encode({"busy": f"{key} is answered at most {rate:g} times a second", "retry_after": 1.0 / rate})


def retry_after(payload: bytes) -> float | None:
    """The wait (s) a BUSY reply asks for, or None when ``payload`` is another error."""
    try:
        wait = decode(payload).get("retry_after")
    except ProtocolError:
        return None
    return float(wait) if isinstance(wait, (int, float)) and 0.0 <= wait <= MAX_RETRY_AFTER else None


# -- field validation ---------------------------------------------------------------------------
@contextmanager
def _as_protocol_errors() -> Iterator[None]:
    """A bad field (the command table's :class:`~wbosc.behaviors.runtime.commands.ArgumentError`)
    is a :class:`ProtocolError` of the message."""
    try:
        yield
    except ArgumentError as exc:
        raise ProtocolError(str(exc)) from None


def _header(message: Mapping[str, Any]) -> tuple[str, float]:
    with _as_protocol_errors():
        return name(message.get("id"), "id"), number(message.get("sent", 0.0), "sent", 0.0, 1e12)


# -- commands -----------------------------------------------------------------------------------
@dataclass(frozen=True)
class Command:
    """A validated COMMAND; ``args`` holds the op's fields (validated, plain values)."""

    id: str
    sent: float
    op: str
    args: dict[str, Any]


def parse_command(message: Mapping[str, Any]) -> Command:
    """Validate a decoded COMMAND against the command table; raises :class:`ProtocolError` naming
    the bad field."""
    message_id, sent = _header(message)
    op = message.get("op")
    if op not in OPS:
        raise ProtocolError(f"unknown op {preview(op)}; ops: {', '.join(OPS)}")
    with _as_protocol_errors():
        args = parse_arguments(COMMANDS[op], message)
    return Command(message_id, sent, op, args)


def command(op: str, **fields: Any) -> dict[str, Any]:
    """A COMMAND message (validated before it is sent)."""
    message = {"id": new_id(), "sent": time.time(), "op": op, **fields}
    parse_command({"v": PROTOCOL_VERSION, **message})
    return message


# -- teleop -------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Teleop:
    """A validated TELEOP step."""

    id: str
    sent: float
    target: str
    delta: tuple[float, float, float]
    yaw: float

    @property
    def args(self) -> dict[str, Any]:
        """The step as the command table's :data:`~wbosc.behaviors.runtime.commands.TELEOP` arguments."""
        return {"target": self.target, "delta": list(self.delta), "yaw": self.yaw}


def parse_teleop(message: Mapping[str, Any]) -> Teleop:
    """Validate a decoded TELEOP step (:data:`~wbosc.behaviors.runtime.commands.TELEOP`)."""
    message_id, sent = _header(message)
    with _as_protocol_errors():
        args = parse_arguments(TELEOP, message)
    delta = args["delta"]
    return Teleop(message_id, sent, args["target"], (delta[0], delta[1], delta[2]), args["yaw"])


def teleop_for_key(target: str, key: str, step: float = DEFAULT_TELEOP_STEP,
                   yaw_step: float = DEFAULT_TELEOP_YAW_STEP) -> dict[str, Any]:
    """The TELEOP message for one press of ``key`` (see :data:`TELEOP_KEYS`)."""
    upper = key.upper()
    if upper not in TELEOP_KEYS:
        raise ProtocolError(f"unknown teleop key {key!r}; keys: {TELEOP_KEY_HELP}")
    x, y, z, yaw = TELEOP_KEYS[upper]
    message = {"id": new_id(), "sent": time.time(), "target": target,
               "delta": [x * step, y * step, z * step], "yaw": yaw * yaw_step}
    parse_teleop({"v": PROTOCOL_VERSION, **message})
    return message


# -- events -------------------------------------------------------------------------------------
def event(kind: str, message_id: str | None, text: str, applied: float | None = None) -> dict[str, Any]:
    if kind not in EVENT_KINDS:
        raise ProtocolError(f"unknown event kind {kind!r}")
    if len(text) > MAX_EVENT_TEXT:
        text = text[: MAX_EVENT_TEXT - 3] + "..."
    return {"kind": kind, "id": message_id, "message": text, "applied": applied}


def parse_event(message: Mapping[str, Any]) -> dict[str, Any]:
    if message.get("kind") not in EVENT_KINDS or not isinstance(message.get("message"), str):
        raise ProtocolError(f"malformed event {dict(message)!r}")
    return dict(message)


def parse_telemetry(message: Mapping[str, Any]) -> dict[str, Any]:
    """Check the fields a client relies on; returns the message."""
    for key, kind in (("state", str), ("time", (int, float)), ("tasks", list), ("contacts", list),
                      ("objects", dict), ("rejected", int), ("rtf", (int, float)), ("seq", int)):
        if not isinstance(message.get(key), kind):
            raise ProtocolError(f"telemetry field '{key}' missing or malformed")
    return dict(message)
