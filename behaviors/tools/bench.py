"""`wbosc bench`: the standard benchmark scenario, timed, on real MuJoCo physics.

Scenario (10 s of simulated time by default): both feet in flat contact; CoM swaying ±3 cm
laterally at 0.3 Hz while lowering 2 cm; pelvis upright; right hand reaching 20 cm forward and
10 cm up; gaze at the hand target; residual posture at home. Every tick computes the full stack
(contact space, all levels, posture, internal forces, estimates) — nothing is skipped.

Reported: ``fell``, ``com_err_max_mm``, ``hand_err_final_mm``, ``tick_us_median``/``p99`` (state read
to torques) and its breakdown, medians over the same ticks: ``model_us`` (Pinocchio kinematics,
dynamics and frame Jacobians), ``tasks_us`` (task errors, Jacobians, references), ``engine_us``
(contact space, recursion, internal forces, estimates) and ``other_us`` (the rest of the tick: state
read, sensing); ``compile_s`` (the JIT warm-up — numba compiling or loading its cached kernels —
done by one untimed control tick before the run) and ``rtf`` (simulated seconds per wall second,
physics and control together, warm-up excluded).
``tick_p99_ratio`` is p99 / median; ``fixed_work_p99_ratio`` is the same ratio of fixed work as long
as the median tick, timed right after the ticks (:mod:`~wbosc.behaviors.tools.fixed_work`): what this
machine alone does to work of that length, for the tick's ratio to be read against.

Multi-rate (``--model-rate HZ``): the dynamic model and operators are updated at HZ, the servo runs
at 1 kHz with the latest operators and fresh task errors (``ServoLoop``). Then also reported:
``model_tick_us_median`` and ``servo_tick_us_median`` (ticks with and without a model update) and,
from a single-rate run of the same scenario, ``single_rate_tick_us_median``,
``single_rate_com_err_max_mm`` and ``single_rate_hand_err_final_mm``: the tracking cost of the
slower model.
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass

import numpy as np

from wbosc.behaviors.runtime.collector import freeze_setup_objects
from wbosc.behaviors.tools.fixed_work import fixed_work_summary
from wbosc.controller.plant import simulated_plant
from wbosc.controller.robot_description import load_robot
from wbosc.primitives.action_primitive import ActionPrimitive
from wbosc.primitives.kernel_warm_up import warm_up_kernels
from wbosc.primitives.servo import ServoLoop
from wbosc.primitives.tasks.com_task import CoMTask
from wbosc.primitives.tasks.gaze_task import GazeTask
from wbosc.primitives.tasks.orientation_task import OrientationTask
from wbosc.primitives.tasks.position_task import PositionTask
from wbosc.primitives.tasks.posture_task import PostureTask
from wbosc.primitives.trajectories import FadeIn, Ramp, Sinusoid, Sum

SWAY_AMPLITUDE = 0.03
SWAY_FREQUENCY = 0.3
LOWERING = 0.02
REACH_OFFSET = np.array([0.20, 0.0, 0.10])
SETTLE_S = 0.5
MAX_FIXED_WORK_SAMPLES = 5000  # timings of fixed work after the run (~0.75 s at 150 µs)


@dataclass
class BenchScenario:
    loop: ServoLoop
    primitive: ActionPrimitive
    com: CoMTask
    hand: PositionTask
    com_trajectory: Sum
    hand_target: np.ndarray
    hand_trajectory: Ramp

    def start(self) -> float:
        """Aim the gaze at the hand target, then ``warm_up``; returns the warm-up's seconds."""
        self.primitive.task("gaze").set_goal(self.hand_target)
        return warm_up(self.loop, self.primitive)

    def tick(self) -> None:
        """One tick of the scenario: the CoM and hand goals (with their velocity and acceleration)
        sampled at the loop's time, then a servo tick and a physics step."""
        t = self.loop.time
        self.com.set_goal_vector(*self.com_trajectory.sample(t))
        self.hand.set_goal_vector(*self.hand_trajectory.sample(t))
        self.loop.tick(self.primitive)


def build_scenario(regulate_internal_forces: bool = True, model_rate: float | None = None,
                   robot_name: str = "g1") -> BenchScenario:
    """The scenario on ``robot_name`` (a shipped robot or a description file), which must name
    the frames ``pelvis``, ``right_hand`` and ``head`` and the contacts ``left_foot``, ``right_foot``."""
    plant = simulated_plant(load_robot(robot_name))
    plant.reset()
    loop = ServoLoop(plant, model_rate=model_rate)
    loop.controller.regulate_internal_forces = regulate_internal_forces
    robot = loop.robot
    com = CoMTask("com", kp=400.0)
    pelvis = OrientationTask("pelvis", frame="pelvis", kp=400.0)
    hand = PositionTask("right_hand", frame="right_hand", kp=400.0)
    gaze = GazeTask("gaze", frame="head", axis=robot.robot.gaze_axis, kp=100.0, max_velocity=1.0)
    posture = PostureTask("posture", robot, kp=50.0)
    primitive = ActionPrimitive(
        "bench", ["left_foot", "right_foot"], [[com], [pelvis], [hand], [gaze]], posture
    )
    loop.hold_all(primitive)
    posture.set_goal(robot.home_joint_positions())
    feet = np.mean([robot.frame_placement(f"contact:{c}").translation for c in ("left_foot", "right_foot")], axis=0)
    start = robot.com().copy()
    centre = np.array([feet[0], feet[1], start[2]])
    com_trajectory = Sum((
        Ramp(start, centre - np.array([0.0, 0.0, LOWERING]), 2.0),
        FadeIn(Sinusoid(np.zeros(3), np.array([0.0, SWAY_AMPLITUDE, 0.0]), SWAY_FREQUENCY), 0.0, 2.0),
    ))
    hand_start = hand.goal.copy()
    hand_target = hand_start + REACH_OFFSET
    return BenchScenario(loop, primitive, com, hand, com_trajectory, hand_target, Ramp(hand_start, hand_target, 3.0))


