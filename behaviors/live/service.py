"""The live engine process: a behavior runner paced to real time and served over zenoh.

Threads: the *servo thread* (the caller of :meth:`LiveService.run`) owns the
:class:`~wbosc.behaviors.runtime.runner.BehaviorRunner` and never waits on a client; zenoh's runtime
threads run at a lower scheduling priority (:mod:`wbosc.behaviors.live.priority`), and once
started the process's objects are frozen out of the garbage collector
(:mod:`wbosc.behaviors.runtime.collector`), so no full collection stops the servo thread:

* client payloads arrive through the :class:`~wbosc.behaviors.live.inbox.Inbox` (size-limited by
  zenoh at the transport, queued boundedly, parsed and validated on the parser thread); at the
  start of every tick the servo thread applies at most
  :data:`~wbosc.behaviors.live.inbox.TICK_BUDGET` validated messages, so each command or teleop
  step takes effect within a tick or a few of its arrival, and a flood is dropped and counted
  instead of stretching a tick;
* everything published (telemetry, acks, rejections) goes through the
  :class:`~wbosc.behaviors.live.outbox.Outbox` thread with drop congestion control: a stalled
  subscriber loses samples, the engine loses nothing;
* hot-reload validation and saving gains run on the
  :class:`~wbosc.behaviors.live.file_worker.FileWorker` thread; only the validated skill is swapped
  in between ticks.

Falls and faults (:mod:`wbosc.behaviors.runtime.safety`): the runner switches to its safe mode, telemetry
carries ``safety`` (reason, time, mode) and ``torque_max``, an ``error`` event says so once; the
``reset`` command starts the skill again.

Every input is answered: ``ack`` once applied, ``rejected`` (with the reason and at most a short
preview of a bad value) when refused — malformed, out of range, non-finite, refused by the runner,
or raising anything at all. Rejections and drops are counted in telemetry (``rejected``,
``dropped``).

Pacing: tick ``k`` is due at ``start + k dt`` of wall time; the thread sleeps when ahead. When a
tick is slower than real time the loop does not accumulate a backlog (a debt above
:data:`MAX_LAG` is dropped) and telemetry reports the real-time factor ``rtf`` < 1 and the
longest wall-clock gap between two ticks since the previous telemetry message (``tick_gap_ms``).
Telemetry's ``support_scale_min`` is the smallest factor the support governor scaled the motion by
over the last second (:class:`~wbosc.behaviors.live.recent_minimum.RecentMinimum`; 1: not governed).

Recording (``--record`` or the ``record`` command, e.g. the GUI's toggle): a
:class:`~wbosc.behaviors.recording.recorder.RunRecorder` samples the ticks into
``<out>/recording.mcap`` and logs every command and teleop step with its outcome as it was applied
(a full writer queue drops and counts, it never blocks the servo thread). A ``reset`` ends the
recording (the clock goes back); the operator starts a new one.

Served on the session's keys (see :mod:`wbosc.behaviors.live.protocol`): telemetry at ``telemetry_hz``, events,
the ``scene`` queryable (merged body meshes, :mod:`wbosc.behaviors.live.geometry`: a remote GUI needs no robot
files), the ``skill`` queryable (states, transitions, teleop targets), both answered on threads of
their own at a bounded rate (:mod:`wbosc.behaviors.live.queryables`), and the engine's liveliness
token. Clients' liveliness tokens are counted (``clients`` in telemetry,
:mod:`wbosc.behaviors.live.clients`); a client that dies is simply gone, the engine runs on.
"""

from __future__ import annotations

import sys
import threading
import time
from collections import deque
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np
import zenoh

