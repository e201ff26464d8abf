"""Tick cost of wbosc against TSID on the same G1 task set, both measured by one command.

Not part of the test suite: a tool that anyone can run to check the ratio on their machine::

    .venv/bin/python -m wbosc.behaviors.tsid_compare --tsid-python /path/to/tsid-venv/bin/python

Method. TSID 1.7.1 needs Pinocchio 3.4 while wbosc runs on Pinocchio 4, so they cannot share a
Python process: TSID lives in its own virtual environment (README, "Comparing with TSID"). This
script (run with wbosc's interpreter) alternates the two sides as subprocesses, ``--rounds``
times, in the order TSID, wbosc, wbosc, TSID, TSID, ... (ABBA, so that a slow drift in the
machine's load affects both equally), and prints each run's tick median and p99, the median of
the medians of each side, and the ratio wbosc / TSID of those medians. On a shared machine, the
per-round ratios show how much the load moved while it ran.

* wbosc side: ``wbosc bench --json`` (CoM sway, pelvis orientation, right-hand reach, gaze and the
  residual posture on two flat feet, internal forces, estimates, physics by MuJoCo); its
  ``tick_us_median`` is state read to torques.
* TSID side (this same file run with ``--side tsid`` by the TSID interpreter, importing only
  Pinocchio and TSID): the same URDF, armature, named frames and sole rectangles (sent as JSON by
  the wbosc side, read from wbosc's robot description), two ``Contact6d`` soles, CoM, pelvis
  orientation, right-hand position, the head's two gaze rotations (an SE3 task masked to two
  angular rows: TSID has no gaze task), joint posture and actuation bounds, all at wbosc's bench
  gains, one HQP level (TSID weighs its tasks; it has no strict priorities), solved by
  ``SolverHQuadProgFast``. The same CoM and hand trajectories are tracked. A tick is the state
  read + ``computeProblemData`` + ``solve`` + ``getActuatorForces``, timed like wbosc's tick (goal
  updates outside).
* Both sides control the same simulated robot: the wbosc side saves its MuJoCo plant
  (``MujocoPlant.export_model``: the compiled ``.mjb`` and where each joint lives in it) and the
  TSID side loads it with its own MuJoCo (the same version in both environments), reads its state
  from it and steps it with its torques. Stepping physics between ticks costs a controller its warm
  caches (measured on wbosc: a control tick in sequence with MuJoCo steps is 1.6x its warm
  repetition), so both sides pay it. ``--tsid-integrates`` gives the earlier method instead: the
  TSID side advances its state by integrating its own accelerations, no physics (warm caches: a
  bias in TSID's favour).

TSID crashes if the Python objects of its contacts are garbage collected while the formulation
uses them: the TSID side keeps references to every task and contact for the whole run.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
import time

KP_COM = KP_PELVIS = KP_HAND = 400.0  # the bench's gains (behaviors/bench.py)
KP_GAZE = 100.0
KP_POSTURE = 50.0
#: TSID weighs the tasks of one level; weights a decade apart stand in for wbosc's priorities.
WEIGHTS = {"com": 1000.0, "pelvis": 100.0, "hand": 10.0, "gaze": 1.0, "posture": 1e-2}


# -- TSID side (runs under the TSID interpreter: Pinocchio 3 and TSID only) ---------------------
def run_tsid(spec: dict) -> dict:
    import numpy as np  # noqa: PLC0415 (this side runs in TSID's environment)
    import pinocchio as pin  # noqa: PLC0415
    from tsid import tsid_pywrap as tsid  # noqa: PLC0415 (the 1.7.1 wheel's module path)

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
        import mujoco  # noqa: PLC0415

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
        trajectory.second_derivative(np.zeros(len(position)) if acceleration is None else np.asarray(acceleration, dtype=float))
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
    steps = int(round(spec["duration"] / dt))
    ticks = np.empty(steps)
    com_errors = np.zeros(steps)
    check_data = model.createData()
    amplitude, frequency = spec["sway_amplitude"], spec["sway_frequency"]
    for i in range(steps):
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
        ticks[i] = (time.perf_counter() - start) * 1e6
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
        # (formulation.data() is a copy taken at the start: measure with a Data of our own)
        com_errors[i] = np.linalg.norm(pin.centerOfMass(model, check_data, q) - com_goal)
    return {"tick_us_median": float(np.median(ticks)), "tick_us_p99": float(np.percentile(ticks, 99)),
            "com_err_max_mm": float(com_errors[int(0.5 / dt):].max() * 1e3), "ticks": steps}


# -- wbosc side ---------------------------------------------------------------------------------
def tsid_spec(duration: float, simulation_file: str | None) -> dict:
    """What the TSID side needs to build the same robot and task set, from wbosc's description;
    with ``simulation_file``, the plant is saved there for the TSID side to step."""
    import numpy as np  # noqa: PLC0415 (keeps the TSID side free of wbosc's imports)

    from wbosc.behaviors import bench  # noqa: PLC0415
    from wbosc.controller.robot_description import load_robot  # noqa: PLC0415
    from wbosc.controller.robot_model import RobotModel  # noqa: PLC0415
    from wbosc.controller.plant import simulated_plant  # noqa: PLC0415

    description = load_robot("g1")
    plant = simulated_plant(description)
    plant.reset()
    q0, _ = plant.state()
    robot = RobotModel(description)
    frames = {name: {"body": f.body, "position": list(map(float, f.position)), "rotation": np.asarray(f.rotation).tolist()}
              for name, f in description.frames.items()}
    contacts = []
    for name in ("left_foot", "right_foot"):
        contact = description.contacts[name]
        frame = f"contact:{name}"
        frames[frame] = {"body": contact.body, "position": list(map(float, contact.center)), "rotation": np.eye(3).tolist()}
        contacts.append({"name": name, "frame": frame, "half_size": (0.5 * np.asarray(contact.size)).tolist()})
    return {
        "urdf": str(description.urdf_path), "armature": description.armature, "frames": frames,
        "contacts": contacts, "friction": description.friction_coefficient, "q0": q0.tolist(),
        "home": robot.home_joint_positions().tolist(), "effort_limits": robot.effort_limits.tolist(),
        "dt": plant.timestep, "duration": duration, "lowering": bench.LOWERING, "reach": bench.REACH_OFFSET.tolist(),
        "sway_amplitude": bench.SWAY_AMPLITUDE, "sway_frequency": bench.SWAY_FREQUENCY,
        "mujoco": None if simulation_file is None else {"model": simulation_file,
                                                         **plant.export_model(simulation_file)},  # type: ignore[attr-defined]
    }


def run_side(command: list[str], stdin: str | None = None) -> dict:
    done = subprocess.run(command, input=stdin, capture_output=True, text=True, check=False)
    if done.returncode != 0 and not done.stdout.strip().startswith("{"):
        raise RuntimeError(f"{' '.join(command[:3])} failed:\n{done.stderr[-2000:]}")
    return json.loads(done.stdout.strip().splitlines()[-1])


def compare(tsid_python: str, rounds: int, duration: float, tsid_physics: bool = True) -> dict:
    with tempfile.TemporaryDirectory() as folder:
        spec = json.dumps(tsid_spec(duration, f"{folder}/plant.mjb" if tsid_physics else None))
        return _alternate(tsid_python, rounds, duration, spec)


def _alternate(tsid_python: str, rounds: int, duration: float, spec: str) -> dict:
    tsid_command = [tsid_python, __file__, "--side", "tsid"]
    wbosc_command = [sys.executable, "-m", "wbosc.gui.cli", "bench", "--json", "--duration", str(duration)]
    runs: dict[str, list[dict]] = {"tsid": [], "wbosc": []}
    order = ["tsid", "wbosc"]
    for index in range(rounds):
        for side in order if index % 2 == 0 else order[::-1]:  # ABBA
            result = run_side(tsid_command, spec) if side == "tsid" else run_side(wbosc_command)
            runs[side].append(result)
            print(f"round {index + 1} {side:5s}: tick median {result['tick_us_median']:7.1f} µs, "
                  f"p99 {result['tick_us_p99']:7.1f} µs", flush=True)
    tsid_median = statistics.median(r["tick_us_median"] for r in runs["tsid"])
    wbosc_median = statistics.median(r["tick_us_median"] for r in runs["wbosc"])
    ratios = [w["tick_us_median"] / t["tick_us_median"] for w, t in zip(runs["wbosc"], runs["tsid"])]
    return {"tsid_us_median": tsid_median, "wbosc_us_median": wbosc_median, "ratio": wbosc_median / tsid_median,
            "round_ratios": ratios,
            "tsid_p99_median": statistics.median(r["tick_us_p99"] for r in runs["tsid"]),
            "wbosc_p99_median": statistics.median(r["tick_us_p99"] for r in runs["wbosc"]),
            "tsid_com_err_max_mm": statistics.median(r["com_err_max_mm"] for r in runs["tsid"]),
            "wbosc_com_err_max_mm": statistics.median(r["com_err_max_mm"] for r in runs["wbosc"])}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--tsid-python", help="Python interpreter of an environment with TSID 1.7.1 installed")
    parser.add_argument("--rounds", type=int, default=4, help="alternated runs per side (default 4)")
    parser.add_argument("--duration", type=float, default=3.0, help="simulated seconds per run (default 3)")
    parser.add_argument("--json", action="store_true", help="print the summary as one JSON object")
    parser.add_argument("--tsid-integrates", action="store_true",
                        help="the TSID side integrates its own accelerations instead of stepping the MuJoCo plant")
    parser.add_argument("--side", choices=["tsid"], help=argparse.SUPPRESS)  # internal: the TSID subprocess
    args = parser.parse_args(argv)
    if args.side == "tsid":
        print(json.dumps(run_tsid(json.loads(sys.stdin.read()))))
        return 0
    if not args.tsid_python:
        parser.error("--tsid-python is required (see the README section 'Comparing with TSID')")
    summary = compare(args.tsid_python, args.rounds, args.duration, not args.tsid_integrates)
    if args.json:
        print(json.dumps(summary))
    else:
        print(f"TSID  tick median (median of {args.rounds} runs): {summary['tsid_us_median']:.1f} µs "
              f"(p99 {summary['tsid_p99_median']:.1f})")
        print(f"wbosc tick median (median of {args.rounds} runs): {summary['wbosc_us_median']:.1f} µs "
              f"(p99 {summary['wbosc_p99_median']:.1f})")
        print(f"CoM error max after 0.5 s: TSID {summary['tsid_com_err_max_mm']:.2f} mm, "
              f"wbosc {summary['wbosc_com_err_max_mm']:.2f} mm")
        print(f"ratio wbosc / TSID: {summary['ratio']:.2f} (per round: "
              + ", ".join(f"{r:.2f}" for r in summary["round_ratios"]) + ")")
    return 0


if __name__ == "__main__":
    sys.exit(main())
