"""GUI panels: state machine, task gains (the ones each task has, generated from the active
primitive), internal forces, plots, teleop.

Every panel sends through ``send(op, **fields)`` (a COMMAND) or ``send_teleop(key)``; nothing is
applied locally: the engine validates, applies and answers, and the next telemetry shows the
result. Values streamed back never echo: viser calls ``on_update`` with ``client=None`` for
server-side assignments, and those are ignored; telemetry does not overwrite a widget whose edit
is still on its way (:mod:`wbosc.gui.edit_guard`).
"""

from __future__ import annotations

import html
import time
from collections import deque
from collections.abc import Callable
from typing import Any, cast

import numpy as np
import viser
import viser.uplot as uplot

from wbosc.behaviors.live.protocol import DEFAULT_TELEOP_STEP, DEFAULT_TELEOP_YAW_STEP, TELEOP_KEY_HELP, TELEOP_KEYS
from wbosc.behaviors.runtime.commands import COMMANDS, MAX_INTERNAL_FORCE_GAINS, MAX_TELEOP_STEP, MAX_TELEOP_YAW
from wbosc.gui.edit_guard import EditGuard
from wbosc.gui.recorded_overlay import RECORDED_SUFFIX
from wbosc.gui.state_graph import StateGraph

Send = Callable[..., None]
PLOT_SECONDS = 10.0
PLOT_PERIOD = 0.1  # s between plot refreshes
TENSION_SLIDER_FLOOR = 50.0  # N: the tension sliders span at least ±50 N
COLORS = ("#1f77b4", "#d62728", "#2ca02c", "#ff7f0e", "#9467bd", "#8c564b", "#e377c2", "#17becf")
TELEOP_BUTTONS = {"+x": "I", "-x": "K", "+y": "J", "-y": "L", "+z": "U", "-z": "O", "+yaw": "N", "-yaw": "M"}
#: The run controls' button group: op by the label the command table gives it.
#: (the GUI's commands all have a label)
RUN_CONTROLS = {cast(str, COMMANDS[op].label): op for op in ("pause", "step", "resume", "reset")}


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
            force = gui.add_button(cast(str, COMMANDS["force_transition"].label))
            self.confirm = gui.add_button(cast(str, COMMANDS["confirm"].label), disabled=True, color="yellow")
            self.step = gui.add_checkbox("Step-by-step", False)
            controls = gui.add_button_group("Run", tuple(RUN_CONTROLS))
            save = gui.add_button(cast(str, COMMANDS["save_gains"].label), hint=COMMANDS["save_gains"].summary)
            self.record = gui.add_checkbox("Record", False, hint="record the run into recording.mcap (wbosc replay)")
            self.counters = gui.add_markdown("")
        self._edits = EditGuard()
        force.on_click(lambda event: send("force_transition", to=self.target.value))
        self.confirm.on_click(lambda event: send("confirm"))
        controls.on_click(lambda event: send(RUN_CONTROLS[event.target.value]))
        save.on_click(lambda event: send("save_gains"))

        @self.step.on_update
        def _(event: viser.GuiEvent) -> None:
            if event.client is not None:
                on = bool(self.step.value)
                self._edits.edited("step", on)
                send("step_by_step", on=on)

        @self.record.on_update
        def _(event: viser.GuiEvent) -> None:
            if event.client is not None:
                on = bool(self.record.value)
                self._edits.edited("record", on)
                send("record", on=on)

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
            hit = telemetry.get("breakpoint")
            if hit and hit["state"] == state:
                text += (f"\n\n🔴 **breakpoint** at t = {hit['time']:.3f} s: `{hit['condition']}` · step by step: "
                         "**Step** runs one tick, **Resume** goes on")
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
        self._edits.assign("step", self.step, bool(telemetry.get("step_by_step")))
        recording = telemetry.get("recording")
        self._edits.assign("record", self.record, recording is not None)
        fault = telemetry.get("fault") or "none"
        _set(self.counters, f"rtf {telemetry['rtf']:.2f} · clients {telemetry.get('clients', 0)} · "
                            f"rejected inputs {telemetry['rejected']} · fault {fault}"
                            + governor_text(telemetry.get("support_scale_min", 1.0))
                            + (f"\n\n⏺ recording into `{recording}`" if recording else ""))

    def remove(self) -> None:
        self.folder.remove()


