"""Tick cost of wbosc against TSID on the same G1 task set, both measured by one command.

Not part of the test suite: a tool that anyone can run to check the ratio on their machine::

    .venv/bin/python -m wbosc.behaviors.tools.tsid_compare --tsid-python /path/to/tsid-venv/bin/python

Method. TSID 1.7.1 needs Pinocchio 3.4 while wbosc runs on Pinocchio 4, so they cannot share a
Python process: TSID lives in its own virtual environment (``behaviors/tools/BENCHMARK.md``, "Comparing with TSID"). This
script (run with wbosc's interpreter) starts both sides as worker processes and runs them in
lockstep: they take turns running ``--batch`` ticks each (TSID, wbosc, wbosc, TSID, ...), each
continuing its own run of the scenario, until both have run ``--duration`` simulated seconds. The
two sides of a pair of turns ran within a few tens of milliseconds of each other, under the same
load, so the ratio of their batch medians is measured under the same conditions; the reported
ratio is the median of these paired ratios (with their quartiles), the reported tick medians and
p99s are over every tick of each side. On a shared machine, whose speed moves by 2x from one
second to the next, separate runs of each side (ABBA) gave ratios that moved by ±20 % between
runs of the same code.

* wbosc side: the scenario of ``wbosc bench`` (CoM sway, pelvis orientation, right-hand reach, gaze
  and the residual posture on two flat feet, internal forces, estimates, physics by MuJoCo), its
  tick timed as the bench times it: state read to torques.
* TSID side (this same file run with ``--side tsid`` by the TSID interpreter, importing only
  Pinocchio and TSID): the same URDF, armature, named frames and sole rectangles (sent as JSON by
  the wbosc side, read from wbosc's robot description), two ``Contact6d`` soles, CoM, pelvis
  orientation, right-hand position, the head's two gaze rotations (an SE3 task masked to two
  angular rows: TSID has no gaze task), joint posture and actuation bounds, all at wbosc's bench
  gains, one HQP level (TSID weighs its tasks; it has no strict priorities), solved by
  ``SolverHQuadProgFast``. The same CoM and hand trajectories are tracked. A tick is the state
  read + ``computeProblemData`` + ``solve`` + ``getActuatorForces``, timed like wbosc's tick (goal
  updates outside). This side imports neither wbosc nor anything outside the standard library,
  NumPy, Pinocchio, TSID and MuJoCo.
* Both sides control the same simulated robot: the wbosc side saves its MuJoCo plant
  (``MujocoPlant.export_model``: the compiled ``.mjb`` and where each joint lives in it) and the
  TSID side loads it with its own MuJoCo (the same version in both environments), reads its state
  from it and steps it with its torques, so both sides run their ticks between physics steps.
  ``--tsid-integrates`` gives the earlier method instead: the TSID side advances its state by
  integrating its own accelerations, no physics.

TSID crashes if the Python objects of its contacts are garbage collected while the formulation
uses them: the TSID side keeps references to every task and contact for the whole run.
"""  # noqa: E501 (docstring: rewrapping would change its text)

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from typing import Any

KP_COM = KP_PELVIS = KP_HAND = 400.0  # the bench's gains (behaviors/tools/bench.py)
KP_GAZE = 100.0
FIXED_WORK_SAMPLES = 5000  # timings of fixed work after the run, for the machine's own p99 / median
KP_POSTURE = 50.0
#: TSID weighs the tasks of one level; weights a decade apart stand in for wbosc's priorities.
WEIGHTS = {"com": 1000.0, "pelvis": 100.0, "hand": 10.0, "gaze": 1.0, "posture": 1e-2}


