"""GUI panels: state machine, task gains (the ones each task has, generated from the active
primitive), plots, teleop.

Every panel sends through ``send(op, **fields)`` (a COMMAND) or ``send_teleop(key)``; nothing is
applied locally: the engine validates, applies and answers, and the next telemetry shows the
result. Values streamed back never echo: viser calls ``on_update`` with ``client=None`` for
server-side assignments, and those are ignored; a widget the user touched in the last
:data:`USER_HOLD` seconds is not overwritten.
"""

from __future__ import annotations

import html
import time
from collections import deque
from collections.abc import Callable
from typing import Any

import numpy as np
import viser
import viser.uplot as uplot

from wbosc.behaviors.live.protocol import (
    DEFAULT_TELEOP_STEP, DEFAULT_TELEOP_YAW_STEP, MAX_TELEOP_STEP, MAX_TELEOP_YAW, TELEOP_KEY_HELP, TELEOP_KEYS,
)
from wbosc.gui.state_graph import StateGraph

Send = Callable[..., None]
USER_HOLD = 1.0  # s
PLOT_SECONDS = 10.0
PLOT_PERIOD = 0.1  # s between plot refreshes
COLORS = ("#1f77b4", "#d62728", "#2ca02c", "#ff7f0e", "#9467bd", "#8c564b", "#e377c2", "#17becf")
TELEOP_BUTTONS = {"+x": "I", "-x": "K", "+y": "J", "-y": "L", "+z": "U", "-z": "O", "+yaw": "N", "-yaw": "M"}


def _first(value: Any) -> float:
    return float(value[0]) if isinstance(value, list) else float(value)


def _set(handle: viser.GuiMarkdownHandle | viser.GuiHtmlHandle, content: str) -> None:
    """Assign ``content`` only when it changed (every assignment is a message to each browser)."""
    if handle.content != content:
        handle.content = content


def _slider_max(value: float, floor: float) -> float:
    """A round slider maximum comfortably above ``value``."""
    top = max(floor, 4.0 * value)
    magnitude = 10.0 ** np.floor(np.log10(top))
    return float(np.ceil(top / magnitude) * magnitude)


class StatePanel:
    """Current state, the state machine as a graph (active state highlighted) and as a list of
    transitions, transition and run controls."""

    def __init__(self, server: viser.ViserServer, send: Send, info: dict[str, Any]) -> None:
        gui = server.gui
        self.info = info
        self.state_graph = StateGraph(info)
        self.folder = gui.add_folder("State machine", order=1)
        with self.folder:
            self.current = gui.add_markdown("State: ?")
            self.graph = gui.add_html(self.state_graph.svg())
            self.diagram = gui.add_markdown(self._diagram(None))
            self.target = gui.add_dropdown("Target state", tuple(info["states"]), initial_value=info["states"][0])
            force = gui.add_button("Force transition")
            self.confirm = gui.add_button("Confirm pending", disabled=True, color="yellow")
            self.step = gui.add_checkbox("Step-by-step", False)
            controls = gui.add_button_group("Run", ("Pause", "Resume", "Reset"))
            save = gui.add_button("Save gains", hint="write the tuned gains into the skill file")
            self.counters = gui.add_markdown("")
        self._step_touched = -1e9
        force.on_click(lambda event: send("force_transition", to=self.target.value))
        self.confirm.on_click(lambda event: send("confirm"))
        controls.on_click(lambda event: send(event.target.value.lower()))
        save.on_click(lambda event: send("save_gains"))

        @self.step.on_update
        def _(event: viser.GuiEvent) -> None:
            if event.client is not None:
                self._step_touched = time.monotonic()
                send("step_by_step", on=bool(self.step.value))

    def _diagram(self, current: str | None) -> str:
        lines = []
        for state in self.info["states"]:
            mark = "▶ **" + state + "**" if state == current else state
            terminal = " (terminal)" if state in self.info["terminal"] else ""
            lines.append(f"- {mark}{terminal}")
            for source, target, condition, confirm in self.info["transitions"]:
                if source == state:
                    lines.append(f"    - → {target} when {condition}{' · confirm' if confirm else ''}")
        return "\n".join(lines)

    def update(self, telemetry: dict[str, Any]) -> None:
        state = telemetry["state"]
        text = f"State: **{state}** for {telemetry.get('time_in_state', 0.0):.1f} s · t = {telemetry['time']:.1f} s"
        if telemetry.get("paused"):
            text += " · ⏸ paused"
        if telemetry.get("pending"):
            text += f"\n\n⏳ waiting for confirmation → **{telemetry['pending']}**"
        if telemetry.get("completed"):
            text += " · ✅ completed"
        if telemetry.get("failed"):
            text += f"\n\n❌ {telemetry['failed']}"
        safety = telemetry.get("safety")
        if safety:
            text += (f"\n\n🛑 **SAFE MODE ({safety['mode']})** since t = {safety['time']:.2f} s: {safety['reason']} "
                     f"({safety['detail']}) · press **Reset** to start again")
        _set(self.current, text)
        _set(self.diagram, self._diagram(state))
        _set(self.graph, self.state_graph.svg(state, telemetry.get("pending")))
        if self.confirm.disabled != (not telemetry.get("pending")):
            self.confirm.disabled = not telemetry.get("pending")
        if time.monotonic() - self._step_touched > USER_HOLD:
            self.step.value = bool(telemetry.get("step_by_step"))
        fault = telemetry.get("fault") or "none"
        _set(self.counters, f"rtf {telemetry['rtf']:.2f} · clients {telemetry.get('clients', 0)} · "
                            f"rejected inputs {telemetry['rejected']} · fault {fault}")

    def remove(self) -> None:
        self.folder.remove()