def governor_text(scale: float) -> str:
    """A line for the support governor when it slowed the motion in the last second (a ``guard:
    true`` skill whose sole would have tipped, :mod:`wbosc.controller.support_governor`), else nothing."""
    if scale >= 1.0:
        return ""
    slowed = "held still" if scale < 0.005 else f"slowed to {100.0 * scale:.0f} %"
    return f"\n\n⚖️ **support governor**: motion {slowed} in the last second (a sole would have tipped)"


#: Per gain name: slider floor for its maximum and slider step (kp 1/s², kd 1/s, ki 1/s, kv s).
GAIN_SLIDERS = {"kp": (1000.0, 1.0), "kd": (100.0, 0.1), "ki": (100.0, 0.5), "kv": (1.0, 0.01)}
#: The same for the internal-force feedback (kp N/N, ki 1/s, limit N or N m).
INTERNAL_GAIN_SLIDERS = {"kp": (1.0, 0.01), "ki": (100.0, 0.5), "limit": (50.0, 0.5)}


class TaskRow:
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
        self._edits = EditGuard()
        for key, slider in self.sliders.items():
            self._edits.track(key, slider)
            slider.on_update(self._gain_callback(send, key, slider))

    def _gain_callback(self, send: Send, key: str, slider: viser.GuiSliderHandle) -> Callable[[viser.GuiEvent], None]:
        def changed(event: viser.GuiEvent) -> None:
            if event.client is not None:
                value = float(slider.value)
                self._edits.edited(key, value)
                send("set_gains", task=self.name, **{key: value})
        return changed

    def update(self, task: dict[str, Any]) -> None:
        kappa = task.get("condition_number")
        kappa_text = "∞" if kappa is None else f"{kappa:.3g}"
        text = f"error {task['error_norm']:.3e} · κ {kappa_text}"
        blocked = task.get("blocked") or []
        if task.get("infeasible"):
            _set(self.status, f'<div style="background:#ffd6d6;color:#a00000;padding:2px 6px;border-radius:4px">'
                              f"⚠ INFEASIBLE · {html.escape(text)}</div>")
        elif blocked:  # stalled against joint stops or effort limits (behaviors.runtime.blocked)
            joints = ", ".join(str(joint) for joint in blocked)
            _set(self.status, f'<div style="background:#ffe9c7;color:#8a4b00;padding:2px 6px;border-radius:4px">'
                              f"⚠ BLOCKED by {html.escape(joints)} · {html.escape(text)}</div>")
        else:
            _set(self.status, f'<div style="padding:2px 6px">{html.escape(text)}</div>')
        for key, slider in self.sliders.items():
            value = _first(task["gains"][key])
            if value > slider.max:
                slider.max = _slider_max(value, slider.max)
            self._edits.assign(key, slider, value)


class TaskPanels:
    """One folder per task of the active primitive, in priority order; rebuilt on a new primitive."""

    def __init__(self, server: viser.ViserServer, send: Send) -> None:
        self.server, self.send = server, send
        self.folder = server.gui.add_folder("Tasks", order=2)
        self.rows: list[TaskRow] = []
        self._signature: tuple = ()

    def update(self, telemetry: dict[str, Any]) -> None:
        tasks = sorted(telemetry["tasks"], key=lambda t: t["priority"])
        signature = (telemetry["state"], tuple((t["name"], t["type"], t["priority"]) for t in tasks))
        if signature != self._signature:
            plotted = {row.name: row.plot.value for row in self.rows}
            for row in self.rows:
                row.folder.remove()
            with self.folder:
                self.rows = [TaskRow(self.server.gui, self.send, task,
                                     plotted.get(task["name"], task["type"] != "posture"))
                             for task in tasks]
            self._signature = signature
        for row, task in zip(self.rows, tasks):
            row.update(task)

    def plotted(self) -> list[str]:
        return [row.name for row in self.rows if row.plot.value]

    def remove(self) -> None:
        self.folder.remove()


