"""Who may use the GUI's web server: pages of this server, reached by an allowed host name.

viser serves the page and its websocket from one ``websockets`` server (viser.infra.WebsockServer)
and has no hook for the opening handshake. :func:`guarded_viser_server` builds the ViserServer
while ``websockets.asyncio.server.serve`` — what viser's server thread calls to listen, before
the constructor returns — is wrapped so that its ``process_request`` checks every request first:

* the ``Host`` header must name an allowed host: ``localhost``, ``127.0.0.1``, ``::1``, the address
  the server is bound to, and the names given with ``--allow-host``. A page of another site whose
  name resolves to 127.0.0.1 (DNS rebinding) is refused;
* a websocket upgrade that carries an ``Origin`` (every browser sends one) must come from this
  very server: ``http(s)://`` plus the same host and port as ``Host``. A page of another site can
  no longer open the socket that pauses the engine or saves gains (cross-site websocket
  hijacking). Clients that are not browsers send no Origin and can forge any header anyway: this
  protects browsers; zenoh's access control protects the engine (:mod:`wbosc.behaviors.live.zenoh_session`).

A refused request gets HTTP 403 and one line saying why.
"""

from __future__ import annotations

import http
from collections.abc import Callable, Iterable, Iterator
from contextlib import contextmanager
from typing import Any
from urllib.parse import urlsplit

import viser
import websockets.asyncio.server as ws_server

LOCAL_HOSTS = ("localhost", "127.0.0.1", "::1")
ANY_ADDRESS = ("0.0.0.0", "::", "")


def _hostname(netloc: str) -> str:
    """The host part of ``host[:port]`` / ``[v6]:port``, lower case."""
    return (urlsplit(f"//{netloc}").hostname or "").lower()


class AccessPolicy:
    """Checks of the Host and Origin headers of one server's requests."""

    def __init__(self, bind_host: str, allow_hosts: Iterable[str] = ()) -> None:
        hosts = set(LOCAL_HOSTS) | {h.lower().strip("[]") for h in allow_hosts}
        if bind_host not in ANY_ADDRESS:
            hosts.add(bind_host.lower().strip("[]"))
        self.hosts = frozenset(hosts)
        self.refused = 0

    def refusal(self, headers: Any) -> str | None:
        """Why a request with these headers is refused, or None when it is allowed."""
        host = headers.get("Host", "")
        if _hostname(host) not in self.hosts:
            return (f"host '{host}' is not allowed; allowed: {', '.join(sorted(self.hosts))} "
                    "(start the GUI with --allow-host NAME to add one)")
        origin = headers.get("Origin")
        if headers.get("Upgrade", "").lower() == "websocket" and origin is not None:
            parts = urlsplit(origin)
            if parts.scheme not in ("http", "https") or parts.netloc.lower() != host.lower():
                return f"origin '{origin}' is not this server (http://{host})"
        return None

    def guard(self, process_request: Callable | None) -> Callable:
        """A ``process_request`` that refuses what :meth:`refusal` refuses, then defers to the original."""
        def checked(connection: ws_server.ServerConnection, request: Any) -> Any:
            reason = self.refusal(request.headers)
            if reason is not None:
                self.refused += 1
                return connection.respond(http.HTTPStatus.FORBIDDEN, f"{reason}\n")
            return process_request(connection, request) if process_request is not None else None

        return checked


@contextmanager
def _serve_guarded(policy: AccessPolicy) -> Iterator[None]:
    original = ws_server.serve

    def serve(*args: Any, **kwargs: Any) -> Any:
        kwargs["process_request"] = policy.guard(kwargs.get("process_request"))
        return original(*args, **kwargs)

    ws_server.serve = serve  # type: ignore[misc, assignment]  # serve is a class: patched for the block, restored below
    try:
        yield
    finally:
        ws_server.serve = original  # type: ignore[misc]  # restored


def guarded_viser_server(host: str, port: int,
                         allow_hosts: Iterable[str] = ()) -> tuple[viser.ViserServer, AccessPolicy]:
    """A ViserServer on ``host:port`` (the next free port if taken) whose every request is
    checked by an :class:`AccessPolicy`; both are returned."""
    policy = AccessPolicy(host, allow_hosts)
    with _serve_guarded(policy):
        server = viser.ViserServer(host=host, port=port)
    return server, policy
