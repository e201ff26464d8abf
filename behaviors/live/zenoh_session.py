"""Embedded zenoh sessions: peer mode, explicit endpoints, no scouting.

Every wbosc process opens one peer session (no router needed). The engine listens on
``tcp/127.0.0.1:<port>``; clients connect to it (and listen on an ephemeral loopback port so
other peers can reach them). Multicast and gossip scouting are off, so nothing is discovered or
announced beyond the endpoints given. To go through a router or reach other machines, pass
``--connect tcp/HOST:PORT`` (and ``--listen tcp/0.0.0.0:PORT`` to accept remote peers).
"""

from __future__ import annotations

import argparse
import json
import socket
from collections.abc import Sequence

import zenoh

DEFAULT_ZENOH_PORT = 7447
LOOPBACK = "127.0.0.1"
#: Largest message (after defragmentation) an engine session accepts on any key.
MAX_RX_MESSAGE_BYTES = 256 * 1024


def endpoint(port: int, host: str = LOOPBACK) -> str:
    return f"tcp/{host}:{port}"


def free_port(host: str = LOOPBACK) -> int:
    """A TCP port that was free a moment ago (for tests and automatic choices)."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as probe:
        probe.bind((host, 0))
        return int(probe.getsockname()[1])


def port_is_free(port: int, host: str = LOOPBACK) -> bool:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as probe:
        try:
            probe.bind((host, port))
        except OSError:
            return False
        return True


def make_config(listen: Sequence[str], connect: Sequence[str] = ()) -> zenoh.Config:
    """Peer-mode config listening on ``listen`` and connecting to ``connect``, scouting off."""
    config = zenoh.Config()
    config.insert_json5("mode", '"peer"')
    config.insert_json5("listen/endpoints", json.dumps(list(listen)))
    config.insert_json5("connect/endpoints", json.dumps(list(connect)))
    config.insert_json5("scouting/multicast/enabled", "false")
    config.insert_json5("scouting/gossip/enabled", "false")
    # Reconnect quickly to a restarted engine (zenoh retries the connect endpoints).
    config.insert_json5("connect/retry", json.dumps({"period_init_ms": 250, "period_max_ms": 1000, "period_increase_factor": 2}))
    return config


def limit_ingress(config: zenoh.Config, key_exprs: Sequence[str], max_bytes: int) -> zenoh.Config:
    """Make zenoh itself drop what a client sends on ``key_exprs`` above ``max_bytes`` (payload
    plus attachment), before Python sees or copies it; everything else the session receives is
    capped at :data:`MAX_RX_MESSAGE_BYTES`. Shared memory is off, so a local peer cannot hand the
    engine large buffers either."""
    config.insert_json5("low_pass_filter", json.dumps([{
        "id": "wbosc-client-messages", "flows": ["ingress"], "messages": ["put", "query"],
        "key_exprs": list(key_exprs), "size_limit": int(max_bytes),
    }]))
    config.insert_json5("transport/link/rx/max_message_size", str(MAX_RX_MESSAGE_BYTES))
    config.insert_json5("transport/shared_memory/enabled", "false")
    return config


def open_session(listen: Sequence[str], connect: Sequence[str] = ()) -> zenoh.Session:
    """Open an embedded peer session (see :func:`make_config`)."""
    return zenoh.open(make_config(listen, connect))


def add_zenoh_args(parser: argparse.ArgumentParser, *, client: bool) -> None:
    """``--session``, ``--listen``, ``--connect`` (clients: ``--connect`` names the engine)."""
    parser.add_argument("--session", default="default", help="session name in the key expressions (default: default)")
    if client:
        parser.add_argument("--connect", action="append", default=None, metavar="ENDPOINT",
                            help=f"engine / router endpoint (default {endpoint(DEFAULT_ZENOH_PORT)}); repeatable")
        parser.add_argument("--listen", action="append", default=None, metavar="ENDPOINT",
                            help=f"endpoint this client listens on (default {endpoint(0)}, an ephemeral loopback port)")
    else:
        parser.add_argument("--listen", action="append", default=None, metavar="ENDPOINT",
                            help=f"endpoint the engine listens on (default {endpoint(DEFAULT_ZENOH_PORT)}, or the next "
                                 "free port if taken)")
        parser.add_argument("--connect", action="append", default=None, metavar="ENDPOINT",
                            help="router or other peers to connect to; repeatable")


def client_endpoints(args: argparse.Namespace) -> tuple[list[str], list[str]]:
    """(listen, connect) for a client from parsed :func:`add_zenoh_args` arguments."""
    return args.listen or [endpoint(0)], args.connect or [endpoint(DEFAULT_ZENOH_PORT)]


def engine_endpoints(args: argparse.Namespace) -> tuple[list[str], list[str]]:
    """(listen, connect) for the engine; the default port moves to a free one if taken."""
    if args.listen:
        return args.listen, args.connect or []
    port = DEFAULT_ZENOH_PORT
    while not port_is_free(port) and port < DEFAULT_ZENOH_PORT + 100:
        port += 1
    return [endpoint(port)], args.connect or []