class History:
    """Telemetry samples of the last :data:`PLOT_SECONDS` (forgotten when the engine resets)."""

    def __init__(self) -> None:
        self.samples: deque[dict[str, Any]] = deque()

    def add(self, sample: dict[str, Any]) -> None:
        if self.samples and self.samples[-1]["t"] > sample["t"]:  # the engine was reset: time went back
            self.samples.clear()
        self.samples.append(sample)
        while sample["t"] - self.samples[0]["t"] > PLOT_SECONDS:
            self.samples.popleft()


class RollingChart:
    """One uPlot chart of named series of a :class:`History` field, rebuilt when the names change,
    removed when there are none."""

    def __init__(self, gui: viser.GuiApi, folder: viser.GuiFolderHandle, title: str, order: float) -> None:
        self.gui, self.folder, self.title, self.order = gui, folder, title, order
        self._names: tuple[str, ...] = ()
        self._handle: viser.GuiUplotHandle | None = None

    def draw(self, history: History, field: str, names: tuple[str, ...], dashed: frozenset[str] = frozenset()) -> None:
        if not names:
            self.remove()
            return
        times = np.array([s["t"] for s in history.samples])
        data = (times, *(np.array([s[field].get(n, np.nan) for s in history.samples]) for n in names))
        if self._handle is not None and self._names == names:
            self._handle.data = data
            return
        self.remove()
        series = (uplot.Series(label="t (s)"),
                  *(uplot.Series(label=n, stroke=COLORS[i % len(COLORS)], width=2,
                                 **({"dash": [6, 4]} if n in dashed else {}))  # type: ignore[typeddict-item]  # a JSON array
                    for i, n in enumerate(names)))
        with self.folder:
            self._handle = self.gui.add_uplot(data, series, title=self.title, aspect=1.6,
                                              scales={"x": uplot.Scale(time=False, auto=True)}, order=self.order)
        self._names = names

    def remove(self) -> None:
        if self._handle is not None:
            self._handle.remove()
        self._handle, self._names = None, ()


class PlotPanel:
    """Rolling uPlot charts of the chosen task errors and of the contact normal forces; beside
    them, dashed, a recorded run's at the same times when there is one (a live fork's GUI)."""

    def __init__(self, server: viser.ViserServer) -> None:
        self.gui = server.gui
        self.folder = self.gui.add_folder("Plots", order=3)
        self._history = History()
        self._errors = RollingChart(self.gui, self.folder, "task error norm", 0)
        self._forces = RollingChart(self.gui, self.folder, "contact normal force (N)", 1)
        self._next = 0.0

    def push(self, telemetry: dict[str, Any], tasks: list[str],
             recorded: dict[str, dict[str, float]] | None = None) -> None:
        """Add a telemetry sample; ``recorded``: the recorded run's curves at its time
        (:func:`~wbosc.gui.recorded_overlay.recorded_curves`), each shown dashed beside its live
        curve under the same name plus :data:`RECORDED_SUFFIX`."""
        curves: dict[str, dict[str, float]] = {
            "errors": {t["name"]: t["error_norm"] for t in telemetry["tasks"]},
            "forces": {c["name"]: c["normal_force"] for c in telemetry["contacts"]}}
        shown = {"errors": list(tasks), "forces": list(curves["forces"])}
        dashed: set[str] = set()
        for field, values in (recorded or {}).items():
            twins = {name + RECORDED_SUFFIX: value for name, value in values.items() if name in shown[field]}
            curves[field].update(twins)
            shown[field] += list(twins)
            dashed.update(twins)
        self._history.add({"t": telemetry["time"], **curves})
        now = time.monotonic()
        if now >= self._next:
            self._next = now + PLOT_PERIOD
            self._errors.draw(self._history, "errors", tuple(shown["errors"]), frozenset(dashed))
            self._forces.draw(self._history, "forces", tuple(shown["forces"]), frozenset(dashed))

    def remove(self) -> None:
        self.folder.remove()


