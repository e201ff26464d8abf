"""The engine <-> client wire protocol: zenoh key expressions and JSON message schemas.

Both sides (the engine in :mod:`wbosc.behaviors.live.service`, the GUI in :mod:`wbosc.gui.app`, the terminal
teleop client in :mod:`wbosc.gui.teleop`, the latency benchmark) import this module; nothing else
defines a key or a message field. Version ``v1``; a change to a key or a field that an old peer
would misread bumps :data:`PROTOCOL_VERSION` (and therefore every key).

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
``Infinity``) are refused at parse time. Messages:

COMMAND ``{"v", "id", "sent", "op", ...}``; ``id`` a client-chosen string echoed in the EVENT,
``sent`` the sender's ``time.time()`` (for latency measurement). ``op`` and its fields:

* ``set_gains``: ``task`` and one or more of :data:`GAIN_NAMES` (``kp``, ``kd`` for motion
  tasks; ``ki``, ``kp``, ``kv`` for force tasks: the task's ``gains`` in telemetry), each a number
  or list of numbers in ``[0, MAX_GAIN]``;
* ``set_goal``: ``task``, ``value`` (list of 1..MAX_GOAL_SIZE numbers, each ``|x| <= MAX_GOAL_ABS``);
* ``set_tension``: ``pair`` (``"a-b"``, two contacts of the state), ``value`` (N, ``|x| <= MAX_TENSION``);
* ``set_internal_force_gains``: one or more of ``kp``, ``ki``, ``limit`` (the PI feedback on the
  sensed internal forces of the state, ``internal_forces`` in telemetry), each a number in
  ``[0, MAX_INTERNAL_FORCE_GAINS[name]]``;
* ``force_transition``: ``to`` (state name);
* ``confirm``, ``pause``, ``resume``, ``reset``, ``save_gains``, ``ping``: no fields;
* ``step_by_step``: ``on`` (bool);
* ``event``: ``name`` (string).

TELEOP ``{"v", "id", "sent", "target", "delta": [dx, dy, dz], "yaw"}``: world-frame step (m, each
``|d| <= MAX_TELEOP_STEP``) and yaw step (rad, ``|yaw| <= MAX_TELEOP_YAW``) of a teleoperable
target. The browser and ``wbosc teleop`` send exactly this, built by :func:`teleop_for_key`.

EVENT ``{"v", "kind", "id", "message", "applied"}``: ``kind`` is ``ack`` (applied, between two
servo ticks, at engine wall time ``applied``; for ``save_gains``: written), ``rejected`` (never
reached the controller; the reason quotes at most :data:`PREVIEW_CHARS` characters of a bad
value), ``info`` (save / reload results) or ``error``. ``message`` is at most
:data:`MAX_EVENT_TEXT` characters.

Limits: a COMMAND or TELEOP payload is at most :data:`MAX_MESSAGE_BYTES` (larger ones are dropped
by zenoh before the engine reads them, unanswered); the version ``v`` is the JSON integer ``1``.

TELEMETRY: :meth:`wbosc.behaviors.runtime.runner.BehaviorRunner.snapshot` (``time``, ``state``,
``time_in_state``, ``pending``, ``paused``, ``step_by_step``, ``tasks``, ``contacts``,
``objects``, ``com``, ``fault``, ``safety`` (null, or ``{"reason", "detail", "time", "mode"}`` once
the run is in safe mode), ``torque_max`` (largest joint torque sent in the last tick, N m),
``log``, ``tensions``: ``[{pair, reference, estimate, sensed}]`` per contact pair (N)...; each task
has ``gains``: ``{name: [values]}``, the gains its policy really has) plus
``v``, ``seq``, ``wall`` (engine ``time.time()``),
``rtf`` (simulated / wall seconds over the last second), ``tick_gap_ms`` (longest wall-clock
gap between two servo ticks since the previous telemetry message), ``rejected`` (count of
rejected inputs since start), ``dropped`` (inputs and events the engine had no room or budget
for: queues full, more events than it publishes per second), ``clients`` (live GUI / teleop
sessions), ``teleop_targets``, ``bodies`` (``{"pos": [[x, y, z]...], "quat": [[w, x, y, z]...]}`` for the bodies
of the scene geometry, in its order), ``goals`` (``{task: [x, y, z]}`` for tasks with a point
goal). Each contact has ``name``, ``normal_force`` (N), ``cop``, ``force`` (the controller's estimate,
world force vector on the robot, N), ``sensed_force`` (what the plant senses, same frame),
``normal`` (surface normal, world), ``friction`` (μ), ``friction_margin`` (``μ - |f_t| / f_n`` of the
estimate: <= 0 outside the friction cone) and ``feasible``.

SKILL_INFO ``{"v", "name", "path", "initial_state", "states": [...], "terminal": [...],
"transitions": [[from, to, condition text, confirm]], "teleop_targets": [...]}``.
"""