# -- TSID side (runs under the TSID interpreter: Pinocchio 3 and TSID only) ---------------------
def tsid_ticker(spec: dict) -> tuple[Callable[[], tuple[float, float]], float]:
    """The TSID side's tick (it returns its time in µs and the CoM error after the step) and the
    time step; built from ``spec`` (``tsid_spec``)."""
    import numpy as np
    import pinocchio as pin
    from tsid import tsid_pywrap as tsid

    model = pin.buildModelFromUrdf(spec["urdf"], pin.JointModelFreeFlyer())
    model.armature[6:] = spec["armature"]
    for name, frame in spec["frames"].items():
        if model.existFrame(name):
            continue
        parent = model.frames[model.getFrameId(frame["body"])]
        placement = pin.SE3(np.array(frame["rotation"]), np.array(frame["position"]))
        model.addFrame(pin.Frame(name, parent.parentJoint, parent.placement * placement, pin.FrameType.OP_FRAME))
    robot = tsid.RobotWrapper(model, tsid.FLOATING_BASE_SYSTEM, False)
    q = np.array(spec["q0"])
    v = np.zeros(robot.nv)
    simulation = spec.get("mujoco")
    if simulation is not None:
        import mujoco

        if list(model.names)[2:] != simulation["joint_names"]:
            raise RuntimeError("TSID's joint order differs from the plant's")
        sim_model = mujoco.MjModel.from_binary_path(simulation["model"])
        sim_data = mujoco.MjData(sim_model)
        qpos_index, qvel_index, ctrl_index = (np.array(simulation[key]) for key in ("qpos_index", "qvel_index",
                                                                                      "ctrl_index"))
        sim_data.qpos[:3] = q[:3]
        sim_data.qpos[3:7] = (q[6], q[3], q[4], q[5])  # Pinocchio [x y z w] -> MuJoCo [w x y z]
        sim_data.qpos[qpos_index] = q[7:]
        mujoco.mj_forward(sim_model, sim_data)

    def sense():
        """Pinocchio (q, v) of the simulated robot (MuJoCo's free-joint linear velocity is in world axes)."""
        qpos, qvel = sim_data.qpos, sim_data.qvel
        w, x, y, z = qpos[3:7]
        sensed_q, sensed_v = np.empty(robot.nq), np.empty(robot.nv)
        sensed_q[:3], sensed_q[3:7], sensed_q[7:] = qpos[:3], (x, y, z, w), qpos[qpos_index]
        sensed_v[:3] = pin.Quaternion(w, x, y, z).toRotationMatrix().T @ qvel[:3]
        sensed_v[3:6], sensed_v[6:] = qvel[3:6], qvel[qvel_index]
        return sensed_q, sensed_v
    formulation = tsid.InverseDynamicsFormulationAccForce("tsid", robot, False)
    formulation.computeProblemData(0.0, q, v)
    data = formulation.data()
    keep_alive = []  # TSID holds raw pointers to these: they must outlive the formulation's use

    def gains(task, kp):
        task.setKp(kp * np.ones(task.dim))
        task.setKd(2.0 * np.sqrt(kp) * np.ones(task.dim))
        keep_alive.append(task)
        return task

    for contact in spec["contacts"]:
        half_x, half_y = contact["half_size"]
        points = np.array([[-half_x, -half_x, half_x, half_x], [-half_y, half_y, -half_y, half_y], [0.0] * 4])
        rigid = tsid.Contact6d(contact["name"], robot, contact["frame"], points, np.array([0.0, 0.0, 1.0]),
                               spec["friction"], 1.0, 1000.0)
        rigid.setKp(10.0 * np.ones(6))
        rigid.setKd(2.0 * np.sqrt(10.0) * np.ones(6))
        rigid.setReference(robot.framePosition(data, robot.model().getFrameId(contact["frame"])))
        formulation.addRigidContact(rigid, 1e-5)
        keep_alive.append(rigid)

    com = gains(tsid.TaskComEquality("com", robot), KP_COM)
    formulation.addMotionTask(com, WEIGHTS["com"], 1, 0.0)
    se3 = {}
    for name, frame, mask, kp in (("pelvis", "pelvis", [0, 0, 0, 1, 1, 1], KP_PELVIS),
                                  ("hand", "right_hand", [1, 1, 1, 0, 0, 0], KP_HAND),
                                  ("gaze", "head", [0, 0, 0, 0, 1, 1], KP_GAZE)):
        task = gains(tsid.TaskSE3Equality(name, robot, frame), kp)
        task.setMask(np.array(mask, dtype=float))
        task.useLocalFrame(False)
        formulation.addMotionTask(task, WEIGHTS[name], 1, 0.0)
        se3[name] = (task, robot.model().getFrameId(frame))
    posture = gains(tsid.TaskJointPosture("posture", robot), KP_POSTURE)
    formulation.addMotionTask(posture, WEIGHTS["posture"], 1, 0.0)
    bounds = tsid.TaskActuationBounds("torque_bounds", robot)
    limits = np.array(spec["effort_limits"])
    bounds.setBounds(-limits, limits)
    formulation.addActuationTask(bounds, 1.0, 0, 0.0)
    keep_alive.append(bounds)

    def sample(position, velocity=None, acceleration=None):
        trajectory = tsid.TrajectorySample(len(position))
        trajectory.value(np.asarray(position, dtype=float))
        trajectory.derivative(np.zeros(len(position)) if velocity is None else np.asarray(velocity, dtype=float))
        trajectory.second_derivative(np.zeros(len(position)) if acceleration is None
                                     else np.asarray(acceleration, dtype=float))
        return trajectory

    se3_references = {}
    for name, (task, frame_id) in se3.items():
        placement = robot.framePosition(data, frame_id)
        reference = tsid.TrajectorySample(12, 6)
        reference.value(np.concatenate([placement.translation, placement.rotation.reshape(-1, order="F")]))
        reference.derivative(np.zeros(6))
        reference.second_derivative(np.zeros(6))
        task.setReference(reference)
        se3_references[name] = (reference, placement.translation.copy())
    posture.setReference(sample(np.array(spec["home"])))
    com_start = robot.com(data).copy()
    feet = np.mean([robot.framePosition(data, robot.model().getFrameId(c["frame"])).translation
                    for c in spec["contacts"]], axis=0)
    com_centre = np.array([feet[0], feet[1], com_start[2] - spec["lowering"]])
    hand_reference, hand_start = se3_references["hand"]
    hand_target = hand_start + np.array(spec["reach"])
    solver = tsid.SolverHQuadProgFast("qp")
    solver.resize(formulation.nVar, formulation.nEq, formulation.nIn)
    keep_alive.append(solver)

    dt = spec["dt"]
    check_data = model.createData()
    amplitude, frequency = spec["sway_amplitude"], spec["sway_frequency"]
    # the closure holds ``keep_alive``: TSID's objects must outlive this function (module docstring)
    state: dict[str, Any] = {"i": 0, "q": q, "v": v, "keep_alive": keep_alive}

    def tick() -> tuple[float, float]:
        i, q, v = state["i"], state["q"], state["v"]
        t = i * dt
        ramp = min(t / 2.0, 1.0)  # the bench's 2 s ramp and fade-in, 3 s hand ramp
        phase = 2.0 * np.pi * frequency * t
        sway = ramp * amplitude * np.array([0.0, np.sin(phase), 0.0])
        com_goal = com_start + ramp * (com_centre - com_start) + sway
        com.setReference(sample(com_goal))
        hand = hand_start + min(t / 3.0, 1.0) * (hand_target - hand_start)
        hand_reference.value(np.concatenate([hand, np.eye(3).reshape(-1)]))
        se3["hand"][0].setReference(hand_reference)
        start = time.perf_counter()
        if simulation is not None:
            q, v = sense()
        problem = formulation.computeProblemData(t, q, v)
        solution = solver.solve(problem)
        tau = formulation.getActuatorForces(solution)
        elapsed = (time.perf_counter() - start) * 1e6
        if solution.status != 0 or not np.all(np.isfinite(tau)):
            raise RuntimeError(f"TSID failed at t = {t:.3f} s (status {solution.status})")
        if simulation is not None:
            sim_data.ctrl[ctrl_index] = tau
            mujoco.mj_step(sim_model, sim_data)
            q, _ = sense()
        else:
            dv = formulation.getAccelerations(solution)
            v = v + dt * dv
            q = pin.integrate(robot.model(), q, dt * v)
        state["i"], state["q"], state["v"] = i + 1, q, v
        # (formulation.data() is a copy taken at the start: measure with a Data of our own)
        return elapsed, float(np.linalg.norm(pin.centerOfMass(model, check_data, q) - com_goal))

    return tick, dt