def _flags(violations: dict[str, Any]) -> str:
    """``contact: what it violates, ...``, escaped for HTML."""
    return ", ".join(f"{html.escape(str(name))}: {html.escape(str(why))}" for name, why in violations.items())


def coordinate_table(internal: dict[str, Any] | None) -> str:
    """Every internal-force coordinate (tensions, normal moments, CoPs: Eq 50-57) as a task row:
    reference, model estimate, sensed value and the closed loop's correction; above it the
    feasibility of the request (Eq 18-30: flags, the applied fraction, κ of the internal rows) and
    any violation by the wrenches actually applied."""
    if not internal or not internal.get("coordinates"):
        return ""
    kappa = internal.get("condition_number")
    violations = internal.get("violations") or {}
    if internal.get("feasible", True):
        verdict = '<span style="color:#1a7f37">feasible</span>'
    else:
        verdict = (f'<span style="color:#a00000">⚠ INFEASIBLE ({_flags(violations)}); applied '
                   f'{100.0 * internal.get("applied_fraction", 1.0):.0f} %</span>')
    head = f"{verdict} · κ {'∞' if kappa is None else f'{kappa:.3g}'}"
    applied = internal.get("applied_violations") or {}
    if applied:  # the wrenches of the final torques (with the correction, after saturation)
        head += f'<br><span style="color:#a00000">⚠ applied wrenches violate: {_flags(applied)}</span>'
    cells = "".join(
        f"<tr><td>{html.escape(c['label'])}</td>" + "".join(f"<td style='text-align:right'>{c[key]:.2f}</td>"
                                                              for key in ("reference", "model", "sensed", "correction"))
        + "</tr>" for c in internal["coordinates"])
    return (f'<div style="padding:0 6px;font-size:0.8em">{head}<table style="width:100%">'
            "<tr><th>coordinate</th><th>ref</th><th>model</th><th>sensed</th><th>corr</th></tr>"
            f"{cells}</table></div>")


