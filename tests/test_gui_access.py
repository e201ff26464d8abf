"""The GUI's web server answers only its own pages on an allowed host name: a real viser server,
real websocket handshakes, and a real Chromium page from another origin trying to open the socket."""

from __future__ import annotations

import http.client
import http.server
import threading

import pytest
import viser
import websockets.exceptions
import websockets.sync.client
from live_helpers import free_port
from test_gui_browser import browser_page, require_chromium

from wbosc.gui.web_access import guarded_viser_server

SUBPROTOCOL = f"viser-v{viser.__version__}"


@pytest.fixture(scope="module")
def server():
    viser_server, policy = guarded_viser_server("127.0.0.1", free_port(), allow_hosts=["robot.lab"])
    yield viser_server.get_port(), policy
    viser_server.stop()


def handshake(port: int, **headers: str) -> int:
    """HTTP status of a websocket opening handshake with these headers (101: accepted)."""
    try:
        with websockets.sync.client.connect(f"ws://127.0.0.1:{port}", subprotocols=[SUBPROTOCOL],
                                            additional_headers=headers, open_timeout=10):
            return 101
    except websockets.exceptions.InvalidStatus as refused:
        return refused.response.status_code


def test_the_servers_own_origin_is_accepted(server):
    port, _ = server
    assert handshake(port, Origin=f"http://127.0.0.1:{port}") == 101
    assert handshake(port) == 101  # no Origin: not a browser page


def test_another_origin_is_refused(server):
    port, policy = server
    refused = policy.refused
    for origin in ("http://evil.example", f"http://localhost:{port + 1}", "null", f"file://127.0.0.1:{port}"):
        assert handshake(port, Origin=origin) == 403, origin
    assert policy.refused == refused + 4


def test_a_foreign_host_name_is_refused_even_for_the_page(server):
    port, _ = server
    connection = http.client.HTTPConnection("127.0.0.1", port, timeout=10)
    connection.request("GET", "/", headers={"Host": f"evil.example:{port}"})  # DNS rebinding
    response = connection.getresponse()
    assert response.status == 403 and b"not allowed" in response.read()
    connection.request("GET", "/", headers={"Host": f"robot.lab:{port}"})  # --allow-host
    assert connection.getresponse().status == 200
    connection.close()


HOSTILE_PAGE = """<!doctype html><script>
const ws = new WebSocket("ws://127.0.0.1:{port}", ["{subprotocol}"]);
window.result = "pending";
ws.onopen = () => {{ window.result = "open"; }};
ws.onclose = () => {{ if (window.result === "pending") window.result = "refused"; }};
</script>"""


def test_a_page_of_another_origin_cannot_open_the_socket_in_chromium(server):
    require_chromium()
    port, _ = server
    page_html = HOSTILE_PAGE.format(port=port, subprotocol=SUBPROTOCOL).encode()

    class Hostile(http.server.BaseHTTPRequestHandler):
        def do_GET(self) -> None:  # http.server's name
            self.send_response(200)
            self.send_header("Content-Type", "text/html")
            self.end_headers()
            self.wfile.write(page_html)

        def log_message(self, *args: object) -> None:
            pass

    hostile = http.server.HTTPServer(("127.0.0.1", 0), Hostile)
    threading.Thread(target=hostile.serve_forever, daemon=True).start()
    try:
        with browser_page(f"http://127.0.0.1:{hostile.server_address[1]}/", robot=False) as page:
            page.wait_for_function("window.result !== 'pending'", timeout=20000)
            result = page.evaluate("window.result")
            page.goto(f"http://127.0.0.1:{port}/")  # the GUI's own page still loads
            own = page.evaluate("document.title")
    finally:
        hostile.shutdown()
    assert result == "refused"
    assert own is not None