from wbosc.behaviors.format.loader import load_skill
from wbosc.behaviors.live import protocol
from wbosc.behaviors.live.clients import LiveClients
from wbosc.behaviors.live.deadlines import DeadlineMonitor
from wbosc.behaviors.live.file_worker import VALIDATION_BUDGET, FileWorker
from wbosc.behaviors.live.geometry import DEFAULT_CELL
from wbosc.behaviors.live.geometry import encode as encode_geometry
from wbosc.behaviors.live.goal_precheck import ReachPrecheck
from wbosc.behaviors.live.inbox import RING_CAPACITY, Inbox, Incoming
from wbosc.behaviors.live.outbox import Outbox
from wbosc.behaviors.live.priority import call_at_lower_priority
from wbosc.behaviors.live.queryables import RateLimitedQueryable
from wbosc.behaviors.live.recent_minimum import RecentMinimum
from wbosc.behaviors.live.recordings import LiveRecordings
from wbosc.behaviors.live.zenoh_session import ZenohSecurity, limit_ingress, make_config
from wbosc.behaviors.runtime.collector import freeze_setup_objects
from wbosc.behaviors.runtime.commands import COMMANDS, TELEOP
from wbosc.behaviors.runtime.hot_reload import ReloadResult, SkillWatcher
from wbosc.behaviors.runtime.runner import BehaviorRunner
from wbosc.behaviors.runtime.safety import SATURATION_TIME, Trip
from wbosc.behaviors.runtime.save_gains import TunedGains, save_gains
from wbosc.behaviors.runtime.skill_info import skill_info

#: Wall-clock lag (s) beyond which the pacer stops trying to catch up.
MAX_LAG = 0.05
DEFAULT_TELEMETRY_HZ = 50.0
#: Decimals kept in streamed poses (0.01 mm / 1e-5 quaternion units).
POSE_DECIMALS = 5
#: GIL switch interval of the engine process (s). Python's default (5 ms) would let a busy
#: zenoh, parser or file thread keep the servo thread waiting for up to 5 ms.
SWITCH_INTERVAL = 2e-4
#: Full answers per second of the scene queryable (1.36 MB each for the G1: at most 5.4 MB/s) and of
#: the skill queryable; queries over the rate are told to ask again (:mod:`~wbosc.behaviors.live.queryables`).
SCENE_ANSWERS_PER_SECOND, SKILL_ANSWERS_PER_SECOND = 4.0, 50.0