def warm_up(loop: ServoLoop, primitive: ActionPrimitive) -> float:
    """Every kernel a tick can call compiled or loaded from numba's cache (``warm_up_kernels``),
    then one untimed control tick (no physics step): the primitive builds its stack. Returns the
    seconds both took.

    Then the objects of the setup (models, modules, compiled kernels: ~150k) are moved out of
    the garbage collector's generations (:func:`~wbosc.behaviors.runtime.collector.freeze_setup_objects`):
    a full collection during the run would otherwise traverse them all (measured: one 0.3-0.7 s
    pause in a 2 s run)."""
    start = time.perf_counter()
    warm_up_kernels(loop.robot.robot)
    loop.control(primitive)
    elapsed = time.perf_counter() - start
    freeze_setup_objects()
    return elapsed


def run_benchmark(duration: float = 10.0, regulate_internal_forces: bool = True,
                  model_rate: float | None = None, robot_name: str = "g1") -> dict[str, float | bool]:
    scenario = build_scenario(regulate_internal_forces, model_rate, robot_name)
    loop, com = scenario.loop, scenario.com
    compile_s = scenario.start()
    steps = int(round(duration / loop.plant.timestep))
    timings = np.empty((steps, 4))  # control, model, tasks, engine (µs)
    model_ticks = np.zeros(steps, dtype=bool)
    com_err = np.zeros(steps)
    fell = False
    wall_start = time.perf_counter()
    for i in range(steps):
        scenario.tick()
        timing = loop.last_timing
        timings[i] = timing.control_us, timing.model_us, timing.tasks_us, timing.engine_us
        model_ticks[i] = timing.model_tick
        com_err[i] = com.error_norm
        if loop.plant.fallen():
            fell = True
            steps = i + 1
            break
    wall = time.perf_counter() - wall_start
    timings, model_ticks = timings[:steps], model_ticks[:steps]
    control, model, tasks, engine = np.median(timings, axis=0)
    p99 = float(np.percentile(timings[:, 0], 99))
    fixed = fixed_work_summary(control, min(steps, MAX_FIXED_WORK_SAMPLES))  # after the loop: rtf unaffected
    servo_ticks = timings[~model_ticks, 0]
    settled = com_err[int(SETTLE_S / loop.plant.timestep):steps]
    hand_err = np.linalg.norm(scenario.hand_target - loop.robot.frame_placement("right_hand").translation)
    return {
        "fell": fell,
        "sim_time_s": round(loop.time, 4),
        "com_err_max_mm": float(settled.max() * 1e3) if settled.size else float("nan"),
        "hand_err_final_mm": float(hand_err * 1e3),
        "tick_us_median": float(control),
        "tick_us_p99": p99,
        "tick_p99_ratio": p99 / float(control),
        **fixed,
        "model_us": float(model),
        "tasks_us": float(tasks),
        "engine_us": float(engine),
        "other_us": float(np.median(timings[:, 0] - timings[:, 1:].sum(axis=1))),
        "compile_s": float(compile_s),
        "rtf": float(loop.time / wall),
        "model_rate_hz": float(1.0 / (loop.plant.timestep * loop.model_period)),
        "model_tick_us_median": float(np.median(timings[model_ticks, 0])),
        "servo_tick_us_median": float(np.median(servo_ticks)) if servo_ticks.size else float(control),
    }


def main(duration: float = 10.0, as_json: bool = False, regulate_internal_forces: bool = True,
         model_rate: float | None = None, robot_name: str = "g1") -> int:
    result = run_benchmark(duration, regulate_internal_forces, model_rate, robot_name)
    if model_rate is not None:  # the tracking cost of the slower model: the same run single-rate
        single = run_benchmark(duration, regulate_internal_forces, robot_name=robot_name)
        result.update({"single_rate_tick_us_median": single["tick_us_median"],
                       "single_rate_com_err_max_mm": single["com_err_max_mm"],
                       "single_rate_hand_err_final_mm": single["hand_err_final_mm"]})
    if as_json:
        print(json.dumps(result))
    else:
        width = max(map(len, result))
        for key, value in result.items():
            print(f"{key:>{width}}: {value:.3f}" if isinstance(value, float) else f"{key:>{width}}: {value}")
    return 1 if result["fell"] else 0
