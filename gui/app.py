"""The browser GUI: a viser server attached to an engine over zenoh (no shared memory, no files).

Lifecycle: the engine's liveliness token decides everything. When it appears the app queries
the skill description and the scene geometry and builds the scene and the panels; telemetry then
drives them (render loop, at the telemetry rate, ~50 Hz). When the token disappears the status
line says **disconnected** and every client gets a notification; the panels are rebuilt when an
engine comes back. Engine events (acks are silent; rejections, save and hot-reload results) become
notifications.

Teleop hotkeys (:data:`wbosc.behaviors.live.protocol.TELEOP_KEYS`) are registered once as viser commands; they and
the teleop buttons publish the same TELEOP messages as ``wbosc teleop``.
"""

from __future__ import annotations

import threading
import time
import traceback
from collections.abc import Sequence
from typing import Any

from wbosc.behaviors.live import protocol
from wbosc.behaviors.live.geometry import decode as decode_geometry
from wbosc.behaviors.live.zenoh_session import ZenohSecurity
from wbosc.behaviors.recording.reader import Recording
from wbosc.behaviors.runtime.commands import COMMANDS
from wbosc.gui.engine_link import EngineLink
from wbosc.gui.panels import InternalForcePanel, PlotPanel, StatePanel, TaskPanels, TeleopPanel
from wbosc.gui.recorded_overlay import GhostView, recorded_curves, recorded_frame
from wbosc.gui.scene_view import SceneView
from wbosc.gui.web_access import guarded_viser_server

RENDER_PERIOD = 0.02  # s: at most 50 Hz of scene updates (poses, contacts, goals)
PANEL_PERIOD = 0.1  # s: text and widgets at 10 Hz (readable, and light on the browser)
NOTIFY_SECONDS = 6.0
INITIAL_CAMERA = (1.0, -2.4, 1.5)  # m: a three-quarter view from the robot's right, the workspace in front visible
CAMERA_TARGET = (0.25, 0.0, 0.75)
EVENT_COLORS = {"rejected": "red", "error": "red", "info": "blue"}
#: Commands whose success is worth a notification (others show in the panels): the command table's.
ANNOUNCED_OPS = tuple(name for name, command in COMMANDS.items() if command.announce)


def gui_server(host: str, port: int, allow_hosts: Sequence[str] = ()) -> tuple[Any, Any]:
    """The viser server of a wbosc GUI (live or replay): Host / Origin checks, theme, lights, camera."""
    server, access = guarded_viser_server(host, port, allow_hosts)
    server.gui.configure_theme(control_width="large")
    server.scene.configure_default_lights(cast_shadow=False)
    server.initial_camera.position = INITIAL_CAMERA
    server.initial_camera.look_at = CAMERA_TARGET
    return server, access