def serve_batches(tick: Callable[[], tuple[float, float]], dt: float) -> None:
    """A side's worker loop: print ``ready``, then for each number of ticks read from stdin run
    that many and print their median (µs) as JSON; at the end of stdin print the whole run's tick
    median, p99 (as ``wbosc bench`` computes them) and the largest CoM error after 0.5 s. NumPy and
    the standard library only: both sides run it."""
    import numpy as np

    print("ready", flush=True)
    times: list[float] = []
    errors: list[float] = []
    for line in sys.stdin:
        batch = []
        for _ in range(int(line)):
            elapsed, error = tick()
            batch.append(elapsed)
            errors.append(error)
        times.extend(batch)
        print(json.dumps({"tick_us_median": float(np.median(batch))}), flush=True)
    settled = errors[int(round(0.5 / dt)):] or [float("nan")]
    print(json.dumps({"tick_us_median": float(np.median(times)), "tick_us_p99": float(np.percentile(times, 99)),
                      "com_err_max_mm": max(settled) * 1e3, "ticks": len(times)}), flush=True)


# -- wbosc side ---------------------------------------------------------------------------------
def tsid_spec(duration: float, simulation_file: str | None) -> dict:
    """What the TSID side needs to build the same robot and task set, from wbosc's description;
    with ``simulation_file``, the plant is saved there for the TSID side to step."""
    import numpy as np

    from wbosc.behaviors.tools import bench
    from wbosc.controller.plant import simulated_plant
    from wbosc.controller.robot_description import load_robot
    from wbosc.controller.robot_model import RobotModel

    description = load_robot("g1")
    plant = simulated_plant(description)
    plant.reset()
    q0, _ = plant.state()
    robot = RobotModel(description)
    frames = {name: {"body": f.body, "position": list(map(float, f.position)),
                     "rotation": np.asarray(f.rotation).tolist()}
              for name, f in description.frames.items()}
    contacts = []
    for name in ("left_foot", "right_foot"):
        contact = description.contacts[name]
        frame = f"contact:{name}"
        frames[frame] = {"body": contact.body, "position": list(map(float, contact.center)),
                         "rotation": np.eye(3).tolist()}
        contacts.append({"name": name, "frame": frame, "half_size": (0.5 * np.asarray(contact.size)).tolist()})
    return {
        "urdf": str(description.urdf_path), "armature": description.armature, "frames": frames,
        "contacts": contacts, "friction": description.friction_coefficient, "q0": q0.tolist(),
        "home": robot.home_joint_positions().tolist(), "effort_limits": robot.effort_limits.tolist(),
        "dt": plant.timestep, "duration": duration, "lowering": bench.LOWERING, "reach": bench.REACH_OFFSET.tolist(),
        "sway_amplitude": bench.SWAY_AMPLITUDE, "sway_frequency": bench.SWAY_FREQUENCY,
        "mujoco": None if simulation_file is None else {"model": simulation_file,
                                                         **plant.export_model(simulation_file)},  # type: ignore[attr-defined]  # the simulated plant (MujocoPlant) has export_model
    }


