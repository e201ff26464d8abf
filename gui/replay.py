"""``wbosc replay``: a recorded run in the browser, at any moment of it.

The viser GUI in replay mode, fed from a recording (:class:`~wbosc.behaviors.recording.reader.Recording`)
instead of an engine: a timeline slider, play / pause, speed, a step of one recorded tick either
way; the robot, the scene objects, the contact wrench arrows and friction cones and the task goals
drawn as they were at that time (:class:`~wbosc.gui.scene_view.SceneView`, the live GUI's own
view); the state machine (:class:`~wbosc.gui.state_graph.StateGraph`) with the state then active
highlighted; the whole run's task errors and contact forces plotted with a cursor at that time;
the transition log (a list to pick one from, previous / next) that jumps to them; the operator's
and the engine's events.

With a fork (``--fork-at``, or the **Fork here** button: :mod:`wbosc.behaviors.recording.fork`) the
fork's robot is drawn as a translucent ghost over the recorded one from the fork time on, and its
curves are overlaid on the plots (dashed, "(fork)"). **Go live from here** (or ``--fork-at T
--live``) goes on from that time as a live engine instead, with its own GUI drawing the recording
over it (:mod:`wbosc.gui.recorded_overlay`).

Every widget only asks for a time (:meth:`ReplayApp.seek`); one render thread draws the newest
time asked for (a fast scrub skips the frames in between instead of queueing them), so a frame
appears one decode and one scene update after the slider moved: :meth:`ReplayApp.render_time`
measures it (``wbosc replay --measure``).
"""

from __future__ import annotations

import html
import threading
import time
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
import viser
import viser.uplot as uplot

from wbosc.behaviors.recording.reader import Frame, Recording
from wbosc.gui.app import NOTIFY_SECONDS, gui_server
from wbosc.gui.panels import COLORS
from wbosc.gui.recorded_overlay import GhostView
from wbosc.gui.scene_view import SceneView
from wbosc.gui.state_graph import StateGraph

SPEEDS = ("0.1", "0.25", "0.5", "1", "2", "4", "10")
PLAY_PERIOD = 0.03  # s between frames while playing
PLOT_PERIOD = 0.15  # s between plot cursor redraws
MAX_EVENT_LINES = 200


def frame_view(frame: Frame, friction: float) -> dict[str, Any]:
    """A recorded sample in the shape the live view draws from telemetry (``bodies``, ``contacts``,
    ``goals``; :mod:`wbosc.behaviors.live.protocol`)."""
    cells, layout = frame.cells, frame.layout
    contacts = []
    for i, name in enumerate(layout.get("contacts", [])):
        contacts.append({
            "name": name, "cop": cells["cop"][i].tolist(), "force": cells["wrench"][i, :3].tolist(),
            "sensed_force": cells["sensed_wrench"][i, :3].tolist(), "normal": cells["normal"][i].tolist(),
            "normal_force": float(cells["normal_force"][i]), "friction": friction,
            "friction_margin": friction - float(cells["friction_ratio"][i]),
        })
    goals = {name: cells[f"goal:{name}"][:3].tolist() for name, _, _, _, point in layout.get("tasks", []) if point}
    return {"bodies": {"pos": cells["body_pos"].tolist(), "quat": cells["body_quat"].tolist()},
            "contacts": contacts, "goals": goals}


def with_cursor(times: np.ndarray, series: Sequence[np.ndarray], at: float) -> tuple[np.ndarray, ...]:
    """uPlot data of ``series`` over ``times`` plus a vertical cursor line at ``at``: two samples
    at ``at`` are inserted (every series keeps its value there), the last series is the cursor,
    spanning the others' range, NaN elsewhere."""
    index = int(np.searchsorted(times, at))
    x = np.concatenate([times[:index], [at, at], times[index:]])
    low, high = 0.0, 1.0
    finite = [s[np.isfinite(s)] for s in series]
    if any(len(f) for f in finite):
        low = min(float(f.min()) for f in finite if len(f))
        high = max(float(f.max()) for f in finite if len(f))
    columns = []
    for values in series:
        held = values[index - 1] if index > 0 else (values[0] if len(values) else np.nan)
        columns.append(np.concatenate([values[:index], [held, held], values[index:]]))
    cursor = np.full(len(x), np.nan)
    cursor[index], cursor[index + 1] = low, high
    return (x, *columns, cursor)


FORK_SUFFIX = " (fork)"


def overview_series(lines: list[dict[str, Any]], field: str) -> dict[str, np.ndarray]:
    """Per name, the overview's ``field`` (``errors`` or ``forces``) line by line (NaN where absent)."""
    names = sorted({name for line in lines for name in line[field]})
    return {name: np.array([line[field].get(name, np.nan) for line in lines]) for name in names}