class InternalForcePanel:
    """The internal tensions between the contacts (Eq 50-51): per pair a slider for the reference
    (sends ``set_tension``), its reference, the controller's estimate and the sensed value, and a
    rolling chart of reference (dashed) and sensed tension. Rebuilt when the contact pairs change.
    Below, a slider per gain of the PI feedback on the sensed internal forces (``kp``, ``ki``,
    ``limit``: sends ``set_internal_force_gains``), as the task panels have for task gains."""

    def __init__(self, server: viser.ViserServer, send: Send) -> None:
        self.gui, self.send = server.gui, send
        self.folder = self.gui.add_folder("Internal forces", order=2.5)
        self._history = History()
        self._chart = RollingChart(self.gui, self.folder, "internal tension (N)", 100)
        self._pairs: tuple[str, ...] = ()
        self._rows: dict[str, tuple[viser.GuiSliderHandle, viser.GuiHtmlHandle]] = {}
        self._edits = EditGuard()  # keys: ("gain", name) and ("tension", pair)
        self._next = 0.0
        with self.folder:
            self._empty = self.gui.add_markdown("No contact pair in this state.")
            self._gains = {key: self.gui.add_slider(f"feedback {key}", 0.0, floor, step, 0.0, order=900 + index)
                           for index, (key, (floor, step)) in enumerate(INTERNAL_GAIN_SLIDERS.items())}
            self._coordinates = self.gui.add_html("", order=1000)
        for key, slider in self._gains.items():
            self._edits.track(("gain", key), slider)
            slider.on_update(self._gain_callback(key, slider))

    def push(self, telemetry: dict[str, Any]) -> None:
        """Every telemetry message: the chart's history (redrawn at most every PLOT_PERIOD)."""
        tensions = telemetry.get("tensions") or []
        sample: dict[str, Any] = {"t": telemetry["time"], "tensions": {}}
        for tension in tensions:
            sample["tensions"][f"{tension['pair']} reference"] = tension["reference"]
            sample["tensions"][f"{tension['pair']} sensed"] = tension["sensed"]
        self._history.add(sample)
        now = time.monotonic()
        if now >= self._next:
            self._next = now + PLOT_PERIOD
            names = tuple(sample["tensions"])
            self._chart.draw(self._history, "tensions", names, frozenset(n for n in names if n.endswith(" reference")))

    def update(self, telemetry: dict[str, Any]) -> None:
        """At the panels' rate: the rows (rebuilt when the pairs change) and their values."""
        tensions = {t["pair"]: t for t in telemetry.get("tensions") or []}
        if tuple(tensions) != self._pairs:
            self._rebuild(tuple(tensions), tensions)
        internal = telemetry.get("internal_forces") or {}
        _set(self._coordinates, coordinate_table(internal))
        gains = internal.get("gains")
        for key, slider in self._gains.items() if gains else ():
            value = float(cast(dict, gains)[key])  # gains: iterated only when there are
            if value > slider.max:
                slider.max = min(_slider_max(value, slider.max), MAX_INTERNAL_FORCE_GAINS[key])
            self._edits.assign(("gain", key), slider, value)
        for pair, (slider, status) in self._rows.items():
            tension = tensions[pair]
            _set(status, f'<div style="padding:0 6px;font-size:0.85em">reference {tension["reference"]:.2f} N · '
                         f'estimate {tension["estimate"]:.2f} N · sensed {tension["sensed"]:.2f} N</div>')
            reference = float(tension["reference"])
            if abs(reference) > slider.max:
                top = _slider_max(abs(reference), slider.max)
                slider.min, slider.max = -top, top
            self._edits.assign(("tension", pair), slider, reference)

    def _rebuild(self, pairs: tuple[str, ...], tensions: dict[str, dict[str, Any]]) -> None:
        for slider, status in self._rows.values():
            slider.remove()
            status.remove()
        self._rows, self._pairs = {}, pairs
        self._empty.visible = not pairs
        with self.folder:
            for index, pair in enumerate(pairs):
                top = _slider_max(abs(float(tensions[pair]["reference"])), TENSION_SLIDER_FLOOR)
                slider = self.gui.add_slider(f"tension {pair} (N)", -top, top, 0.5, float(tensions[pair]["reference"]),
                                             order=2 * index)
                status = self.gui.add_html("", order=2 * index + 1)
                self._edits.track(("tension", pair), slider)
                slider.on_update(self._callback(pair, slider))
                self._rows[pair] = (slider, status)

    def _gain_callback(self, key: str, slider: viser.GuiSliderHandle) -> Callable[[viser.GuiEvent], None]:
        def changed(event: viser.GuiEvent) -> None:
            if event.client is not None:
                value = float(slider.value)
                self._edits.edited(("gain", key), value)
                self.send("set_internal_force_gains", **{key: value})
        return changed

    def _callback(self, pair: str, slider: viser.GuiSliderHandle) -> Callable[[viser.GuiEvent], None]:
        def changed(event: viser.GuiEvent) -> None:
            if event.client is not None:
                value = float(slider.value)
                self._edits.edited(("tension", pair), value)
                self.send("set_tension", pair=pair, value=value)
        return changed

    def remove(self) -> None:
        self.folder.remove()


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