def wbosc_ticker() -> tuple[Callable[[], tuple[float, float]], float]:
    """The wbosc side's tick, ``wbosc bench``'s: goals sampled, then one servo tick (timed state
    read to torques) and a MuJoCo step; returns its time and the CoM error."""

    from wbosc.behaviors.tools import bench

    scenario = bench.build_scenario()
    loop, com = scenario.loop, scenario.com
    scenario.start()

    def tick() -> tuple[float, float]:
        scenario.tick()
        if loop.plant.fallen():
            raise RuntimeError(f"wbosc fell at t = {loop.time:.3f} s")
        return loop.last_timing.control_us, com.error_norm

    return tick, loop.plant.timestep


class _Worker:
    """One side's worker process, driven a batch at a time (``serve_batches``)."""

    def __init__(self, name: str, command: list[str], first_line: str | None, log: str) -> None:
        self.name, self.log = name, log
        with open(log, "w") as stderr:
            self.process = subprocess.Popen(command, stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=stderr,
                                            text=True)
        if first_line is not None:
            self._write(first_line)
        if self._read() != "ready":
            raise self._failure()

    def run(self, ticks: int) -> float:
        self._write(str(ticks))
        return json.loads(self._read())["tick_us_median"]

    def finish(self) -> dict:
        self.process.stdin.close()  # type: ignore[union-attr]  # Popen with stdin=PIPE, stdout=PIPE
        summary = json.loads(self._read())
        self.process.wait()
        return summary

    def _write(self, line: str) -> None:
        try:
            self.process.stdin.write(line + "\n")  # type: ignore[union-attr]  # Popen with stdin=PIPE, stdout=PIPE
            self.process.stdin.flush()  # type: ignore[union-attr]  # Popen with stdin=PIPE, stdout=PIPE
        except BrokenPipeError:
            raise self._failure() from None

    def _read(self) -> str:
        line = self.process.stdout.readline().strip()  # type: ignore[union-attr]  # Popen with stdin=PIPE, stdout=PIPE
        if not line:
            raise self._failure()
        return line

    def _failure(self) -> RuntimeError:
        self.process.kill()
        with open(self.log) as stderr:
            return RuntimeError(f"the {self.name} side failed:\n{stderr.read()[-2000:]}")