def _resampled(times: np.ndarray, lines: list[dict[str, Any]], field: str) -> dict[str, np.ndarray]:
    """A fork's overview series on the original's times (NaN before the fork and after its end)."""
    if not lines:
        return {}
    own = np.array([line["time"] for line in lines])
    inside = (times >= own[0]) & (times <= own[-1])
    found = {}
    for name, values in overview_series(lines, field).items():
        resampled = np.full(len(times), np.nan)
        resampled[inside] = np.interp(times[inside], own, values)
        found[name + FORK_SUFFIX] = resampled
    return found


class _OverviewChart:
    """One uPlot chart of overview series over the whole run, with the cursor (a fork's series dashed)."""

    def __init__(self, gui: viser.GuiApi, title: str, times: np.ndarray, series: dict[str, np.ndarray]) -> None:
        self.times, self.names = times, list(series)
        self.values = [series[name] for name in self.names]
        styles = (uplot.Series(label="t (s)"),
                  *(uplot.Series(label=name, stroke=COLORS[i % len(COLORS)], width=1.5,
                                 **({"dash": [6, 4]} if name.endswith(FORK_SUFFIX) else {}))  # type: ignore[typeddict-item]  # a JSON array
                    for i, name in enumerate(self.names)),
                  uplot.Series(label="now", stroke="#000000", width=1))
        self.handle = gui.add_uplot(with_cursor(times, self.values, 0.0), styles, title=title, aspect=2.0,
                                    scales={"x": uplot.Scale(time=False, auto=True)})

    def cursor(self, at: float) -> None:
        self.handle.data = with_cursor(self.times, self.values, at)