class GuiApp:
    """One viser server showing one engine session."""

    def __init__(self, host: str, port: int, listen: Sequence[str], connect: Sequence[str],
                 session: str = protocol.DEFAULT_SESSION, allow_hosts: Sequence[str] = (),
                 security: ZenohSecurity | None = None, recorded: Recording | None = None) -> None:
        self.server, self.access = gui_server(host, port, allow_hosts)
        self.recorded = recorded  # a live fork's recording, drawn over the engine at its time
        self.ghost: GhostView | None = None
        self.status = self.server.gui.add_markdown("Engine: connecting…", order=-1)
        self._latest: dict[str, Any] | None = None
        self._fresh = threading.Event()
        self._alive_changed = threading.Event()
        self._alive = False
        self._stop = threading.Event()
        self._next_panels = 0.0
        self._announced: dict[str, str] = {}
        self._panel_state = ""
        self.scene = SceneView(self.server, lambda task, value: self.send("set_goal", task=task, value=value))
        self.state_panel: StatePanel | None = None
        self.task_panels: TaskPanels | None = None
        self.plots: PlotPanel | None = None
        self.internal: InternalForcePanel | None = None
        self.teleop: TeleopPanel | None = None
        for key in protocol.TELEOP_KEYS:
            command = self.server.gui.add_command(f"Teleop {key}", hotkey=key,
                                                  description="move the selected teleop target")
            command.on_trigger(lambda event, key=key: self.send_key(key))
        self.link = EngineLink(listen, connect, session, on_telemetry=self._on_telemetry,
                               on_event=self._on_event, on_engine=self._on_engine, security=security)

    @property
    def port(self) -> int:
        return int(self.server.get_port())

    # -- zenoh callbacks (short) ----------------------------------------------------------------
    def _on_telemetry(self, message: dict[str, Any]) -> None:
        self._latest = message
        self._fresh.set()

    def _on_event(self, message: dict[str, Any]) -> None:
        announced = self._announced.pop(message.get("id"), None)  # type: ignore[arg-type]  # no id: nothing announced
        if message["kind"] != "ack" or announced is not None:
            self.notify(message["kind"].capitalize(), message["message"], EVENT_COLORS.get(message["kind"], "green"))

    def _on_engine(self, alive: bool) -> None:
        self._alive = alive
        self._alive_changed.set()
        self._fresh.set()

    # -- outgoing -------------------------------------------------------------------------------
    def notify(self, title: str, body: str, color: str | None = None) -> None:
        for client in self.server.get_clients().values():
            client.add_notification(title, body, auto_close_seconds=NOTIFY_SECONDS, color=color)

    def send(self, op: str, **fields: Any) -> None:
        """Publish a command; inputs the protocol refuses are shown, not sent."""
        if not self._alive:
            self.notify("Not sent", f"{op}: the engine is disconnected", "red")
            return
        try:
            message_id = self.link.send_command(op, **fields)
        except protocol.ProtocolError as exc:
            self.notify("Rejected input", f"{op}: {exc}", "red")
            return
        if op in ANNOUNCED_OPS:
            self._announced[message_id] = op

    def send_key(self, key: str) -> None:
        target = self.teleop.selected() if self.teleop is not None else None
        if target is None:
            self.notify("Teleop", "this skill declares no teleoperable target", "yellow")
            return
        try:
            message = protocol.teleop_for_key(target, key, float(self.teleop.step.value),  # type: ignore[union-attr]  # a target was selected: the panel exists
                                              float(self.teleop.yaw_step.value))  # type: ignore[union-attr]  # a target was selected: the panel exists
        except protocol.ProtocolError as exc:
            self.notify("Rejected input", str(exc), "red")
            return
        self.link.send_teleop(message)

    # -- render loop ----------------------------------------------------------------------------
    def _connect(self) -> None:
        """Build scene and panels for the engine that just appeared."""
        info = self.link.skill_info(10.0, self._stop)
        meshes = decode_geometry(self.link.query(self.link.keys.scene, 30.0, self._stop))
        self._teardown()
        self.scene.build(meshes)
        self.teleop = TeleopPanel(self.server, self.send_key, info["teleop_targets"])
        self.state_panel = StatePanel(self.server, self.send, info)
        self.task_panels = TaskPanels(self.server, self.send)
        self.plots = PlotPanel(self.server)
        self.internal = InternalForcePanel(self.server, self.send)
        if self.recorded is not None:
            self.ghost = GhostView(self.server, self.recorded)
        against = (f" · drawn against the recording `{self.recorded.path}` (blue ghost, dashed curves)"
                   if self.recorded is not None else "")
        self.status.content = (f"Engine: **connected** · skill `{info['name']}` · session `{self.link.keys.session}`"
                               + against)

    def _teardown(self) -> None:
        for panel in (self.teleop, self.state_panel, self.task_panels, self.plots, self.internal):
            if panel is not None:
                panel.remove()
        self.teleop = self.state_panel = self.task_panels = self.plots = self.internal = None
        if self.ghost is not None:
            self.ghost.remove()
            self.ghost = None
        self.scene.clear()

    def _render(self, telemetry: dict[str, Any]) -> None:
        if self.state_panel is None or self.task_panels is None or self.plots is None or self.internal is None:
            return
        self.scene.update(telemetry)
        recorded = None
        if self.ghost is not None:  # a live fork: the recording at the engine's time, decoded once
            frame = recorded_frame(self.ghost.recording, telemetry["time"])
            self.ghost.show_frame(frame)
            recorded = recorded_curves(frame)
        self.plots.push(telemetry, self.task_panels.plotted(), recorded)
        self.internal.push(telemetry)
        now = time.monotonic()
        if now >= self._next_panels or telemetry["state"] != self._panel_state:
            self._next_panels = now + PANEL_PERIOD
            self._panel_state = telemetry["state"]
            self.state_panel.update(telemetry)
            self.task_panels.update(telemetry)
            self.internal.update(telemetry)

    def run(self) -> None:
        """Serve until :meth:`stop`."""
        built = False
        while not self._stop.is_set():
            self._fresh.wait(0.5)
            self._fresh.clear()
            if self._alive_changed.is_set():
                self._alive_changed.clear()
                if self._alive:
                    try:
                        self._connect()
                        built = True
                    except (TimeoutError, ValueError, KeyError) as exc:  # ProtocolError, bad geometry
                        self.status.content = f"Engine: found but not answering ({exc}); retrying"
                        self._alive_changed.set()
                        time.sleep(0.5)
                else:
                    built = False
                    self._latest = None
                    self.status.content = "Engine: **disconnected** — waiting for it to come back"
                    self.notify("Engine disconnected", "the engine's liveliness token is gone", "red")
            telemetry, self._latest = self._latest, None
            if built and telemetry is not None:
                try:
                    self._render(telemetry)
                except Exception:  # a display bug must not take the GUI down: report, keep serving
                    traceback.print_exc()
            time.sleep(RENDER_PERIOD)

    def stop(self) -> None:
        self._stop.set()
        self._fresh.set()

    def close(self) -> None:
        """Stop serving first, then leave zenoh: closing a session whose engine just died can take
        a while, and the page must not stay up over it (a SIGKILLed engine's GUI child)."""
        self.server.stop()
        self.link.close()
        if self.recorded is not None:
            self.recorded.close()
