"""The live engine process: a behavior runner paced to real time and served over zenoh.

Threads: the *servo thread* (the caller of :meth:`LiveService.run`) owns the
:class:`~wbosc.behaviors.runner.BehaviorRunner`; zenoh callbacks only append raw payloads to a
thread-safe queue, which the servo thread drains at the start of every tick, so each command or
teleop step is validated (:mod:`wbosc.behaviors.live.protocol`) and applied before the next control computation:
within one servo tick of its arrival. Rejected inputs (malformed, out of range, non-finite, or
refused by the runner) never reach the controller; each is answered with a ``rejected`` event and
counted in telemetry (``rejected``).

Pacing: tick ``k`` is due at ``start + k dt`` of wall time; the thread sleeps when ahead. When a
tick is slower than real time the loop does not accumulate a backlog (a debt above
:data:`MAX_LAG` is dropped) and telemetry reports the real-time factor ``rtf`` < 1.

Served on the session's keys (see :mod:`wbosc.behaviors.live.protocol`): telemetry at ``telemetry_hz``, events,
the ``scene`` queryable (merged body meshes, :mod:`wbosc.behaviors.live.geometry`: a remote GUI needs no robot
files), the ``skill`` queryable (states, transitions, teleop targets) and the engine's liveliness
token. Clients' liveliness tokens are counted (``clients`` in telemetry); a client that dies is
simply gone, the engine runs on.
"""

from __future__ import annotations

import queue
import sys
import threading
import time
from collections import deque
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np
import zenoh

from wbosc.behaviors.hot_reload import SkillWatcher
from wbosc.behaviors.loader import load_skill
from wbosc.behaviors.runner import BehaviorRunner
from wbosc.behaviors.conditions import describe
from wbosc.behaviors.live import protocol
from wbosc.behaviors.live.geometry import DEFAULT_CELL, encode as encode_geometry
from wbosc.behaviors.save_gains import TunedGains, save_gains
from wbosc.behaviors.live.zenoh_session import open_session

