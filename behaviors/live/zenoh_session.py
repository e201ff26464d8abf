"""Embedded zenoh sessions: peer mode, explicit endpoints, no scouting; authentication and
access control when the engine is reachable beyond this machine.

Every wbosc process opens one peer session (no router needed). The engine listens on
``tcp/127.0.0.1:<port>``; clients connect to it (and listen on an ephemeral loopback port so
other peers can reach them). Multicast and gossip scouting are off, so nothing is discovered or
announced beyond the endpoints given. To go through a router or reach other machines, pass
``--connect tcp/HOST:PORT`` (and ``--listen`` a non-loopback endpoint to accept remote peers).

An engine listening beyond loopback must authenticate its peers (it refuses to start otherwise,
unless ``--zenoh-insecure``), with zenoh's own mechanisms (:class:`ZenohSecurity`):

* ``--zenoh-users FILE``: zenoh's user/password authentication; FILE holds one ``user:password``
  per line (keep it private: ``chmod 600``). A peer that presents no or wrong credentials gets
  no session at all.
* zenoh access control on top (:func:`access_control`): the users may use this session's keys
  only; those named with ``--zenoh-viewer NAME`` may watch (telemetry, events, scene, skill,
  liveliness) but not command (``cmd`` and ``teleop`` puts are denied to them).
* Clients present ``--zenoh-user NAME`` and the password from ``--zenoh-password-file FILE`` or
  the ``WBOSC_ZENOH_PASSWORD`` environment variable (never on the command line, which other users
  can read).
* TLS: listen on ``tls/HOST:PORT`` and give the certificates in a zenoh JSON5 file with
  ``--zenoh-config FILE`` (``transport.link.tls.listen_certificate`` / ``listen_private_key`` on
  the engine, ``root_ca_certificate`` on clients); user/password authentication then runs inside
  the encrypted link.
"""

from __future__ import annotations

import argparse
import ipaddress
import json
import os
import socket
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import zenoh

DEFAULT_ZENOH_PORT = 7447
LOOPBACK = "127.0.0.1"
#: Largest message (after defragmentation) an engine session accepts on any key.
MAX_RX_MESSAGE_BYTES = 256 * 1024
PASSWORD_VARIABLE = "WBOSC_ZENOH_PASSWORD"
#: What a watching user may send to the engine, and what every user may receive from it.
WATCH_MESSAGES = ["declare_subscriber", "query", "liveliness_token", "liveliness_query",
                  "declare_liveliness_subscriber"]
ALL_MESSAGES = ["put", "delete", "declare_subscriber", "query", "reply", "declare_queryable", "liveliness_token",
                "liveliness_query", "declare_liveliness_subscriber"]


@dataclass(frozen=True)
class ZenohSecurity:
    """Authentication and access control of a session (see the module docstring).

    Engine side: ``users_file`` (zenoh's user:password dictionary) and ``viewers`` (users who may
    only watch). Client side (or an engine connecting out): ``user`` and ``password``. Both:
    ``config_file``, a zenoh JSON5 configuration the session starts from (TLS certificates...)."""

    users_file: Path | None = None
    viewers: tuple[str, ...] = ()
    user: str | None = None
    password: str | None = None
    config_file: Path | None = None

    def users(self) -> list[str]:
        """The user names of ``users_file``."""
        if self.users_file is None:
            return []
        lines = Path(self.users_file).read_text(encoding="utf-8").splitlines()
        return [line.split(":", 1)[0].strip() for line in lines if ":" in line and not line.lstrip().startswith("#")]


def access_control(session_root: str, operators: Sequence[str], viewers: Sequence[str]) -> dict:
    """zenoh ``access_control`` of an engine: everything else denied; on ``session_root/**``,
    every user receives what the engine publishes and may watch; ``operators`` may also put
    commands and teleop steps."""
    keys = [f"{session_root}/**"]
    rules = [
        {"id": "receive", "messages": ALL_MESSAGES, "flows": ["egress"], "permission": "allow", "key_exprs": keys},
        {"id": "watch", "messages": WATCH_MESSAGES, "flows": ["ingress"], "permission": "allow", "key_exprs": keys},
        {"id": "command", "messages": ["put"], "flows": ["ingress"], "permission": "allow",
         "key_exprs": [f"{session_root}/cmd", f"{session_root}/teleop"]},
    ]
    subjects, policies = [], []
    if operators:
        subjects.append({"id": "operators", "usernames": list(operators)})
        policies.append({"rules": ["receive", "watch", "command"], "subjects": ["operators"]})
    if viewers:
        subjects.append({"id": "viewers", "usernames": list(viewers)})
        policies.append({"rules": ["receive", "watch"], "subjects": ["viewers"]})
    return {"enabled": True, "default_permission": "deny", "rules": rules, "subjects": subjects, "policies": policies}