def compare(tsid_python: str, duration: float, batch: int, tsid_physics: bool = True) -> dict:
    """Both sides in lockstep (module docstring): ``duration`` simulated seconds each, in turns
    of ``batch`` ticks."""
    with tempfile.TemporaryDirectory() as folder:
        spec = tsid_spec(duration, f"{folder}/plant.mjb" if tsid_physics else None)
        workers = {
            "tsid": _Worker("TSID", [tsid_python, __file__, "--side", "tsid"], json.dumps(spec), f"{folder}/tsid.log"),
            "wbosc": _Worker("wbosc", [sys.executable, __file__, "--side", "wbosc"], None, f"{folder}/wbosc.log"),
        }
        steps = int(round(duration / spec["dt"]))
        batches: dict[str, list[float]] = {"tsid": [], "wbosc": []}
        order = ["tsid", "wbosc"]
        for index, first in enumerate(range(0, steps, batch)):
            count = min(batch, steps - first)
            for side in order if index % 2 == 0 else order[::-1]:  # ABBA, batch by batch
                batches[side].append(workers[side].run(count))
        summaries = {side: worker.finish() for side, worker in workers.items()}
    # what the machine alone does to work as long as wbosc's median tick, timed after both sides
    from wbosc.behaviors.tools.fixed_work import fixed_work_summary

    fixed = fixed_work_summary(summaries["wbosc"]["tick_us_median"], FIXED_WORK_SAMPLES)
    ratios = [w / t for w, t in zip(batches["wbosc"], batches["tsid"])]
    quartiles = statistics.quantiles(ratios, n=4) if len(ratios) > 1 else [ratios[0]] * 3
    return {"tsid_us_median": summaries["tsid"]["tick_us_median"],
            "wbosc_us_median": summaries["wbosc"]["tick_us_median"],
            "ratio": statistics.median(ratios), "ratio_quartiles": [quartiles[0], quartiles[2]],
            "batches": len(ratios), "batch_ticks": batch,
            "tsid_p99": summaries["tsid"]["tick_us_p99"], "wbosc_p99": summaries["wbosc"]["tick_us_p99"],
            "tsid_com_err_max_mm": summaries["tsid"]["com_err_max_mm"],
            "wbosc_com_err_max_mm": summaries["wbosc"]["com_err_max_mm"], **fixed}



def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--tsid-python", help="Python interpreter of an environment with TSID 1.7.1 installed")
    parser.add_argument("--duration", type=float, default=3.0, help="simulated seconds per side (default 3)")
    parser.add_argument("--batch", type=int, default=100, help="ticks per turn (default 100)")
    parser.add_argument("--json", action="store_true", help="print the summary as one JSON object")
    parser.add_argument("--tsid-integrates", action="store_true",
                        help="the TSID side integrates its own accelerations instead of stepping the MuJoCo plant")
    parser.add_argument("--side", choices=["tsid", "wbosc"], help=argparse.SUPPRESS)  # internal: a worker
    args = parser.parse_args(argv)
    if args.side is not None:
        serve_batches(*(tsid_ticker(json.loads(sys.stdin.readline())) if args.side == "tsid" else wbosc_ticker()))
        return 0
    if not args.tsid_python:
        parser.error("--tsid-python is required (see 'Comparing with TSID' in behaviors/tools/BENCHMARK.md)")
    if args.batch < 1 or args.duration <= 0:
        parser.error("--batch must be at least 1 and --duration positive")
    summary = compare(args.tsid_python, args.duration, args.batch, not args.tsid_integrates)
    if args.json:
        print(json.dumps(summary))
    else:
        print(f"TSID  tick median {summary['tsid_us_median']:7.1f} µs (p99 {summary['tsid_p99']:.1f})")
        print(f"wbosc tick median {summary['wbosc_us_median']:7.1f} µs (p99 {summary['wbosc_p99']:.1f})")
        print(f"p99 / median: TSID {summary['tsid_p99'] / summary['tsid_us_median']:.2f}, "
              f"wbosc {summary['wbosc_p99'] / summary['wbosc_us_median']:.2f}, fixed work as long as "
              f"wbosc's median tick {summary['fixed_work_p99_ratio']:.2f}")
        print(f"CoM error max after 0.5 s: TSID {summary['tsid_com_err_max_mm']:.2f} mm, "
              f"wbosc {summary['wbosc_com_err_max_mm']:.2f} mm")
        low, high = summary["ratio_quartiles"]
        print(f"ratio wbosc / TSID: {summary['ratio']:.2f} (median of {summary['batches']} paired batches of "
              f"{summary['batch_ticks']} ticks; quartiles {low:.2f}-{high:.2f})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