from __future__ import annotations

import json
import math
import time
import uuid
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

PROTOCOL_VERSION = 1
KEY_ROOT = f"wbosc/v{PROTOCOL_VERSION}"
DEFAULT_SESSION = "default"

#: Largest accepted gain (kp in 1/s^2, kd in 1/s).
MAX_GAIN = 1.0e5
#: Every gain name a task may have (a task's policy has some of them).
GAIN_NAMES = ("kp", "kd", "ki", "kv")
#: Largest accepted internal tension reference (N).
MAX_TENSION = 500.0
#: Largest accepted internal-force feedback gain, by name: ``kp`` (N per N of error; above ~1 the
#: loop amplifies the sensing noise), ``ki`` (1/s) and ``limit`` (clamp of the integral, N or N m).
MAX_INTERNAL_FORCE_GAINS = {"kp": 10.0, "ki": 1000.0, "limit": 1000.0}
#: Largest accepted goal component (m or rad) and goal length.
MAX_GOAL_ABS = 100.0
MAX_GOAL_SIZE = 64
#: Largest accepted teleop step per message.
MAX_TELEOP_STEP = 0.25  # m
MAX_TELEOP_YAW = 0.8  # rad
MAX_NAME_LENGTH = 200
MAX_MESSAGE_BYTES = 64 * 1024
#: Characters of a bad value echoed in a rejection, and of an event's text.
PREVIEW_CHARS = 60
MAX_EVENT_TEXT = 400

NO_FIELD_OPS = ("confirm", "pause", "resume", "reset", "save_gains", "ping")
OPS = ("set_gains", "set_goal", "set_tension", "set_internal_force_gains", "force_transition", "step_by_step",
       "event", *NO_FIELD_OPS)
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


def encode(message: Mapping[str, Any]) -> bytes:
    """JSON bytes of ``message`` with the protocol version; refuses non-finite numbers."""
    try:
        return json.dumps({"v": PROTOCOL_VERSION, **message}, allow_nan=False, separators=(",", ":")).encode()
    except ValueError as exc:
        raise ProtocolError(f"cannot encode message: {exc}") from None


def decode(payload: bytes, max_bytes: int | None = MAX_MESSAGE_BYTES) -> dict[str, Any]:
    """Parse a message: a JSON object of this protocol version (the integer ``1``, not ``true``
    or ``1.0``), without NaN/Infinity, at most ``max_bytes`` long (None: no limit, for
    engine-produced telemetry, skill info and scene). Every failure is a :class:`ProtocolError`,
    including nesting too deep for the parser and integers too long to read."""
    if max_bytes is not None and len(payload) > max_bytes:
        raise ProtocolError(f"message too large ({len(payload)} bytes > {max_bytes})")
    try:
        message = json.loads(payload.decode("utf-8"), parse_constant=_refuse_constant)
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


def preview(value: object, limit: int = PREVIEW_CHARS) -> str:
    """A short ``repr`` of a client's value for a rejection: at most ``limit`` characters, so a
    megabyte of bad input is never echoed back (nor formatted in full)."""
    if isinstance(value, (str, bytes, list)) and len(value) > limit:
        value = value[:limit]
    elif isinstance(value, dict) and len(value) > 4:
        value = dict(list(value.items())[:4])
    try:
        text = repr(value)
    except (ValueError, RecursionError):  # an int over 4300 digits; a deeply nested list
        text = f"<{type(value).__name__}>"
    return text if len(text) <= limit else text[: limit - 3] + "..."


def decode_large(payload: bytes) -> dict[str, Any]:
    """:func:`decode` without the size limit (engine-produced telemetry, skill info, scene)."""
    return decode(payload, max_bytes=None)


