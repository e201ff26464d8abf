"""Seed Fig. 14: a box held between the palms, steered from the keyboard (``box_teleop.yaml``).

The skill runs live, as ``wbosc run`` runs it: the engine (:class:`LiveService`, paced to real
time) serves it over a real zenoh session, and ``wbosc teleop --send`` (the real console script,
a separate process) sends a key sequence at a typing rhythm on the engine's clock (so a loaded
machine does not type faster than it simulates). Each key moves the teleoperable marker
``target``; the object tasks follow it. Measured on the plant, every tick:

* position: the box's displacement (the MuJoCo free body) against the marker's displacement
  since the key sequence started. The palms hold the box with a fixed offset between its centre
  and the hands' midpoint (the task's coordinate, Eq 60): its size at the start is reported
  (``grasp_offset_mm``), the tracking error is what changes beyond it;
* orientation: the angle between the box's y axis and the marker's (the hand line, the two
  controllable directions of Eq 62-63);
* squeeze: the tension between the palms from the contact forces MuJoCo applies on the hands;
* dropped: the box more than :data:`DROP_DISTANCE` from the simulated hands' midpoint.
"""

from __future__ import annotations

import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pinocchio as pin

from wbosc.behaviors.headless.plots import save_figure, state_figure
from wbosc.behaviors.headless.recorder import Recorder
from wbosc.behaviors.headless.run import write_outputs
from wbosc.behaviors.live.protocol import new_id
from wbosc.behaviors.live.service import LiveService
from wbosc.behaviors.live.zenoh_session import endpoint, free_port
from wbosc.behaviors.runtime.runner import BehaviorRunner
from wbosc.behaviors.tools.experiments.result import ExperimentResult, Target
from wbosc.behaviors.tools.experiments.skills import SKILLS_DIR
from wbosc.behaviors.tools.plant_probe import Series, frame_pose
from wbosc.primitives.tasks.hand_pair import measured_tension

SKILL = SKILLS_DIR / "box_teleop.yaml"
TELEOP = "teleop"  # the state in which the object follows the marker
MARKER, BOX = "target", "box"
SQUEEZE = "squeeze"  # the tension task (its goal is the desired squeeze)
HANDS = ("right_hand", "left_hand")
#: What an operator types: forward, left, turn, up, back, right, turn back, down (1 cm, 0.05 rad).
KEYS = ("I " * 5 + "J " * 5 + "N " * 4 + "U " * 3 + "K " * 5 + "L " * 5 + "M " * 4 + "O " * 3).split()
KEY_INTERVAL = 0.2  # s of engine time between key presses (`wbosc teleop --interval`)
SETTLE = 1.0  # s after the last key before the run stops
MAX_DURATION = 40.0  # s of simulated time, whatever happens
DROP_DISTANCE = 0.05  # m

SEED_FIGURE = "Fig. 14"
TITLE = "dual-arm object by keyboard"
SEED_RESULT = ("object position and 2D orientation tracked efficiently along keyboard-given trajectories while "
               "the tension is regulated to the desired value (shown, no numbers)")
TARGETS = [
    Target("object_pos_err_rms_mm", "<", 10.0),
    Target("object_ori_err_rms_deg", "<", 3.0),
    Target("tension_err_rms_n", "<", 1.0),
    Target("dropped", "==", False),
    Target("teleop_steps_applied", "==", "teleop_keys_sent"),
    Target("teleop_client_exit", "==", 0),
    Target("fell", "==", False),
]


def _y_axis(quat_wxyz: np.ndarray) -> np.ndarray:
    return pin.Quaternion(*(float(c) for c in quat_wxyz)).normalized().toRotationMatrix()[:, 1]