#: Per gain name: slider floor for its maximum and slider step (kp 1/s², kd 1/s, ki 1/s, kv s).
GAIN_SLIDERS = {"kp": (1000.0, 1.0), "kd": (100.0, 0.1), "ki": (100.0, 0.5), "kv": (1.0, 0.01)}


class _TaskRow:
    """Widgets of one task: status line, one slider (with number box) per gain the task really has
    (``kp``/``kd`` for motion tasks, ``ki``/``kp``/``kv`` for a force task), plot toggle."""

    def __init__(self, gui: viser.GuiApi, send: Send, task: dict[str, Any], plot: bool) -> None:
        self.name = task["name"]
        self.folder = gui.add_folder(f"{task['priority']}. {task['name']} ({task['type']})")
        self.sliders: dict[str, viser.GuiSliderHandle] = {}
        with self.folder:
            self.status = gui.add_html("")
            for key, values in task["gains"].items():
                value = _first(values)
                floor, step = GAIN_SLIDERS.get(key, (100.0, 0.1))
                self.sliders[key] = gui.add_slider(key, 0.0, _slider_max(value, floor), step, value)
            self.plot = gui.add_checkbox("plot error", plot)
        self.touched = -1e9
        for key, slider in self.sliders.items():
            slider.on_update(self._gain_callback(send, key, slider))

    def _gain_callback(self, send: Send, key: str, slider: viser.GuiSliderHandle) -> Callable[[viser.GuiEvent], None]:
        def changed(event: viser.GuiEvent) -> None:
            if event.client is not None:
                self.touched = time.monotonic()
                send("set_gains", task=self.name, **{key: float(slider.value)})
        return changed

    def update(self, task: dict[str, Any]) -> None:
        kappa = task.get("condition_number")
        kappa_text = "∞" if kappa is None else f"{kappa:.3g}"
        text = f"error {task['error_norm']:.3e} · κ {kappa_text}"
        if task.get("infeasible"):
            _set(self.status, f'<div style="background:#ffd6d6;color:#a00000;padding:2px 6px;border-radius:4px">'
                              f"⚠ INFEASIBLE · {html.escape(text)}</div>")
        else:
            _set(self.status, f'<div style="padding:2px 6px">{html.escape(text)}</div>')
        if time.monotonic() - self.touched > USER_HOLD:
            for key, slider in self.sliders.items():
                value = _first(task["gains"][key])
                if value > slider.max:
                    slider.max = _slider_max(value, slider.max)
                slider.value = value