#: Wall-clock lag (s) beyond which the pacer stops trying to catch up.
MAX_LAG = 0.05
DEFAULT_TELEMETRY_HZ = 50.0
#: Decimals kept in streamed poses (0.01 mm / 1e-5 quaternion units).
POSE_DECIMALS = 5
#: GIL switch interval of the engine process (s). Python's default (5 ms) would let a busy servo
#: thread keep zenoh's callback threads waiting for up to 5 ms before a command is even queued.
SWITCH_INTERVAL = 2e-4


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
    ) -> None:
        self.path = Path(skill_path)
        self.runner = BehaviorRunner(load_skill(self.path), seed=seed)
        self.keys = protocol.Keys(session)
        self.listen, self.connect = list(listen), list(connect)
        self.telemetry_period = 1.0 / telemetry_hz
        self.watcher = SkillWatcher(self.path) if watch else None
        self.rejected = 0
        self.rtf = 1.0
        self._inbox: queue.SimpleQueue[tuple[str, bytes]] = queue.SimpleQueue()
        self._clients: set[str] = set()
        self._stop = threading.Event()
        self._seq = 0
        meshes = self.runner.plant.visual_meshes(mesh_cell)
        self._geometry = encode_geometry(meshes)
        self._body_ids = np.array([mesh.body_id for mesh in meshes], dtype=int)
        self._zenoh: zenoh.Session | None = None

    # -- zenoh side (callbacks run on zenoh threads: keep them short) ---------------------------
    def open(self) -> None:
        """Open the session and declare every key; the engine is visible once this returns."""
        z = self._zenoh = open_session(self.listen, self.connect)
        keys = self.keys
        self._telemetry = z.declare_publisher(keys.telemetry)
        self._events = z.declare_publisher(keys.events, congestion_control=zenoh.CongestionControl.BLOCK)
        self._subscribers = [
            z.declare_subscriber(keys.cmd, lambda sample: self._inbox.put(("cmd", sample.payload.to_bytes()))),
            z.declare_subscriber(keys.teleop, lambda sample: self._inbox.put(("teleop", sample.payload.to_bytes()))),
            z.liveliness().declare_subscriber(keys.clients_alive, self._on_client, history=True),
        ]
        self._queryables = [
            z.declare_queryable(keys.scene, lambda query: query.reply(keys.scene, self._geometry)),
            z.declare_queryable(keys.skill, lambda query: query.reply(keys.skill, protocol.encode(self.skill_info()))),
        ]
        self._token = z.liveliness().declare_token(keys.engine_alive)

    def _on_client(self, sample: zenoh.Sample) -> None:
        name = str(sample.key_expr).rsplit("/", 1)[-1]
        if sample.kind == zenoh.SampleKind.PUT:
            self._clients.add(name)
        else:
            self._clients.discard(name)

    def close(self) -> None:
        if self._zenoh is not None:
            self._token.undeclare()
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
        start = time.perf_counter()
        ticks = 0
        next_telemetry = start
        window: deque[tuple[float, float]] = deque()
        while not self._stop.is_set():
            self._drain()
            if self.watcher is not None:
                self._poll_reload()
            runner.tick()
            ticks += 1
            if on_tick is not None:
                on_tick(runner)
            now = time.perf_counter()
            if now >= next_telemetry:
                window.append((now, runner.time))
                while now - window[0][0] > 1.0:
                    window.popleft()
                if len(window) > 1 and now > window[0][0]:
                    self.rtf = (window[-1][1] - window[0][1]) / (now - window[0][0])
                self.publish_telemetry()
                next_telemetry = max(next_telemetry + self.telemetry_period, now)
            if until is not None and runner.time >= until:
                break
            ahead = start + ticks * dt - now
            if ahead > 0.0:
                time.sleep(ahead)
            elif ahead < -MAX_LAG:
                start, ticks = now, 0  # slower than real time: drop the backlog, rtf shows it

    def _drain(self) -> None:
        while not self._inbox.empty():  # only this thread takes from the queue
            channel, payload = self._inbox.get_nowait()
            self._handle(channel, payload)

    def _handle(self, channel: str, payload: bytes) -> None:
        message_id = None
        try:
            try:
                message = protocol.decode(payload)
            except ValueError:
                message_id = protocol.message_id_of(payload)  # name the refused payload if we can
                raise
            message_id = protocol.message_id(message)
            if channel == "teleop":
                step = protocol.parse_teleop(message)
                self.runner.teleop_move(step.target, np.array(step.delta), step.yaw)
                text = f"moved '{step.target}'"
            else:
                text = self._apply(protocol.parse_command(message))
        except (ValueError, KeyError, TypeError) as exc:  # ProtocolError is a ValueError
            self.rejected += 1
            reason = exc.args[0] if isinstance(exc, KeyError) and exc.args else exc
            self._send_event("rejected", message_id, f"rejected {channel}: {reason}")
            return
        self._send_event("ack", message_id, text)

    def _apply(self, command: protocol.Command) -> str:
        runner, op, args = self.runner, command.op, command.args
        if op == "set_gains":
            runner.set_gains(args["task"], **{key: args[key] for key in protocol.GAIN_NAMES if key in args})
            gains = runner.task(args["task"]).policy.gains()
            return f"gains of '{args['task']}': " + ", ".join(f"{name} {_short(value)}" for name, value in gains.items())
        if op == "set_goal":
            runner.set_task_goal(args["task"], args["value"])
            return f"goal of '{args['task']}' set"
        if op == "set_tension":
            runner.set_tension(args["pair"], args["value"])
            return f"tension of '{args['pair']}' set to {args['value']:g} N"
        if op == "force_transition":
            runner.force_transition(args["to"])
            return f"forced transition to '{args['to']}'"
        if op == "confirm":
            runner.confirm()
            return "transition confirmed"
        if op == "step_by_step":
            runner.set_step_by_step(args["on"])
            return f"step-by-step {'on' if args['on'] else 'off'}"
        if op == "event":
            runner.post_event(args["name"])
            return f"event '{args['name']}' posted"
        if op == "save_gains":
            return save_gains(self.path, {key: TunedGains(**gains) for key, gains in runner.tuned_gains().items()})
        if op == "ping":
            return "pong"
        getattr(runner, op)()  # pause, resume, reset
        return f"{op} done"

    def _poll_reload(self) -> None:
        result = self.watcher.poll(self.runner)  # type: ignore[union-attr]
        if result is not None:
            text = result.message + "".join(f"\n{line}" for line in result.problems[:5])
            self._send_event("info" if result.ok else "error", None, text)

    def _send_event(self, kind: str, message_id: str | None, text: str) -> None:
        if self._zenoh is not None:
            self._events.put(protocol.encode(protocol.event(kind, message_id, text, time.time())))

    # -- telemetry ------------------------------------------------------------------------------
    def telemetry(self) -> dict:
        """The runner's snapshot plus poses, goals, contact forces and the service's counters."""
        runner = self.runner
        message = runner.snapshot()
        positions, quats = runner.plant.body_poses(self._body_ids)
        message["bodies"] = {
            "pos": np.round(positions, POSE_DECIMALS).tolist(),
            "quat": np.round(quats, POSE_DECIMALS).tolist(),
        }
        goals = {}
        for task in runner.primitive.tasks():
            goal = task.point_goal()
            if goal is not None:
                goals[task.name] = np.round(goal, POSE_DECIMALS).tolist()
        message["goals"] = goals
        self._seq += 1
        message.update(seq=self._seq, wall=time.time(), rtf=round(self.rtf, 3),
                       rejected=self.rejected, clients=len(self._clients), teleop_targets=runner.teleop_targets())
        return message

    def publish_telemetry(self) -> None:
        if self._zenoh is not None:
            try:
                payload = protocol.encode(self.telemetry())
            except protocol.ProtocolError as exc:  # a non-finite estimate: say so, keep serving
                payload = protocol.encode(protocol.event("error", None, f"telemetry not sent: {exc}"))
                self._events.put(payload)
                return
            self._telemetry.put(payload)

    def skill_info(self) -> dict:
        skill = self.runner.skill
        return {
            "name": skill.name,
            "path": str(self.path),
            "initial_state": skill.initial_state,
            "states": skill.runnable_states(),
            "terminal": list(skill.terminal),
            "transitions": [
                [source, target, describe(t.when) if t is not None else "timeout", bool(t and t.confirm)]
                for source, target, t in skill.graph()
            ],
            "teleop_targets": self.runner.teleop_targets(),
        }


def _short(values: np.ndarray) -> str:
    return f"{values[0]:g}" if np.allclose(values, values[0]) else "[" + ", ".join(f"{v:g}" for v in values) + "]"
