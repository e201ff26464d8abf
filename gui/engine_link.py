"""Client side of the protocol: one zenoh peer session attached to a running engine.

Used by the GUI, ``wbosc teleop`` and the latency benchmark. The link declares the client's own
liveliness token and watches the engine's: ``on_engine(True/False)`` fires when the engine
appears or disappears (a restarted engine is picked up again: zenoh retries the connect
endpoint). Callbacks run on zenoh threads; keep them short.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable, Sequence
from typing import Any

import zenoh

from wbosc.behaviors.live import protocol
from wbosc.behaviors.live.zenoh_session import ZenohSecurity, open_session


class EngineLink:
    """Publish commands / teleop steps, receive telemetry and events, query scene and skill."""

    def __init__(
        self,
        listen: Sequence[str],
        connect: Sequence[str],
        session: str = protocol.DEFAULT_SESSION,
        *,
        on_telemetry: Callable[[dict[str, Any]], None] | None = None,
        on_event: Callable[[dict[str, Any]], None] | None = None,
        on_engine: Callable[[bool], None] | None = None,
        security: ZenohSecurity | None = None,
    ) -> None:
        self.keys = protocol.Keys(session)
        self.client_id = protocol.new_id()
        self._on_telemetry = on_telemetry
        self._on_event = on_event
        self._on_engine = on_engine
        self.engine_alive = threading.Event()
        self.session = open_session(listen, connect, security)
        z, keys = self.session, self.keys
        self._cmd = z.declare_publisher(keys.cmd, congestion_control=zenoh.CongestionControl.BLOCK, express=True)
        self._teleop = z.declare_publisher(keys.teleop, congestion_control=zenoh.CongestionControl.BLOCK, express=True)
        self._declared = [
            z.declare_subscriber(keys.telemetry, self._telemetry_sample),
            z.declare_subscriber(keys.events, self._event_sample),
            z.liveliness().declare_subscriber(keys.engine_alive, self._engine_sample, history=True),
            z.liveliness().declare_token(keys.client_alive(self.client_id)),
        ]

    # -- incoming -------------------------------------------------------------------------------
    def _telemetry_sample(self, sample: zenoh.Sample) -> None:
        if self._on_telemetry is None:
            return
        try:
            message = protocol.parse_telemetry(protocol.decode_large(sample.payload.to_bytes()))
        except ValueError:  # ProtocolError included
            return  # a foreign or future-version publisher on the key: ignore
        self._on_telemetry(message)

    def _event_sample(self, sample: zenoh.Sample) -> None:
        if self._on_event is None:
            return
        try:
            message = protocol.parse_event(protocol.decode(sample.payload.to_bytes()))
        except protocol.ProtocolError:
            return
        self._on_event(message)

    def _engine_sample(self, sample: zenoh.Sample) -> None:
        alive = sample.kind == zenoh.SampleKind.PUT
        if alive:
            self.engine_alive.set()
        else:
            self.engine_alive.clear()
        if self._on_engine is not None:
            self._on_engine(alive)

    # -- outgoing -------------------------------------------------------------------------------
    def send_command(self, op: str, **fields: Any) -> str:
        """Validate and publish a COMMAND; returns its id (echoed by the engine's event)."""
        message = protocol.command(op, **fields)
        self._cmd.put(protocol.encode(message))
        return message["id"]

    def send_teleop(self, message: dict[str, Any]) -> str:
        """Publish a TELEOP message built by :func:`wbosc.behaviors.live.protocol.teleop_for_key`."""
        self._teleop.put(protocol.encode(message))
        return message["id"]

    def send_raw(self, channel: str, payload: bytes) -> None:
        """Publish unvalidated bytes on ``cmd`` or ``teleop`` (tests of the engine's validation)."""
        (self._cmd if channel == "cmd" else self._teleop).put(payload)

    def query(self, key: str, timeout: float = 10.0, stop: threading.Event | None = None) -> bytes:
        """The first answer of a queryable (``keys.scene`` / ``keys.skill``) within ``timeout`` s.

        The engine answers each queryable at a bounded rate (:mod:`wbosc.behaviors.live.queryables`);
        a query over it gets a BUSY reply, and this asks again after the wait it names, until the
        timeout or ``stop`` is set. A query that ends without any reply (no engine there, or its
        queue of queries full) raises :class:`TimeoutError` at once: the caller decides whether to
        ask again (the GUI does, while the engine's liveliness token says it is there)."""
        deadline = time.monotonic() + timeout
        while True:
            busy: float | None = None
            for reply in self.session.get(key, timeout=max(deadline - time.monotonic(), 1e-3)):
                if reply.ok is not None:
                    return reply.ok.payload.to_bytes()
                payload = reply.err.payload.to_bytes()
                busy = protocol.retry_after(payload)
                if busy is None and reply.replier_id is not None:  # the engine's error, not zenoh's own
                    raise ValueError(f"{key}: the engine replied with an error: {payload[:200]!r}")
            if busy is None:
                raise TimeoutError(f"no reply on {key} within {timeout:g} s")
            if time.monotonic() + busy >= deadline:
                raise TimeoutError(f"{key}: the engine stayed busy for {timeout:g} s")
            if stop is None:
                time.sleep(busy)
            elif stop.wait(busy):
                raise TimeoutError(f"{key}: stopped while the engine was busy")

    def skill_info(self, timeout: float = 10.0, stop: threading.Event | None = None) -> dict[str, Any]:
        """The running skill's description (``keys.skill``, see :meth:`query` for ``timeout`` and ``stop``)."""
        return protocol.decode_large(self.query(self.keys.skill, timeout, stop))

    def wait_engine(self, timeout: float) -> bool:
        return self.engine_alive.wait(timeout)

    def close(self) -> None:
        self.session.close()


def wait_for(predicate: Callable[[], bool], timeout: float, period: float = 0.01) -> bool:
    """Poll ``predicate`` until it holds or ``timeout`` seconds pass."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if predicate():
            return True
        time.sleep(period)
    return predicate()