# -- field validation ---------------------------------------------------------------------------
def _number(value: Any, field: str, low: float, high: float) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ProtocolError(f"'{field}' must be a number, got {preview(value)}")
    try:
        number = float(value)
    except OverflowError:  # an integer beyond the float range (309+ digits)
        raise ProtocolError(f"'{field}' is out of range [{low:g}, {high:g}]") from None
    if not math.isfinite(number):
        raise ProtocolError(f"'{field}' must be finite, got {number!r}")
    if not low <= number <= high:
        raise ProtocolError(f"'{field}' = {number:g} is out of range [{low:g}, {high:g}]")
    return number


def _name(value: Any, field: str) -> str:
    if not isinstance(value, str) or not value or len(value) > MAX_NAME_LENGTH:
        raise ProtocolError(f"'{field}' must be a non-empty string of at most {MAX_NAME_LENGTH} characters, "
                            f"got {preview(value)}")
    return value


def _gain(value: Any, field: str) -> float | list[float]:
    if isinstance(value, list):
        if not 1 <= len(value) <= MAX_GOAL_SIZE:
            raise ProtocolError(f"'{field}' must have 1..{MAX_GOAL_SIZE} entries")
        return [_number(v, field, 0.0, MAX_GAIN) for v in value]
    return _number(value, field, 0.0, MAX_GAIN)


def _vector(value: Any, field: str, size: int | None, bound: float) -> list[float]:
    if not isinstance(value, list) or not value or len(value) > MAX_GOAL_SIZE:
        raise ProtocolError(f"'{field}' must be a list of 1..{MAX_GOAL_SIZE} numbers, got {preview(value)}")
    if size is not None and len(value) != size:
        raise ProtocolError(f"'{field}' must have {size} numbers, got {len(value)}")
    return [_number(v, field, -bound, bound) for v in value]


def _header(message: Mapping[str, Any]) -> tuple[str, float]:
    return _name(message.get("id"), "id"), _number(message.get("sent", 0.0), "sent", 0.0, 1e12)


# -- commands -----------------------------------------------------------------------------------
@dataclass(frozen=True)
class Command:
    """A validated COMMAND; ``args`` holds the op's fields (validated, plain values)."""

    id: str
    sent: float
    op: str
    args: dict[str, Any]


def parse_command(message: Mapping[str, Any]) -> Command:
    """Validate a decoded COMMAND; raises :class:`ProtocolError` naming the bad field."""
    message_id, sent = _header(message)
    op = message.get("op")
    if op not in OPS:
        raise ProtocolError(f"unknown op {preview(op)}; ops: {', '.join(OPS)}")
    args: dict[str, Any] = {}
    if op == "set_gains":
        args["task"] = _name(message.get("task"), "task")
        for key in GAIN_NAMES:
            if message.get(key) is not None:
                args[key] = _gain(message[key], key)
        if not any(key in args for key in GAIN_NAMES):
            raise ProtocolError(f"set_gains needs one of {', '.join(map(repr, GAIN_NAMES))}")
    elif op == "set_goal":
        args["task"] = _name(message.get("task"), "task")
        args["value"] = _vector(message.get("value"), "value", None, MAX_GOAL_ABS)
    elif op == "set_tension":
        args["pair"] = _name(message.get("pair"), "pair")
        args["value"] = _number(message.get("value"), "value", -MAX_TENSION, MAX_TENSION)
    elif op == "set_internal_force_gains":
        for key, high in MAX_INTERNAL_FORCE_GAINS.items():
            if message.get(key) is not None:
                args[key] = _number(message[key], key, 0.0, high)
        if not args:
            raise ProtocolError(f"set_internal_force_gains needs one of {', '.join(map(repr, MAX_INTERNAL_FORCE_GAINS))}")
    elif op == "force_transition":
        args["to"] = _name(message.get("to"), "to")
    elif op == "step_by_step":
        if not isinstance(message.get("on"), bool):
            raise ProtocolError(f"'on' must be true or false, got {preview(message.get('on'))}")
        args["on"] = message["on"]
    elif op == "event":
        args["name"] = _name(message.get("name"), "name")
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


def parse_teleop(message: Mapping[str, Any]) -> Teleop:
    message_id, sent = _header(message)
    target = _name(message.get("target"), "target")
    delta = _vector(message.get("delta"), "delta", 3, MAX_TELEOP_STEP)
    yaw = _number(message.get("yaw", 0.0), "yaw", -MAX_TELEOP_YAW, MAX_TELEOP_YAW)
    return Teleop(message_id, sent, target, (delta[0], delta[1], delta[2]), yaw)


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