class LiveService:
    """Runs ``skill_path`` in real time and serves it on a zenoh peer session."""

    def __init__(
        self,
        skill_path: str | Path,
        *,
        listen: Sequence[str],
        connect: Sequence[str] = (),
        session: str = protocol.DEFAULT_SESSION,
        telemetry_hz: float = DEFAULT_TELEMETRY_HZ,
        mesh_cell: float = DEFAULT_CELL,
        watch: bool = False,
        seed: int | None = None,
        safe_mode: str = "damping",
        saturation_time: float = SATURATION_TIME,
        security: ZenohSecurity | None = None,
        record: bool = False,
        out: Path | None = None,
        record_every: int = 5,
        reload_budget: float | None = None,
        runner: BehaviorRunner | None = None,
    ) -> None:
        """``runner``: go on with this one, already in some state (a fork: ``wbosc replay --fork-at T
        --live``), instead of starting ``skill_path`` (then the file hot reload watches)."""
        self.path = Path(skill_path)
        self.runner = runner if runner is not None else BehaviorRunner(
            load_skill(self.path), seed=seed, safe_mode=safe_mode, saturation_time=saturation_time)
        self.keys = protocol.Keys(session)
        self.listen, self.connect = list(listen), list(connect)
        self.security = security or ZenohSecurity()
        self.telemetry_period = 1.0 / telemetry_hz
        self.watcher = SkillWatcher(self.path) if watch else None
        self.rejected = 0  # refused on the servo thread (the parser counts its own)
        self.rtf = 1.0
        self.tick_gap = 0.0  # s: longest gap between two ticks since the last telemetry message
        self._support_scales = RecentMinimum()  # the support governor's scale per tick
        self.support_scale_min = 1.0  # its smallest over the last second (telemetry)
        self.deadlines = DeadlineMonitor(self.runner.dt)
        runner = self.runner  # point goals beyond the reach models are refused by the parser (goal_precheck)
        self.inbox = Inbox(self._reject, check=ReachPrecheck(lambda: runner.skill, lambda: runner.current_state))
        self.outbox = Outbox(self._put_telemetry, self._put_event)
        self.worker = FileWorker(self.watcher, self._report_reload, lambda text: self._send_event("error", None, text),
                                 VALIDATION_BUDGET if reload_budget is None else reload_budget)
        self._clients: LiveClients | None = None
        self._queryables: dict[str, RateLimitedQueryable] = {}
        self._reported_trip: Trip | None = None
        self._stop = threading.Event()
        self._seq = 0
        meshes = self.runner.plant.visual_meshes(mesh_cell)
        self._geometry = encode_geometry(meshes)
        self._body_ids = np.array([mesh.body_id for mesh in meshes], dtype=int)
        #: the skill queryable's answer, encoded when the skill changes (start, hot reload) on the
        #: servo thread: a flood of queries then costs the zenoh threads no Python work beyond the
        #: reply (encoding it took 6 µs a query, holding the GIL from the servo loop)
        self._skill_info = protocol.encode(self.skill_info())
        self._zenoh: zenoh.Session | None = None
        self.out = Path(out) if out is not None else None
        self.recordings = LiveRecordings(self.runner, self.out, record_every,
                                         lambda message_id, text: self._send_event("ack", message_id, text))
        self._step_requested = False  # the step command: one tick of the paused run, next loop
        self.runner.pause_at_breakpoints = True
        if record:
            self.recordings.start()

    # -- zenoh side (callbacks run on zenoh threads: keep them short) ---------------------------
    def open(self) -> None:
        """Open the session and declare every key; the engine is visible once this returns."""
        keys = self.keys
        config = limit_ingress(make_config(self.listen, self.connect, self.security, keys.root),
                               [keys.cmd, keys.teleop, keys.scene, keys.skill], protocol.MAX_MESSAGE_BYTES)
        z = self._zenoh = call_at_lower_priority(lambda: zenoh.open(config))
        self._telemetry = z.declare_publisher(keys.telemetry, congestion_control=zenoh.CongestionControl.DROP)
        self._events = z.declare_publisher(keys.events, congestion_control=zenoh.CongestionControl.DROP)
        self._subscribers = {channel: z.declare_subscriber(key, zenoh.handlers.RingChannel(RING_CAPACITY))
                             for channel, key in (("cmd", keys.cmd), ("teleop", keys.teleop))}
        self._clients = LiveClients(z, keys.clients_alive)
        self._queryables = {
            "scene": RateLimitedQueryable(z, keys.scene, lambda: self._geometry, SCENE_ANSWERS_PER_SECOND),
            "skill": RateLimitedQueryable(z, keys.skill, lambda: self._skill_info, SKILL_ANSWERS_PER_SECOND),
        }
        for channel, subscriber in self._subscribers.items():
            self.inbox.attach(channel, subscriber.handler)
        self.outbox.start()
        self.worker.start()
        self._token = z.liveliness().declare_token(keys.engine_alive)

    def _put_telemetry(self, payload: bytes) -> None:
        self._telemetry.put(payload)

    def _put_event(self, payload: bytes) -> None:
        self._events.put(payload)

    def close(self) -> None:
        self.recordings.close()
        self.deadlines.collector.close()
        if self._zenoh is not None:
            self._token.undeclare()
            for subscriber in self._subscribers.values():
                subscriber.undeclare()  # ends the parser threads
            self.inbox.join()
            for queryable in self._queryables.values():
                queryable.close()  # ends its thread
            if self._clients is not None:
                self._clients.close()
            self.worker.stop()
            self.outbox.stop()  # last: it sends the others' answers
            self._zenoh.close()
            self._zenoh = None

    def stop(self) -> None:
        """Ask :meth:`run` to return after the current tick (any thread, signal handlers)."""
        self._stop.set()

    # -- servo thread ---------------------------------------------------------------------------
    def run(self, until: float | None = None, on_tick: Callable[[BehaviorRunner], None] | None = None) -> None:
        """Tick in real time until :meth:`stop` (or simulated time ``until``); ``on_tick`` is called
        on the servo thread after every tick (a recorder, an experiment's measurements)."""
        runner, dt = self.runner, self.runner.dt
        sys.setswitchinterval(SWITCH_INTERVAL)
        freeze_setup_objects()  # no full collection over the setup's objects while serving
        self.deadlines.collector.forget()  # that deliberate collection is not the servo loop's
        start = last_tick = time.perf_counter()
        ticks = 0
        next_telemetry = start
        window: deque[tuple[float, float]] = deque()
        while not self._stop.is_set():
            began = time.perf_counter()
            self.deadlines.begin()
            inputs = self.inbox.take()
            for incoming in inputs:
                self._handle(incoming)
            if self.recordings.finishing:
                self.recordings.answer_finished()
            skill = self.worker.take_skill()
            if skill is not None:
                result = self.watcher.apply(runner, skill)  # type: ignore[union-attr]  # skills to apply come only from a watcher
                if not result.ok:  # counted with the rejected messages
                    self.rejected += 1
                else:
                    self._skill_info = protocol.encode(self.skill_info())
                self.recordings.event("reload", ok=result.ok, message=result.message,
                                      skill=runner.skill.source if result.ok else None)
                self._report_reload(result)
            stepping, self._step_requested = self._step_requested and runner.paused, False
            paused = runner.paused and not stepping
            try:
                command = runner.step() if stepping else runner.tick()
            except Exception as exc:  # a bug in a tick must not end the engine
                if runner.in_safe_mode:
                    raise  # the safe mode's own tick failed: there is nothing safer to fall back on
                runner.report_internal_error(f"{type(exc).__name__}: {exc}")
                command = None
            if self.recordings.active is not None and not paused:
                self.recordings.active.record(command)
            if runner.trip is not self._reported_trip:  # tripped (or cleared by a reset)
                self._reported_trip = runner.trip
                if self._reported_trip is not None:
                    self._send_event("error", None, f"{self._reported_trip.describe()}; send reset to start again")
            ticks += 1
            if command is not None:
                self._support_scales.add(command.support_scale)
            if on_tick is not None:
                on_tick(runner)
            now = time.perf_counter()
            self.tick_gap, last_tick = max(self.tick_gap, now - last_tick), now
            published = now >= next_telemetry
            if published:
                if window and runner.time < window[-1][1]:  # reset: the clock went back
                    window.clear()
                window.append((now, runner.time))
                wall = time.time()  # the message's clock: the instant its rtf is measured at
                while now - window[0][0] > 1.0:
                    window.popleft()
                if len(window) > 1 and now > window[0][0]:
                    self.rtf = (window[-1][1] - window[0][1]) / (now - window[0][0])
                self.support_scale_min = self._support_scales.close_period(now)
                self.publish_telemetry(wall)
                self.tick_gap = 0.0
                next_telemetry = max(next_telemetry + self.telemetry_period, now)
            self.deadlines.check(time.perf_counter() - began, runner, inputs, skill is not None, published)
            if until is not None and runner.time >= until:
                break
            now = time.perf_counter()
            ahead = start + ticks * dt - now
            if ahead > 0.0:
                time.sleep(ahead)
            elif ahead < -MAX_LAG:
                start, ticks = now, 0  # slower than real time: drop the backlog, rtf shows it

    def _handle(self, incoming: Incoming) -> None:
        """Apply one validated message; whatever it raises is a counted, answered rejection."""
        message = incoming.message
        what = ({"target": message.target, "delta": list(message.delta), "yaw": message.yaw}
                if isinstance(message, protocol.Teleop) else {"op": message.op, "args": message.args})
        try:
            if incoming.judged_in is not None and incoming.judged_in != self.runner.current_state:
                raise ValueError(f"the goal was checked against the reach of state '{incoming.judged_in}', which "
                                 f"the engine left for '{self.runner.current_state}' before applying it: send it again")
            text = self._apply(message)
        except Exception as exc:  # no client input may end the servo loop
            self.rejected += 1
            if isinstance(exc, (ValueError, KeyError)):
                reason = exc.args[0] if isinstance(exc, KeyError) and exc.args else exc
            else:
                reason = f"internal error ({type(exc).__name__}: {exc})"
            self.recordings.event(incoming.channel, **what, outcome="rejected", message=str(reason))
            self._send_event("rejected", message.id, f"rejected {incoming.channel}: {reason}")
            return
        self.recordings.event(incoming.channel, **what, outcome="ack", message=text)
        if text is not None:
            self._send_event("ack", message.id, text)

    def _apply(self, message: protocol.Command | protocol.Teleop) -> str | None:
        """Apply a COMMAND or TELEOP step as the command table says
        (:mod:`~wbosc.behaviors.runtime.commands`); the ack text, or None when the answer comes
        later. The commands the service serves itself (no ``apply`` in the table): ``save_gains``
        writes the file off the servo thread, ``step`` runs one tick of a paused loop, ``record``
        starts or finishes a recording; a ``reset`` also finishes the recording (the clock goes
        back)."""
        runner = self.runner
        entry = TELEOP if isinstance(message, protocol.Teleop) else COMMANDS[message.op]
        if entry.name == "reset" and self.recordings.active is not None:
            path = self.recordings.stop()
            runner.reset()
            return f"reset done; recording stopped: {path}"
        if entry.apply is not None:
            return entry.apply(runner, message.args)
        if entry.name == "record":
            if message.args["on"]:
                return f"recording into {self.recordings.start()}"
            if self.recordings.stop(answer=message.id) is None:
                return "not recording"
            return None  # answered once the file is written (_answer_finished)
        if entry.name == "step":
            if not runner.paused:
                raise ValueError("step runs one tick of a paused run: pause first")
            self._step_requested = True
            return "one tick"
        tuned = {key: TunedGains(**gains) for key, gains in runner.changed_gains().items()}
        internal = runner.tuned_internal_force_gains()
        if not self.worker.submit(lambda: self._save_gains(message.id, tuned, internal)):
            raise ValueError("the engine is busy writing files; try again")
        return None

    def _save_gains(self, message_id: str, tuned: dict[tuple[str, str], TunedGains],
                    internal: dict[str, dict[str, float]]) -> None:
        """On the file worker (the writing in its helper process): save, then answer the command."""
        try:
            text = self.worker.helper.call(save_gains, self.path, tuned, internal)
        except (ValueError, RuntimeError) as exc:
            self.rejected += 1
            self._send_event("rejected", message_id, f"rejected cmd: {exc}")
            return
        self._send_event("ack", message_id, text)

    def _reject(self, channel: str, message_id: str | None, reason: str) -> None:
        self._send_event("rejected", message_id, f"rejected {channel}: {reason}")

    def _report_reload(self, result: ReloadResult) -> None:
        text = result.message + "".join(f"\n{line}" for line in result.problems[:5])
        self._send_event("info" if result.ok else "error", None, text)

    def _send_event(self, kind: str, message_id: str | None, text: str) -> None:
        self.outbox.event(protocol.event(kind, message_id, text, time.time()))

    # -- telemetry ------------------------------------------------------------------------------
    def telemetry(self, wall: float) -> dict:
        """The runner's snapshot plus poses, goals, contact forces and the service's counters;
        ``wall`` (s since the epoch) is the instant the tick it reports ended, at which ``rtf`` was
        measured: a client computes the same rtf from the messages' clocks."""
        runner = self.runner
        message = runner.snapshot()
        positions, quats = runner.plant.body_poses(self._body_ids)
        message["bodies"] = {
            "pos": np.round(positions, POSE_DECIMALS).tolist(),
            "quat": np.round(quats, POSE_DECIMALS).tolist(),
        }
        goals = {}
        for task in runner.tasks():
            goal = task.point_goal()
            if goal is not None:
                goals[task.name] = np.round(goal, POSE_DECIMALS).tolist()
        message["goals"] = goals
        self._seq += 1
        message.update(seq=self._seq, wall=wall, rtf=round(self.rtf, 3),
                       tick_gap_ms=round(self.tick_gap * 1e3, 3), support_scale_min=round(self.support_scale_min, 4),
                       rejected=self.rejected + self.inbox.rejected, dropped=self.inbox.dropped + self.outbox.dropped,
                       goal_check_failures=self.inbox.check_failures,
                       queries={name: queryable.counts() for name, queryable in self._queryables.items()},
                       clients=len(self._clients) if self._clients is not None else 0,
                       teleop_targets=runner.teleop_targets(),
                       recording=str(self.recordings.path) if self.recordings.path is not None else None,
                       **self.deadlines.telemetry())
        return message

    def publish_telemetry(self, wall: float) -> None:
        if self._zenoh is not None:
            self.outbox.telemetry(self.telemetry(wall))

    def skill_info(self) -> dict:
        return skill_info(self.runner.skill, str(self.path), self.runner.teleop_targets())