class _BoxProbe:
    """Per tick in the teleop state: box and marker poses, sensed squeeze, box-hands distance."""

    def __init__(self) -> None:
        self.series = Series()
        self.steps = 0  # marker moves seen (one per applied key)
        self.travel = 0.0  # m the marker moved, summed over the keys
        self.turn = 0.0  # rad its y axis turned, summed over the keys
        self._marker: np.ndarray | None = None
        self._offset = np.zeros(3)  # box - marker, frozen at the first key
        self.grasp_offset = np.nan

    def __call__(self, runner: BehaviorRunner) -> None:
        if runner.current_state != TELEOP:
            return
        plant = runner.plant
        box, box_quat = plant.object_pose(BOX)
        marker, marker_quat = plant.object_pose(MARKER)
        pose = np.concatenate([marker, marker_quat])
        if self._marker is not None and not np.array_equal(pose, self._marker):
            self.steps += 1
            self.travel += float(np.linalg.norm(marker - self._marker[:3]))
            cosine = float(np.clip(_y_axis(marker_quat) @ _y_axis(self._marker[3:]), -1.0, 1.0))
            self.turn += float(np.arccos(cosine))
        self._marker = pose
        if self.steps == 0:  # before the first key: the grasp's own offset between box and marker
            self._offset = box - marker
            self.grasp_offset = float(np.linalg.norm(self._offset))
            return
        right, _ = frame_pose(runner, HANDS[0])
        left, _ = frame_pose(runner, HANDS[1])
        links = [plant.robot.frames[name].body for name in HANDS]
        wrenches = plant.contact_wrenches(links, [right, left])
        tension = measured_tension(right, left, wrenches[0, :3], wrenches[1, :3])
        goal = float(runner.task(SQUEEZE).goal[0])
        cosine = float(np.clip(_y_axis(box_quat) @ _y_axis(marker_quat), -1.0, 1.0))
        self.series.add(
            t=runner.time,
            pos_err=float(np.linalg.norm(box - marker - self._offset)),
            ori_err=float(np.degrees(np.arccos(cosine))),
            tension=tension, tension_goal=goal,
            hold=float(np.linalg.norm(box - 0.5 * (right + left))),
            marker_x=float(marker[0]), marker_y=float(marker[1]), marker_z=float(marker[2]),
            box_x=float(box[0]), box_y=float(box[1]), box_z=float(box[2]),
        )


class _Session:
    """The live engine with the teleop client started once the skill reaches the teleop state."""

    def __init__(self, out: Path, quiet: bool) -> None:
        self.session = f"experiments-{new_id()}"
        self.port = free_port()
        self.service = LiveService(SKILL, listen=[endpoint(self.port)], session=self.session, record=True, out=out)
        self.recorder = Recorder(self.service.runner)
        self.probe = _BoxProbe()
        self.out, self.quiet = out, quiet
        self.client: subprocess.Popen | None = None
        self.client_exit: int | None = None
        self.done_at: float | None = None

    def on_tick(self, runner: BehaviorRunner) -> None:
        if runner.last_command is not None:
            self.recorder.record(runner.last_command)
        self.probe(runner)
        if runner.fallen or runner.failed:
            self.service.stop()
        elif runner.current_state == TELEOP and self.client is None:
            self.client = self._start_client()
        elif self.client is not None and self.client_exit is None and self.client.poll() is not None:
            self.client_exit, self.done_at = self.client.returncode, runner.time
        elif self.done_at is not None and runner.time >= self.done_at + SETTLE:
            self.service.stop()

    def _start_client(self) -> subprocess.Popen:
        """``wbosc teleop --send`` in its own process (the console script's module, this Python)."""
        log = open(self.out / "teleop.log", "w")  # closed with the process
        return subprocess.Popen(
            [sys.executable, "-m", "wbosc.gui.cli", "teleop", "--connect", endpoint(self.port), "--session",
             self.session, "--target", MARKER, "--interval", str(KEY_INTERVAL), "--send", *KEYS],
            stdout=log, stderr=subprocess.STDOUT)

    def run(self) -> float:
        """Serve until the keys are sent and settled (or a fall / the time limit); wall seconds."""
        start = time.perf_counter()
        self.service.open()
        try:
            self.service.run(until=MAX_DURATION, on_tick=self.on_tick)
        finally:
            self.service.close()
            if self.client is not None and self.client.poll() is None:
                self.client.kill()
                self.client.wait(timeout=10)
        return time.perf_counter() - start