class ReplayApp:
    """A viser server showing one recording (see the module docstring)."""

    def __init__(self, recording: Recording, host: str, port: int, allow_hosts: Sequence[str] = (),
                 fork: Callable[[float], Recording] | None = None, ghost: Recording | None = None,
                 go_live: Callable[[float], str] | None = None) -> None:
        self.recording = recording
        self._fork = fork  # makes a fork at a time (the Fork here button); None: no button
        self._go_live = go_live  # starts a live fork at a time, returns its GUI's address (Go live from here)
        self.server, self.access = gui_server(host, port, allow_hosts)
        self.friction = float(recording.info.get("friction", 0.8))
        self.scene = SceneView(self.server, self._goal_dragged)
        self.scene.build(recording.meshes())
        self._requested = recording.start_time
        self._wanted = threading.Event()
        self._stop = threading.Event()
        self._playing = False
        self._next_plot = 0.0
        self.shown: Frame | None = None
        self.render_seconds: list[float] = []  # time from a seek to its frame drawn, per rendered frame
        self._asked_at = time.perf_counter()
        info = recording.skill_info
        self.graph = StateGraph(info) if info.get("states") else None
        self.ghost: GhostView | None = None
        self.charts: list[_OverviewChart] = []
        self._plots_folder: viser.GuiFolderHandle | None = None
        self._build_timeline()
        self._build_state_machine()
        self.set_ghost(ghost)
        self._render(recording.start_time)

    @property
    def port(self) -> int:
        return int(self.server.get_port())

    # -- widgets --------------------------------------------------------------------------------
    def _build_timeline(self) -> None:
        gui, recording = self.server.gui, self.recording
        state = "finished" if recording.complete else "cut short (the run was killed: the complete chunks are shown)"
        gui.add_markdown(f"**Replay** of `{recording.info.get('skill', '?')}` · {recording.path.name} · {state} · "
                         f"{recording.sample_count} samples at {1.0 / recording.sample_period:.0f} Hz", order=-1)
        with gui.add_folder("Timeline", order=0):
            self.status = gui.add_markdown("")
            end = max(recording.end_time, recording.start_time + recording.sample_period)
            self.slider = gui.add_slider("time (s)", recording.start_time, end, recording.sample_period,
                                         recording.start_time)
            self.controls = gui.add_button_group("Play", ("◀ tick", "▶ play", "⏸ pause", "tick ▶"))
            self.speed = gui.add_dropdown("speed", SPEEDS, initial_value="1")
            if self._fork is not None:
                fork_button = gui.add_button("Fork here", hint="run the recorded skill again to this time, then on "
                                                               "(with the edited skill given to wbosc replay --skill)")
                fork_button.on_click(lambda event: self._start_fork())
            if self._go_live is not None:
                live_button = gui.add_button("Go live from here", hint="run the recorded skill again to this time, "
                                             "then on as a live engine with its own GUI (the recording drawn over it)")
                live_button.on_click(lambda event: self._start_live_fork())

        @self.slider.on_update
        def _(event: viser.GuiEvent) -> None:
            if event.client is not None:  # a user's drag (the play loop's own assignments are drawn by it)
                self._playing = False
                self.seek(float(self.slider.value))

        @self.controls.on_click
        def _(event: viser.GuiEvent) -> None:
            choice = event.target.value
            if choice == "▶ play":
                if self._requested >= self.recording.end_time:
                    self.seek(self.recording.start_time)
                self._playing = True
                self._wanted.set()
            elif choice == "⏸ pause":
                self._playing = False
            else:
                self._playing = False
                self.seek(self.recording.step(self._shown_time(), -1 if choice == "◀ tick" else 1))

    def _build_state_machine(self) -> None:
        gui, recording = self.server.gui, self.recording
        with gui.add_folder("State machine", order=1):
            self.graph_html = gui.add_html(self.graph.svg() if self.graph else "(no state machine recorded)")
            self._transition_times = [float(record["time"]) for record in recording.transitions]
            labels = tuple(f"{i + 1}. {record['time']:.3f} s · {record['from'] or '●'} → {record['to']} "
                           f"({record.get('cause', '')})"[:120] for i, record in enumerate(recording.transitions))
            self.transition_choice = gui.add_dropdown("transition", labels or ("(none)",), disabled=not labels,
                                                      hint="jump to the first sample of the state it entered")
            self.transition_steps = gui.add_button_group("jump", ("◀ previous transition", "next transition ▶"))
            self._labels = labels

            @self.transition_choice.on_update
            def _(event: viser.GuiEvent) -> None:
                if event.client is not None and labels:
                    self._jump(self._transition_times[labels.index(self.transition_choice.value)])

            @self.transition_steps.on_click
            def _(event: viser.GuiEvent) -> None:
                now = self._shown_time()
                if event.target.value.startswith("◀"):
                    earlier = [t for t in self._transition_times if t < now - self.recording.sample_period]
                    if earlier:
                        self._jump(earlier[-1])
                else:
                    later = [t for t in self._transition_times if t > now]
                    if later:
                        self._jump(later[0])
            with gui.add_folder("Events", expand_by_default=False):
                lines = [f"- {e['time']:.3f} s · {html.escape(_event_text(e))}"
                         for e in recording.events[:MAX_EVENT_LINES]]
                gui.add_markdown("\n".join(lines) or "none")
        with gui.add_folder("Tasks", order=2):
            self.tasks = gui.add_html("")

    def set_ghost(self, ghost: Recording | None) -> None:
        """Show ``ghost`` (a fork's recording) over the recorded run, or none; rebuilds the plots."""
        if self.ghost is not None:
            self.ghost.remove()
            self.ghost.recording.close()
        self.ghost = GhostView(self.server, ghost) if ghost is not None else None
        if self._plots_folder is not None:
            self._plots_folder.remove()
        self.charts, self._plots_folder = [], None
        lines = self.recording.overview
        if not lines:
            return
        times = np.array([line["time"] for line in lines])
        extra = ghost.overview if ghost is not None else []
        gui = self.server.gui
        self._plots_folder = gui.add_folder("Plots", order=3)
        with self._plots_folder:
            for field, title in (("errors", "task error norm (largest per block)"),
                                 ("forces", "contact normal force (N)")):
                series = {**overview_series(lines, field), **_resampled(times, extra, field)}
                if series:
                    self.charts.append(_OverviewChart(gui, title, times, series))
        self._next_plot = 0.0
        self._wanted.set()

    def _start_fork(self) -> None:
        """The Fork here button: make the fork off the GUI's threads, then show it as the ghost."""
        at = self._shown_time()

        def done(ghost: Recording) -> str:
            self.set_ghost(ghost)
            return f"the fork from t = {at:.3f} s is drawn as the blue ghost and dashed curves"

        self._in_background("Fork", f"re-running the recorded run to t = {at:.3f} s, then on to its end…",
                            lambda: self._fork(at), done)  # type: ignore[misc]  # offered only with a fork maker

    def _start_live_fork(self) -> None:
        """The Go live from here button: start the live fork off the GUI's threads, then say where its GUI is."""
        at = self._shown_time()
        self._in_background("Live fork", f"re-running the recorded run to t = {at:.3f} s, then live…",
                            lambda: self._go_live(at),  # type: ignore[misc]  # offered only with a launcher
                            lambda address: f"live from t = {at:.3f} s: open {address}")

    def _in_background(self, title: str, starting: str, work: Callable[[], Any], done: Callable[[Any], str]) -> None:
        """Say ``starting``, run ``work`` off the GUI's threads, then say what ``done`` makes of its
        result; what it raises (a fork that cannot be made, a process that does not start, no GUI
        address in time) is said, not raised."""
        self._notify(title, starting, "blue")

        def run() -> None:
            try:
                result = work()
            except (OSError, ValueError, TimeoutError) as exc:  # ForkError and SkillError are ValueErrors
                self._notify(f"{title} failed", str(exc), "red")
                return
            self._notify(title, done(result), "green")

        threading.Thread(target=run, name=f"wbosc-{title.lower().replace(' ', '-')}", daemon=True).start()

    def _notify(self, title: str, body: str, color: str) -> None:
        for client in self.server.get_clients().values():
            client.add_notification(title, body, auto_close_seconds=NOTIFY_SECONDS, color=color)

    # -- seeking and drawing --------------------------------------------------------------------
    def seek(self, at: float) -> None:
        """Show the recording at time ``at`` (any thread): the render thread draws it next."""
        self._requested = min(max(float(at), self.recording.start_time), self.recording.end_time)
        self._asked_at = time.perf_counter()
        self._wanted.set()

    def _jump(self, at: float) -> None:
        """To the first sample at or after ``at`` (a transition's: the state it entered)."""
        self._playing = False
        self.seek(at + 0.999 * self.recording.sample_period)

    def _shown_time(self) -> float:
        return self.shown.time if self.shown is not None else self._requested

    def _goal_dragged(self, task: str, value: list[float]) -> None:
        self._notify("Replay", f"'{task}': goals are as recorded here; fork the run to change them", "yellow")

    def _render(self, at: float) -> Frame:
        frame = self.recording.frame(at)
        self.shown = frame
        self.scene.update(frame_view(frame, self.friction))
        if self.ghost is not None:
            self.ghost.show(frame.time)
        text = f"t = **{frame.time:.3f} s** · tick {frame.tick} · state **{frame.state}**"
        if frame.layout.get("safe"):
            text += " · 🛑 safe mode"
        if self.status.content != text:
            self.status.content = text
        if self.graph is not None:
            svg = self.graph.svg(frame.state)
            if self.graph_html.content != svg:
                self.graph_html.content = svg
        table = _task_table(frame)
        if self.tasks.content != table:
            self.tasks.content = table
        now = time.monotonic()
        if now >= self._next_plot:
            self._next_plot = now + PLOT_PERIOD
            for chart in self.charts:
                chart.cursor(frame.time)
        return frame

    def render_time(self, at: float) -> float:
        """Seconds to decode and draw the frame at ``at`` (what a scrub waits for, server side)."""
        start = time.perf_counter()
        self._next_plot = 0.0
        self._render(at)
        return time.perf_counter() - start

    def run(self) -> None:
        """Serve until :meth:`stop`: draw the newest time asked for; while playing, advance it."""
        last = time.perf_counter()
        while not self._stop.is_set():
            if not self._playing:
                self._wanted.wait(0.25)
                if not self._wanted.is_set():
                    continue
            self._wanted.clear()
            now = time.perf_counter()
            if self._playing:
                target = self._requested + (now - last) * float(self.speed.value)
                if target >= self.recording.end_time:
                    target, self._playing = self.recording.end_time, False
                self._requested = target
            last = now
            asked = self._asked_at
            try:
                frame = self._render(self._requested)
            except Exception as exc:  # a damaged block must not end the replay: say so
                self.status.content = f"⚠ cannot show t = {self._requested:.3f} s: {exc}"
                continue
            self.render_seconds.append(time.perf_counter() - asked)
            if abs(float(self.slider.value) - frame.time) > 0.5 * self.recording.sample_period:
                self.slider.value = frame.time
            if self._playing:
                time.sleep(PLAY_PERIOD)

    def stop(self) -> None:
        self._stop.set()
        self._wanted.set()

    def close(self) -> None:
        self.server.stop()
        self.recording.close()
        if self.ghost is not None:
            self.ghost.recording.close()


def _event_text(event: dict[str, Any]) -> str:
    kind = event.get("kind", "?")
    if "op" in event:
        args = ", ".join(f"{k}={v}" for k, v in (event.get("args") or {}).items())
        return f"{kind} {event['op']}({args}): {event.get('outcome', '')} {event.get('message') or ''}".strip()
    if "target" in event:
        return f"teleop {event['target']} {event.get('delta')}: {event.get('outcome', '')}"
    return f"{kind}: {event.get('message', '')}"


def _task_table(frame: Frame) -> str:
    rows = "".join(
        f"<tr><td>{html.escape(name)}</td><td style='text-align:right'>{float(frame.cells[f'err:{name}']):.3e}</td>"
        f"<td style='text-align:right'>{float(frame.cells[f'kappa:{name}']):.3g}</td></tr>"
        for name, *_ in frame.layout.get("tasks", []))
    if not rows:
        return '<div style="padding:0 6px">no task (safe mode)</div>'
    return ('<div style="padding:0 6px;font-size:0.85em"><table style="width:100%"><tr><th>task</th><th>error</th>'
            f"<th>κ</th></tr>{rows}</table></div>")
