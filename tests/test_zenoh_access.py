"""zenoh authentication and access control of a real engine process, on loopback: user/password,
a watch-only user, wrong or missing credentials, TLS with a certificate made here by openssl, and
the refusal to listen beyond loopback without authentication."""

from __future__ import annotations

import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import pytest
from live_helpers import Process, free_port, new_session, start_engine, write_demo_skill

from wbosc.behaviors.live.zenoh_session import ZenohSecurity
from wbosc.gui.engine_link import EngineLink, wait_for


@pytest.fixture(scope="module")
def users(tmp_path_factory):
    folder = tmp_path_factory.mktemp("zenoh-users")
    path = folder / "users.txt"
    path.write_text("alice:open-sesame\nbob:watch-only\n", encoding="utf-8")
    path.chmod(0o600)
    return folder, path


def attach(port: int, session: str, security: ZenohSecurity | None, scheme: str = "tcp", host: str = "127.0.0.1"):
    events: list[dict] = []
    telemetry: list[dict] = []
    link = EngineLink([], [f"{scheme}/{host}:{port}"], session, on_event=events.append,
                      on_telemetry=telemetry.append, security=security)
    return link, events, telemetry


@pytest.fixture(scope="module")
def engine(users):
    folder, path = users
    port, session = free_port(), new_session()
    process = start_engine(write_demo_skill(folder), port, session, "--zenoh-users", str(path), "--zenoh-viewer", "bob")
    yield process, port, session
    process.stop()


def test_an_operator_commands_and_a_viewer_only_watches(engine):
    _, port, session = engine
    alice, alice_events, alice_telemetry = attach(port, session, ZenohSecurity(user="alice", password="open-sesame"))
    bob, bob_events, bob_telemetry = attach(port, session, ZenohSecurity(user="bob", password="watch-only"))
    try:
        assert alice.wait_engine(20.0) and bob.wait_engine(20.0)
        assert wait_for(lambda: alice_telemetry and bob_telemetry, 20.0)  # both see the robot
        pause = bob.send_command("pause")  # denied by zenoh's access control: never reaches the engine
        ping = alice.send_command("ping")
        assert wait_for(lambda: any(e.get("id") == ping for e in alice_events), 10.0)
        assert not wait_for(lambda: any(e.get("id") == pause for e in alice_events + bob_events), 2.0)
        assert not alice_telemetry[-1]["paused"] and bob.skill_info()["name"] == "gui_demo"
    finally:
        alice.close()
        bob.close()


@pytest.mark.parametrize("security", [None, ZenohSecurity(user="alice", password="wrong"),
                                      ZenohSecurity(user="mallory", password="open-sesame")])
def test_no_or_wrong_credentials_get_no_session(engine, security):
    _, port, session = engine
    intruder, events, telemetry = attach(port, session, security)
    try:
        assert not intruder.wait_engine(3.0)
        intruder.send_raw("cmd", b'{"v":1,"id":"x","op":"pause"}')
        assert not wait_for(lambda: events or telemetry, 2.0)
    finally:
        intruder.close()


def test_listening_beyond_loopback_requires_authentication(tmp_path):
    result = subprocess.run([sys.executable, "-m", "wbosc.gui.cli", "run", str(write_demo_skill(tmp_path)), "--no-gui",
                             "--listen", f"tcp/0.0.0.0:{free_port()}"], capture_output=True, text=True, timeout=120)
    assert result.returncode == 1 and "without authentication" in result.stderr, result.stderr


def _openssl(*args: str, cwd) -> None:
    subprocess.run(["openssl", *args], cwd=cwd, check=True, capture_output=True)


def test_tls_with_user_password_on_loopback(users):
    assert shutil.which("openssl"), "openssl is needed to make the test certificate (Debian: apt-get install openssl)"
    folder, path = users
    _openssl("req", "-x509", "-newkey", "rsa:2048", "-nodes", "-keyout", "ca.key", "-out", "ca.pem", "-days", "1",
             "-subj", "/CN=wbosc test CA", cwd=folder)
    _openssl("req", "-newkey", "rsa:2048", "-nodes", "-keyout", "engine.key", "-out", "engine.csr",
             "-subj", "/CN=localhost", cwd=folder)
    (folder / "san.cnf").write_text("subjectAltName=DNS:localhost,IP:127.0.0.1\n")
    _openssl("x509", "-req", "-in", "engine.csr", "-CA", "ca.pem", "-CAkey", "ca.key", "-CAcreateserial",
             "-out", "engine.pem", "-days", "1", "-extfile", "san.cnf", cwd=folder)
    (folder / "engine.json5").write_text(
        f'{{transport: {{link: {{tls: {{listen_certificate: "{folder / "engine.pem"}", '
        f'listen_private_key: "{folder / "engine.key"}"}}}}}}}}')
    (folder / "client.json5").write_text(
        f'{{transport: {{link: {{tls: {{root_ca_certificate: "{folder / "ca.pem"}"}}}}}}}}')
    port, session = free_port(), new_session()
    engine = Process([sys.executable, "-m", "wbosc.gui.cli", "run", str(write_demo_skill(folder)), "--no-gui",
                      "--listen", f"tls/localhost:{port}", "--session", session, "--zenoh-users", str(path),
                      "--zenoh-config", str(folder / "engine.json5")])
    try:
        engine.wait_line("engine:", 60.0)
        trusted, events, telemetry = attach(port, session, ZenohSecurity(
            user="alice", password="open-sesame", config_file=folder / "client.json5"), "tls", "localhost")
        untrusted, _, untrusted_telemetry = attach(port, session, ZenohSecurity(user="alice", password="open-sesame"),
                                                   "tls", "localhost")  # no CA: the certificate is not trusted
        try:
            assert trusted.wait_engine(20.0) and wait_for(lambda: telemetry, 20.0)
            ping = trusted.send_command("ping")
            assert wait_for(lambda: any(e.get("id") == ping for e in events), 10.0)
            assert not untrusted.wait_engine(2.0) and not untrusted_telemetry
        finally:
            trusted.close()
            untrusted.close()
    finally:
        engine.stop()


def test_the_gui_child_of_an_authenticated_engine_authenticates_too(users):
    folder, path = users
    port, session = free_port(), new_session()
    copies = set(Path(tempfile.gettempdir()).glob("wbosc-zenoh-users-*"))
    run = Process([sys.executable, "-m", "wbosc.gui.cli", "run", str(write_demo_skill(folder)),
                   "--port", str(free_port()),
                   "--listen", f"tcp/127.0.0.1:{port}", "--session", session, "--zenoh-users", str(path)])
    probe, _, telemetry = attach(port, session, ZenohSecurity(user="alice", password="open-sesame"))
    try:
        run.wait_line("GUI: http://127.0.0.1:", 60.0)
        assert wait_for(lambda: telemetry and telemetry[-1]["clients"] >= 2, 30.0), telemetry[-1:] or run.output()
    finally:
        probe.close()
        run.stop()
    assert set(Path(tempfile.gettempdir()).glob("wbosc-zenoh-users-*")) == copies  # its private copy is gone