class TaskPanels:
    """One folder per task of the active primitive, in priority order; rebuilt on a new primitive."""

    def __init__(self, server: viser.ViserServer, send: Send) -> None:
        self.server, self.send = server, send
        self.folder = server.gui.add_folder("Tasks", order=2)
        self.rows: list[_TaskRow] = []
        self._signature: tuple = ()

    def update(self, telemetry: dict[str, Any]) -> None:
        tasks = sorted(telemetry["tasks"], key=lambda t: t["priority"])
        signature = (telemetry["state"], tuple((t["name"], t["type"], t["priority"]) for t in tasks))
        if signature != self._signature:
            plotted = {row.name: row.plot.value for row in self.rows}
            for row in self.rows:
                row.folder.remove()
            with self.folder:
                self.rows = [_TaskRow(self.server.gui, self.send, task, plotted.get(task["name"], task["type"] != "posture"))
                             for task in tasks]
            self._signature = signature
        for row, task in zip(self.rows, tasks):
            row.update(task)

    def plotted(self) -> list[str]:
        return [row.name for row in self.rows if row.plot.value]

    def remove(self) -> None:
        self.folder.remove()


class PlotPanel:
    """Rolling uPlot charts of the chosen task errors and of the contact normal forces."""

    def __init__(self, server: viser.ViserServer) -> None:
        self.gui = server.gui
        self.folder = self.gui.add_folder("Plots", order=3)
        self._history: deque[dict[str, Any]] = deque()
        self._plots: dict[str, tuple[tuple[str, ...], viser.GuiUplotHandle]] = {}
        self._next = 0.0

    def push(self, telemetry: dict[str, Any], tasks: list[str]) -> None:
        sample = {"t": telemetry["time"],
                  "errors": {t["name"]: t["error_norm"] for t in telemetry["tasks"]},
                  "forces": {c["name"]: c["normal_force"] for c in telemetry["contacts"]}}
        self._history.append(sample)
        while self._history and sample["t"] - self._history[0]["t"] > PLOT_SECONDS:
            self._history.popleft()
        if self._history[0]["t"] > sample["t"]:  # the engine was reset: time went back
            self._history = deque([sample])
        now = time.monotonic()
        if now >= self._next:
            self._next = now + PLOT_PERIOD
            self._draw("errors", "task error norm", tuple(tasks))
            self._draw("forces", "contact normal force (N)", tuple(sample["forces"]))

    def _draw(self, field: str, title: str, names: tuple[str, ...]) -> None:
        times = np.array([s["t"] for s in self._history])
        columns = [np.array([s[field].get(n, np.nan) for s in self._history]) for n in names]
        data = (times, *columns)
        existing = self._plots.get(field)
        if not names:  # nothing chosen: no chart
            if existing is not None:
                existing[1].remove()
                del self._plots[field]
            return
        if existing is not None and existing[0] == names:
            existing[1].data = data
            return
        if existing is not None:
            existing[1].remove()
        series = (uplot.Series(label="t (s)"),
                  *(uplot.Series(label=n, stroke=COLORS[i % len(COLORS)], width=2) for i, n in enumerate(names)))
        with self.folder:
            handle = self.gui.add_uplot(data, series, title=title, aspect=1.6,
                                        scales={"x": uplot.Scale(time=False, auto=True)},
                                        order=0 if field == "errors" else 1)
        self._plots[field] = (names, handle)

    def remove(self) -> None:
        self.folder.remove()
        self._plots = {}
        self._history.clear()


class TeleopPanel:
    """Target choice, step sizes, buttons; the hotkeys themselves are registered by the app."""

    def __init__(self, server: viser.ViserServer, send_key: Callable[[str], None], targets: list[str]) -> None:
        gui = server.gui
        self.folder = gui.add_folder("Teleoperation", order=0)
        with self.folder:
            options = tuple(targets) or ("(none)",)
            self.target = gui.add_dropdown("Target", options, initial_value=options[0], disabled=not targets)
            self.step = gui.add_number("Step (m)", DEFAULT_TELEOP_STEP, min=0.001, max=MAX_TELEOP_STEP, step=0.001)
            self.yaw_step = gui.add_number("Yaw step (rad)", DEFAULT_TELEOP_YAW_STEP, min=0.005, max=MAX_TELEOP_YAW,
                                           step=0.005)
            moves = gui.add_button_group("Move", tuple(TELEOP_BUTTONS), disabled=not targets)
            gui.add_markdown(f"Hotkeys: {TELEOP_KEY_HELP}")
        moves.on_click(lambda event: send_key(TELEOP_BUTTONS[event.target.value]))
        self.targets = targets

    def selected(self) -> str | None:
        return self.target.value if self.targets else None

    def remove(self) -> None:
        self.folder.remove()


assert set(TELEOP_BUTTONS.values()) == set(TELEOP_KEYS), "teleop buttons out of date with the protocol keys"