def run(out: Path, quiet: bool = True) -> ExperimentResult:
    out.mkdir(parents=True, exist_ok=True)
    live = _Session(out, quiet)
    if not quiet:
        print(f"running {SKILL.name} live (zenoh {endpoint(live.port)}), keys by wbosc teleop --send", file=sys.stderr)
    wall = live.run()
    runner = live.service.runner
    metrics, _ = write_outputs(live.recorder, out, runner.fallen, wall)
    figures = _figures(live, metrics)
    plot = _plot(live, out / "fig14.png") if len(live.probe.series) else None
    summary = (f"{figures['teleop_steps_applied']}/{len(KEYS)} keys over zenoh; box displacement error "
               f"{_fmt(figures['object_pos_err_rms_mm'])} mm rms, "
               f"y axis {_fmt(figures['object_ori_err_rms_deg'])}° rms, "
               f"squeeze {_fmt(figures['tension_err_rms_n'])} N rms from {figures['tension_goal_n']:g} N (sensed); "
               + ("dropped" if figures["dropped"] else "held"))
    return ExperimentResult("fig14", figures, TARGETS, summary, out, [plot] if plot else [])


def _fmt(value: float | None) -> str:
    return "n/a" if value is None else f"{value:.2f}"


def _rms(values: np.ndarray) -> float | None:
    return float(np.sqrt(np.mean(values ** 2))) if values.size else None


def _figures(live: _Session, metrics: dict) -> dict:
    s = live.probe.series
    tension_err = s["tension"] - s["tension_goal"]
    return {
        "object_pos_err_rms_mm": _scaled(_rms(s["pos_err"]), 1e3),
        "object_pos_err_max_mm": float(s["pos_err"].max() * 1e3) if len(s) else None,
        "object_ori_err_rms_deg": _rms(s["ori_err"]),
        "object_ori_err_max_deg": float(s["ori_err"].max()) if len(s) else None,
        "tension_err_rms_n": _rms(tension_err),
        "tension_err_max_n": float(np.abs(tension_err).max()) if len(s) else None,
        "tension_goal_n": float(s["tension_goal"][0]) if len(s) else float("nan"),
        "dropped": bool(len(s) == 0 or s["hold"].max() > DROP_DISTANCE),
        "grasp_offset_mm": live.probe.grasp_offset * 1e3,
        "marker_travel_mm": live.probe.travel * 1e3,
        "marker_turn_deg": float(np.degrees(live.probe.turn)),
        "teleop_keys_sent": len(KEYS),
        "teleop_steps_applied": live.probe.steps,
        "teleop_client_exit": live.client_exit,
        "measured_s": float(s["t"][-1] - s["t"][0]) if len(s) else 0.0,
        "rtf": metrics["rtf"],
        "fell": bool(metrics["fell"]),
    }


def _scaled(value: float | None, factor: float) -> float | None:
    return None if value is None else value * factor


def _plot(live: _Session, path: Path) -> Path:
    s = live.probe.series
    fig, (ax_p, ax_e, ax_t) = state_figure(live.recorder.state_intervals(), 3,
                                           "Fig. 14: box steered by keyboard, measured in MuJoCo")
    t = s["t"]
    for axis, colour in zip("xyz", ("tab:red", "tab:green", "tab:blue")):
        ax_p.plot(t, s[f"marker_{axis}"] - s[f"marker_{axis}"][0], color=colour, lw=0.8, ls="--",
                  label=f"marker {axis}")
        ax_p.plot(t, s[f"box_{axis}"] - s[f"box_{axis}"][0], color=colour, lw=1.5, label=f"box {axis}")
    ax_p.set_ylabel("displacement (m)")
    ax_p.legend(fontsize=7, ncol=3, loc="upper left")
    ax_e.plot(t, s["pos_err"] * 1e3, lw=1, label="position error (mm)")
    ax_e.plot(t, s["ori_err"], lw=1, label="y-axis error (deg)")
    ax_e.set_ylabel("error")
    ax_e.legend(fontsize=7, loc="upper left")
    ax_t.plot(t, s["tension"], lw=1, label="squeeze, sensed")
    ax_t.plot(t, s["tension_goal"], lw=1, ls="--", color="k", label="goal")
    ax_t.set_ylabel("tension (N)")
    ax_t.legend(fontsize=7, loc="upper left")
    return save_figure(fig, path)