def is_loopback(text: str) -> bool:
    """Whether an endpoint (``tcp/HOST:PORT``, ``tls/...``) listens on this machine only."""
    address = text.partition("/")[2].split("#", 1)[0]
    host = address.rpartition(":")[0].strip("[]") or address
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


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


def make_config(listen: Sequence[str], connect: Sequence[str] = (), security: ZenohSecurity | None = None,
                session_root: str | None = None) -> zenoh.Config:
    """Peer-mode config listening on ``listen`` and connecting to ``connect``, scouting off, with
    ``security`` (an engine's access control covers ``session_root``)."""
    security = security or ZenohSecurity()
    config = zenoh.Config.from_file(str(security.config_file)) if security.config_file else zenoh.Config()
    config.insert_json5("mode", '"peer"')
    config.insert_json5("listen/endpoints", json.dumps(list(listen)))
    config.insert_json5("connect/endpoints", json.dumps(list(connect)))
    config.insert_json5("scouting/multicast/enabled", "false")
    config.insert_json5("scouting/gossip/enabled", "false")
    # Reconnect quickly to a restarted engine (zenoh retries the connect endpoints).
    config.insert_json5("connect/retry", json.dumps({"period_init_ms": 250, "period_max_ms": 1000,
                                                     "period_increase_factor": 2}))
    if security.user is not None:
        config.insert_json5("transport/auth/usrpwd/user", json.dumps(security.user))
        config.insert_json5("transport/auth/usrpwd/password", json.dumps(security.password or ""))
    if security.users_file is not None:
        config.insert_json5("transport/auth/usrpwd/dictionary_file", json.dumps(str(security.users_file)))
        if session_root is not None:
            operators = [name for name in security.users() if name not in security.viewers]
            config.insert_json5("access_control", json.dumps(access_control(session_root, operators, security.viewers)))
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


def open_session(listen: Sequence[str], connect: Sequence[str] = (),
                 security: ZenohSecurity | None = None) -> zenoh.Session:
    """Open an embedded peer session (see :func:`make_config`)."""
    return zenoh.open(make_config(listen, connect, security))


def add_security_args(parser: argparse.ArgumentParser | argparse._ArgumentGroup, *, engine: bool) -> None:
    """The authentication / access-control / TLS options (see the module docstring)."""
    if engine:
        parser.add_argument("--zenoh-users", metavar="FILE", type=Path,
                            help="require zenoh user/password authentication; FILE: one user:password per line")
        parser.add_argument("--zenoh-viewer", action="append", default=[], metavar="NAME",
                            help="a user of --zenoh-users who may watch but not command; repeatable")
        parser.add_argument("--zenoh-insecure", action="store_true",
                            help="allow listening beyond loopback without authentication")
    else:
        parser.add_argument("--zenoh-user", metavar="NAME", help="user name for the engine's authentication")
        parser.add_argument("--zenoh-password-file", metavar="FILE", type=Path,
                            help=f"file holding the password (default: the {PASSWORD_VARIABLE} environment variable)")
    parser.add_argument("--zenoh-config", metavar="FILE", type=Path,
                        help="zenoh JSON5 configuration to start from (TLS certificates, ...)")


def security_from_args(args: argparse.Namespace) -> ZenohSecurity:
    """The :class:`ZenohSecurity` of parsed :func:`add_security_args` options."""
    if hasattr(args, "zenoh_users"):
        return ZenohSecurity(users_file=args.zenoh_users, viewers=tuple(args.zenoh_viewer),
                             config_file=args.zenoh_config)
    password = None
    if args.zenoh_user is not None:
        password = (args.zenoh_password_file.read_text(encoding="utf-8").strip() if args.zenoh_password_file
                    else os.environ.get(PASSWORD_VARIABLE, ""))
    return ZenohSecurity(user=args.zenoh_user, password=password, config_file=args.zenoh_config)


def check_exposure(listen: Sequence[str], security: ZenohSecurity, insecure: bool) -> None:
    """Refuse (ValueError) to listen beyond loopback without user/password authentication."""
    exposed = [e for e in listen if not is_loopback(e)]
    if exposed and security.users_file is None and not insecure:
        raise ValueError(f"refusing to listen on {', '.join(exposed)} without authentication: give --zenoh-users FILE "
                         "(user:password lines; add a tls/ endpoint and --zenoh-config for encryption), or "
                         "--zenoh-insecure on a network you trust")


def add_zenoh_args(parser: argparse.ArgumentParser, *, client: bool) -> None:
    """``--session``, ``--listen``, ``--connect`` (clients: ``--connect`` names the engine)."""
    parser.add_argument("--session", default="default", help="session name in the key expressions (default: default)")
    add_security_args(parser, engine=not client)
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
