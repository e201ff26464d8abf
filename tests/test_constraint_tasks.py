"""Constraint tasks of Table 1 / Prop. 1 (joint limits, obstacles, self collisions): Jacobians
against finite differences on the real G1 model, locking rules, and outcomes in MuJoCo physics
(torque motors only, no mocks)."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pinocchio as pin
import pytest
from robot_states import along, random_state

from wbosc.controller.mujoco_plant import MujocoPlant
from wbosc.controller.robot_description import RobotDescriptionError, load_robot
from wbosc.controller.robot_model import RobotModel
from wbosc.controller.scene import SceneObject
from wbosc.controller.task_level import TaskLevel
from wbosc.primitives.action_primitive import ActionPrimitive
from wbosc.primitives.policies import RepulsionPolicy
from wbosc.primitives.registry import TASK_TYPES
from wbosc.primitives.servo import ServoLoop
from wbosc.primitives.task import Task
from wbosc.primitives.tasks.com_task import CoMTask
from wbosc.primitives.tasks.distance_task import RobotSphere
from wbosc.primitives.tasks.joint_limits_task import JointLimitsTask, ramp_weights
from wbosc.primitives.tasks.obstacle_task import ObstacleTask
from wbosc.primitives.tasks.orientation_task import OrientationTask
from wbosc.primitives.tasks.position_task import PositionTask
from wbosc.primitives.tasks.posture_task import PostureTask
from wbosc.primitives.tasks.self_collision_task import SelfCollisionTask
from wbosc.primitives.trajectories import Ramp

FEET = ["left_foot", "right_foot"]
EPS = 1e-6  # central first differences
H = 1e-4  # central second differences


def check_coordinate(robot: RobotModel, q: np.ndarray, v: np.ndarray, coordinate: Callable[[], np.ndarray],
                     jacobian: Callable[[], tuple[np.ndarray, np.ndarray]],
                     rate: Callable[[], np.ndarray] | None = None) -> None:
    """J v (or the task's own rate) = dx/dt and J̇ v = d²x/dt² along q ⊕ t v."""
    along(robot, q, v, 0.0)
    J, drift = jacobian()
    predicted_rate = J @ v if rate is None else rate()
    along(robot, q, v, EPS)
    plus = coordinate()
    along(robot, q, v, -EPS)
    minus = coordinate()
    along(robot, q, v, H)
    plus_h = coordinate()
    along(robot, q, v, -H)
    minus_h = coordinate()
    along(robot, q, v, 0.0)
    centre = coordinate()
    assert np.allclose(predicted_rate, (plus - minus) / (2 * EPS), atol=1e-6, rtol=1e-6)
    assert np.allclose(drift, (plus_h - 2 * centre + minus_h) / H**2, atol=1e-4, rtol=1e-4)


# -- Jacobians ------------------------------------------------------------------------------------
def test_joint_limits_rows_select_the_locked_joints(robot: RobotModel) -> None:
    rng = np.random.default_rng(1)
    task = JointLimitsTask("limits", robot, margin=0.1)
    q, v = random_state(robot, rng)
    elbow, wrist = robot.joint_index("right_elbow_joint"), robot.joint_index("left_wrist_pitch_joint")
    q[7 + elbow] = robot.lower_limits[elbow] + 0.03  # in the zone, moving towards the limit
    v[6 + elbow] = -0.5
    q[7 + wrist] = robot.upper_limits[wrist] - 0.02  # deep in the zone (> margin/2): locks at rest
    v[6 + wrist] = 0.0
    robot.update(q, v)
    level = task.evaluate(robot)
    assert task.locked_joints == ["left_wrist_pitch_joint", "right_elbow_joint"]  # joint order
    assert level.jacobian.shape == (2, robot.nv)
    check_coordinate(robot, q, v, lambda: task.current(robot), lambda: task.compute_jacobian(robot))
    assert np.allclose(task.goal, [robot.upper_limits[wrist] - 0.1, robot.lower_limits[elbow] + 0.1])
    assert level.reference[0] < 0 and level.reference[1] > 0  # attracted back to the lock positions


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_obstacle_distance_jacobian_and_drift_with_a_moving_obstacle(robot: RobotModel, seed: int) -> None:
    rng = np.random.default_rng(seed)
    q, v = random_state(robot, rng)
    task = ObstacleTask("obstacle", [RobotSphere("right_hand", (0.02, 0.01, -0.03), 0.04),
                                     RobotSphere("torso", (0.05, 0.0, 0.2), 0.1)])
    robot.update(q, v)
    start = robot.frame_placement("right_hand").translation + rng.normal(scale=0.2, size=3)
    velocity, acceleration = rng.normal(size=3), rng.normal(scale=3.0, size=3)

    def at(t: float) -> float:
        """Robot at q ⊕ t v and the obstacle at start + t velocity + ½ t² acceleration: d(t) of
        the moving pair (velocity and acceleration passed as a tracker would report them)."""
        along(robot, q, v, t)
        task.set_obstacle(start + velocity * t + 0.5 * acceleration * t**2, 0.05, velocity + acceleration * t,
                          acceleration)
        return task.distance_state(robot).distance

    values = {t: at(t) for t in (EPS, -EPS, H, -H, 0.0)}
    state = task.distance_state(robot)  # at t = 0: ḋ and d̈ include the obstacle's motion
    assert state.rate == pytest.approx((values[EPS] - values[-EPS]) / (2 * EPS), abs=1e-6)
    assert state.drift[0] == pytest.approx((values[H] - 2 * values[0.0] + values[-H]) / H**2, abs=1e-4, rel=1e-4)
    # static obstacle: ḋ = J v exactly
    task.set_obstacle(start, 0.05)
    check_coordinate(robot, q, v, lambda: task.current(robot), lambda: task.compute_jacobian(robot))


def test_a_sensed_moving_obstacle_brings_its_velocity_and_acceleration(robot: RobotModel) -> None:
    """Issue 8: ``sense()`` read only the obstacle's position, so ḋ and the damping ignored its
    motion. A mocap ball driven along p(t) = p0 + v0 t + ½ a t² in MuJoCo: the task sensed through
    the servo loop (the tasks' world view) sees v(t) and a, and its ḋ is the distance's rate."""
    start, v0, acceleration = np.array([0.45, -0.2, 0.85]), np.array([-1.0, 0.3, 0.1]), np.array([2.0, 0.0, -1.0])
    plant = MujocoPlant(load_robot("g1"), [SceneObject("ball", "sphere", [0.05], tuple(start), mobility="mocap")])
    loop = ServoLoop(plant)
    task = TASK_TYPES["obstacle"].from_config("o", {"object": "ball", "frame": "right_hand", "radius": 0.04},
                                              loop.robot)
    distances = []
    for _ in range(20):  # the ball moves (the unpowered robot barely does in 20 ms; its motion is in ḋ too)
        plant.set_mocap_pose("ball", start + v0 * plant.time + 0.5 * acceleration * plant.time**2)
        plant.step(np.zeros(loop.robot.n_actuated))
        loop.sense()
        task.sense(loop, loop.robot)
        distances.append(task.distance_state(loop.robot).distance)
    sensed_at = plant.time - plant.timestep  # the pose set before the last step
    assert np.allclose(task.obstacle_velocity, v0 + acceleration * sensed_at, atol=2e-3 * np.abs(v0).max())
    assert np.allclose(task.obstacle_acceleration, acceleration, rtol=1e-6, atol=1e-6 * np.abs(acceleration).max())
    robot_rate = task.distance_state(loop.robot).rate
    assert robot_rate == pytest.approx((distances[-1] - distances[-3]) / (2 * plant.timestep), rel=0.02)


def test_distance_tasks_have_rows_only_inside_the_influence_distance(robot: RobotModel) -> None:
    q, v = random_state(robot, np.random.default_rng(3))
    robot.update(q, v)
    hand = robot.frame_placement("right_hand").translation
    task = ObstacleTask("obstacle", [RobotSphere("right_hand", radius=0.04)], safety_distance=0.05,
                        influence_distance=0.15)
    assert task.evaluate(robot).jacobian.shape == (0, robot.nv)  # no obstacle yet
    task.set_obstacle(hand + [0.3, 0.0, 0.0], 0.05)  # surface distance 0.21
    assert task.evaluate(robot).jacobian.shape == (0, robot.nv) and not task.active
    task.set_obstacle(hand + [0.12, 0.0, 0.0], 0.05)  # 0.03: inside the safety distance
    level = task.evaluate(robot)
    assert level.jacobian.shape == (1, robot.nv) and task.active
    policy = task.policy
    assert isinstance(policy, RepulsionPolicy)
    assert level.reference[0] == pytest.approx(policy.kp[0] * 0.02 - policy.kd[0] * min(task.rate, 0.0), rel=1e-9)
    # one-sided: never pulls towards the obstacle, brakes only an approach
    assert policy.reference(0.1, 0.0) == 0.0 and policy.reference(0.1, 1.0) == 0.0
    assert policy.reference(0.1, -1.0) > 0 and policy.reference(0.149999, -1.0) == pytest.approx(0.0, abs=1e-3)


def elbow_at(robot: RobotModel, task: JointLimitsTask, angle: float, rate: float) -> TaskLevel:
    """``task`` evaluated with the right elbow at ``angle``, moving at ``rate`` (the rest neutral)."""
    i = robot.joint_index("right_elbow_joint")
    q = pin.neutral(robot.model)
    v = np.zeros(robot.nv)
    q[7 + i], v[6 + i] = angle, rate
    robot.update(q, v)
    return task.evaluate(robot)


def test_joint_limit_release_rule(robot: RobotModel) -> None:
    task = JointLimitsTask("limits", robot, joints=["right_elbow_joint"], margin=0.1, hysteresis=0.02, ramp=0.0)
    low = robot.lower_limits[robot.joint_index("right_elbow_joint")]

    def state(angle: float, rate: float) -> None:
        elbow_at(robot, task, angle, rate)

    state(low + 0.15, -1.0)
    assert task.locked_joints == []  # outside the zone
    state(low + 0.08, 0.5)
    assert task.locked_joints == []  # in the zone but leaving it
    state(low + 0.08, -0.5)
    assert task.locked_joints == ["right_elbow_joint"]
    state(low + 0.11, 0.5)
    assert task.locked_joints == ["right_elbow_joint"]  # inside, but not by the hysteresis
    state(low + 0.13, -0.5)
    assert task.locked_joints == ["right_elbow_joint"]  # far enough, but still moving towards the limit
    state(low + 0.13, 0.5)
    assert task.locked_joints == []  # released
    state(low + 0.099, 0.0)
    assert task.locked_joints == []  # at rest at the lock position: stays free
    state(low + 0.08, -0.5)
    assert task.locked_joints == ["right_elbow_joint"]
    task.release()
    assert task.locked_joints == [] and task.dim == 0
    state(low + 0.08, 0.5)
    assert task.locked_joints == []  # released by command; the joint moves away: no re-lock
    state(low + 0.08, -0.5)
    assert task.locked_joints == ["right_elbow_joint"]
    task.new_command()  # what the runner calls when a state is entered or a goal is moved
    assert task.locked_joints == []


def test_a_lock_ramps_in_and_out(robot: RobotModel) -> None:
    """ramp 0.01 s at 1 kHz: a lock's weight rises along a smoothstep over 10 updates, a release
    lowers it over 10 more and only then removes the row; a joint heading for its zone fast
    enough to reach it within the ramp locks before it gets there, held where it is."""
    task = JointLimitsTask("limits", robot, joints=["right_elbow_joint"], margin=0.1, ramp=0.01, period=0.001)
    low = robot.lower_limits[robot.joint_index("right_elbow_joint")]

    def state(angle: float, rate: float) -> TaskLevel:
        return elbow_at(robot, task, angle, rate)

    assert state(low + 0.15, -1.0).jacobian.shape[0] == 0  # 0.05 rad out at 1 rad/s: 50 ms away
    level = state(low + 0.105, -1.0)  # 5 mm out: within the 10 ms ramp's reach
    assert task.locked_joints == ["right_elbow_joint"] and task.goal[0] == pytest.approx(low + 0.105)
    weights = [float(level.activation[0])]
    for _ in range(12):
        level = state(low + 0.1, 0.0)
        weights.append(1.0 if level.activation is None else float(level.activation[0]))
    assert weights[0] == pytest.approx(ramp_weights(np.array([0.1]))[0]) and weights[-1] == 1.0
    assert np.all(np.diff(weights) >= 0) and weights.index(1.0) == 9
    task.new_command()
    kept = 0
    while state(low + 0.1, 0.0).jacobian.shape[0]:
        kept += 1
    assert kept == 9 and task.locked_joints == []
    assert ramp_weights(np.array([0.0, 0.5, 1.0])).tolist() == [0.0, 0.5, 1.0]


def test_registry_and_config(robot: RobotModel) -> None:
    for name in ("joint_limits", "obstacle", "self_collision"):
        assert TASK_TYPES[name].TYPE == name
    limits = TASK_TYPES["joint_limits"].from_config("jl", {"joints": ["right_elbow_joint"], "margin": 0.2, "kp": 300},
                                                    robot)
    assert isinstance(limits, JointLimitsTask) and limits.margin == 0.2 and limits.policy.kp[0] == 300
    obstacle = TASK_TYPES["obstacle"].from_config(
        "o", {"spheres": [{"frame": "right_hand", "radius": 0.04},
                          {"frame": "torso", "offset": [0, 0, 0.2], "radius": 0.1}],
              "safety_distance": 0.04, "influence_distance": 0.1, "object": "ball", "obstacle_radius": 0.05}, robot)
    assert isinstance(obstacle, ObstacleTask) and len(obstacle.spheres) == 2 and obstacle.obstacle_object == "ball"
    pair = TASK_TYPES["self_collision"].from_config(
        "s", {"frame_a": "right_hand", "frame_b": "left_hand", "radius_a": 0.04}, robot)
    assert isinstance(pair, SelfCollisionTask) and pair.sphere_a.radius == 0.04
    with pytest.raises(ValueError, match=r"influence_distance \(0.1\) must exceed safety_distance \(0.2\)"):
        ObstacleTask.from_config("o", {"safety_distance": 0.2, "influence_distance": 0.1, "frame": "torso"}, robot)
    with pytest.raises(ValueError, match="kp: a joint_limits task takes one gain for all locked joints"):
        JointLimitsTask.from_config("jl", {"kp": [1.0, 2.0]}, robot)
    with pytest.raises(RobotDescriptionError, match="unknown frame 'nope'; named frames: .*right_hand"):
        SelfCollisionTask.from_config("s", {"frame_a": "nope", "frame_b": "left_hand"}, robot)


# -- physics --------------------------------------------------------------------------------------
def stance(loop: ServoLoop) -> tuple[CoMTask, OrientationTask, PostureTask]:
    return (CoMTask("com", kp=400.0), OrientationTask("pelvis", frame="pelvis", kp=400.0),
            PostureTask("posture", loop.robot, kp=50.0))


def start(loop: ServoLoop, primitive: ActionPrimitive) -> None:
    loop.hold_all(primitive)
    primitive.posture.set_goal(loop.robot.home_joint_positions())


RIGHT_ARM = ["right_shoulder_pitch_joint", "right_shoulder_roll_joint", "right_shoulder_yaw_joint", "right_elbow_joint",
             "right_wrist_roll_joint", "right_wrist_pitch_joint", "right_wrist_yaw_joint"]
#: A hand goal above the right shoulder, close to it: the arm folds until the elbow (and wrist pitch)
#: would have to go past their stops (found by a sweep of goals; without joint limits the elbow
#: reaches -1.06 rad, past its -1.047 stop).
FOLDED_REACH = np.array([0.05, -0.05, 1.2])


def reach(with_limits: bool) -> dict[str, object]:
    plant = MujocoPlant(load_robot("g1"))
    loop = ServoLoop(plant)
    robot = loop.robot
    com, pelvis, posture = stance(loop)
    hand = PositionTask("hand", frame="right_hand", kp=100.0)
    limits = JointLimitsTask("limits", robot, joints=RIGHT_ARM, margin=0.1)
    levels: list[list[Task]] = ([[limits]] if with_limits else []) + [[com], [pelvis], [hand]]
    primitive = ActionPrimitive("reach", FEET, levels, posture)
    start(loop, primitive)
    ramp = Ramp(hand.goal.copy(), FOLDED_REACH, 1.5)
    initial_error = float(np.linalg.norm(FOLDED_REACH - hand.goal))
    indices = np.array([robot.joint_index(j) for j in RIGHT_ARM])
    clearance = np.full(len(RIGHT_ARM), np.inf)
    ever_locked: set[str] = set()
    for _ in range(2500):
        position, velocity, acceleration = ramp.sample(loop.time)
        hand.set_goal(position)
        hand.set_feedforward(velocity, acceleration)
        command = loop.tick(primitive)
        assert command.fault is None
        q = plant.data.qpos[7:7 + robot.n_actuated][indices]  # MuJoCo's own joint angles
        clearance = np.minimum(clearance, np.minimum(q - robot.lower_limits[indices], robot.upper_limits[indices] - q))
        ever_locked |= set(limits.locked_joints)
    return {"clearance": dict(zip(RIGHT_ARM, clearance)),
            "error": float(np.linalg.norm(FOLDED_REACH - robot.frame_placement("right_hand").translation)),
            "initial_error": initial_error, "fallen": plant.fallen(), "locked": ever_locked}


def test_joint_limits_hold_the_arm_off_its_stops_while_the_hand_reaches() -> None:
    """Seed Fig. 8: without the constraint the folding arm runs into MuJoCo's joint stops; with
    joint limits at the top priority every arm joint stays a margin away while the hand still
    closes its error in the residual redundancy."""
    free = reach(with_limits=False)
    guarded = reach(with_limits=True)
    assert min(free["clearance"].values()) < 0.0  # past a stop (MuJoCo's limits are soft)
    assert free["clearance"]["right_elbow_joint"] < 0.0
    assert min(guarded["clearance"].values()) > 0.03
    assert guarded["locked"]  # some joint was locked on the way
    assert guarded["error"] < 0.05 * guarded["initial_error"]
    assert not free["fallen"] and not guarded["fallen"]


def reach_and_back(ramp: float) -> dict[str, object]:
    """The folding reach of ``reach``, then back home after a new command (which releases the
    locks, Fig. 8c), with the arm's joint limits locked over ``ramp``: the largest torque change
    of a tick within the ramps of lock and release events (and 10 ticks more) and elsewhere, the
    arm's smallest clearance to its stops (MuJoCo's angles)."""
    plant = MujocoPlant(load_robot("g1"))
    loop = ServoLoop(plant)
    robot = loop.robot
    com, pelvis, posture = stance(loop)
    hand = PositionTask("hand", frame="right_hand", kp=100.0)
    limits = JointLimitsTask("limits", robot, joints=RIGHT_ARM, margin=0.1, ramp=ramp)
    primitive = ActionPrimitive("reach", FEET, [[limits], [com], [pelvis], [hand]], posture)
    start(loop, primitive)
    home = hand.goal.copy()
    path = Ramp(home, FOLDED_REACH, 1.5)
    indices = np.array([robot.joint_index(j) for j in RIGHT_ARM])
    steps, events, clearance, previous, t0 = [], [], np.inf, None, 0.0
    for tick in range(4500):
        if tick == 2500:  # a new command: home again
            path, t0 = Ramp(hand.goal.copy(), home, 1.5), loop.time
            limits.new_command()
            events.append(tick)
        position, velocity, acceleration = path.sample(loop.time - t0)
        hand.set_goal(position)
        hand.set_feedforward(velocity, acceleration)
        sides = limits.side.copy()
        command = loop.tick(primitive)
        assert command.fault is None
        steps.append(0.0 if previous is None else float(np.abs(command.torques - previous).max()))
        previous = command.torques.copy()
        if (limits.side != sides).any():
            events.append(tick)
        q = plant.data.qpos[7:7 + robot.n_actuated][indices]
        clearance = min(clearance, float(np.min(np.minimum(q - robot.lower_limits[indices],
                                                           robot.upper_limits[indices] - q))))
    near = np.zeros(len(steps), dtype=bool)
    for tick in events:
        near[max(0, tick - 2): tick + round(ramp / 0.001) + 10] = True
    change = np.array(steps)
    return {"at_events": float(change[near].max()), "elsewhere": float(change[~near].max()), "events": events,
            "clearance": clearance, "fallen": plant.fallen()}


def test_locks_and_releases_blend_in_without_a_torque_step() -> None:
    """Locks ramp in and out (``ramp``, the engine's blend of the torques with and without the
    lock): the largest torque change of a tick at the locks and releases is that of the rest of
    the run, where the seed's instant lock steps by tens of N m; and the ramped locks, which start
    ahead of the zone, keep the arm further from its stops than the instant one. Measured here:
    0.52 N m at the events, 0.29 elsewhere, 23 N m instant; the arm 0.101 rad from its stops at
    the least (-0.009 instant: an arm joint went past its stop on the way back)."""
    smooth, instant = reach_and_back(0.05), reach_and_back(0.0)
    print(f"ramped {smooth}\ninstant {instant}")
    assert len(smooth["events"]) >= 3 and len(instant["events"]) >= 3  # locks, the release, locks again
    assert instant["at_events"] > 10.0
    assert smooth["at_events"] < 1.0 and smooth["at_events"] < 3.0 * smooth["elsewhere"]
    assert smooth["clearance"] > 0.05 and smooth["clearance"] > instant["clearance"]
    assert not smooth["fallen"] and not instant["fallen"]


def test_obstacle_repulsion_keeps_the_safety_distance_and_makes_the_hand_task_infeasible() -> None:
    """Seed Fig. 13a / Sec. 4.2: a sphere driven at the right hand, which a lower-priority task
    holds still: the repulsion field keeps the safety distance, the hand gives way (its error
    grows) and its prioritized Jacobian becomes singular; balance holds."""
    radius, hand_radius, safety = 0.05, 0.04, 0.05
    ball = SceneObject("ball", "sphere", [radius], (0.5, -0.26, 0.64), mobility="mocap")
    plant = MujocoPlant(load_robot("g1"), [ball])
    loop = ServoLoop(plant)
    com, pelvis, posture = stance(loop)
    hand = PositionTask("hand", frame="right_hand", kp=100.0)
    obstacle = ObstacleTask("obstacle", [RobotSphere("right_hand", radius=hand_radius)], safety_distance=safety,
                            influence_distance=0.15)
    primitive = ActionPrimitive("avoid", FEET, [[obstacle], [com], [pelvis], [hand]], posture)
    start(loop, primitive)
    hand_start = hand.goal.copy()
    path = Ramp(np.array(ball.position), np.array([0.15, -0.26, 0.64]), 2.5)
    distances, kappas, errors = [], [], []
    for _ in range(3000):
        position, velocity, _ = path.sample(loop.time)
        plant.set_mocap_pose("ball", position)
        obstacle.set_obstacle(plant.object_pose("ball")[0], radius, velocity)
        command = loop.tick(primitive)
        assert command.fault is None
        centre = plant.object_pose("ball")[0]
        distances.append(np.linalg.norm(loop.robot.frame_placement("right_hand").translation - centre)
                         - radius - hand_radius)
        kappas.append(primitive.condition_numbers(command)["hand"])
        errors.append(np.linalg.norm(hand.error))
    assert min(distances) > safety
    assert errors[0] < 1e-3 and errors[-1] > 0.1  # pushed ~15 cm off its goal
    assert kappas[0] < 10 and kappas[-1] > 1e3  # Eq 45: the hand task became infeasible
    assert not plant.fallen()
    assert np.linalg.norm(loop.robot.frame_placement("right_hand").translation - hand_start) > 0.1


def test_self_collision_keeps_the_hands_apart() -> None:
    """Both hands commanded to the same spot (goals crossing by 6 cm): with the self-collision
    field at the top priority the hand spheres stay beyond the safety distance; without it they
    interpenetrate (MuJoCo does not collide the G1 with itself)."""
    def run(guarded: bool) -> tuple[float, bool]:
        plant = MujocoPlant(load_robot("g1"))
        loop = ServoLoop(plant)
        com, pelvis, posture = stance(loop)
        right = PositionTask("right", frame="right_hand", kp=100.0)
        left = PositionTask("left", frame="left_hand", kp=100.0)
        pair = SelfCollisionTask("hands", RobotSphere("right_hand", radius=0.04), RobotSphere("left_hand", radius=0.04),
                                 safety_distance=0.03, influence_distance=0.12)
        levels: list[list[Task]] = ([[pair]] if guarded else []) + [[com], [pelvis], [right, left]]
        primitive = ActionPrimitive("clap", FEET, levels, posture)
        start(loop, primitive)
        ramps = [(right, Ramp(right.goal.copy(), np.array([0.3, 0.03, 0.8]), 2.0)),
                 (left, Ramp(left.goal.copy(), np.array([0.3, -0.03, 0.8]), 2.0))]
        closest = np.inf
        for _ in range(2500):
            for task, ramp in ramps:
                position, velocity, acceleration = ramp.sample(loop.time)
                task.set_goal(position)
                task.set_feedforward(velocity, acceleration)
            assert loop.tick(primitive).fault is None
            gap = np.linalg.norm(loop.robot.frame_placement("right_hand").translation
                                 - loop.robot.frame_placement("left_hand").translation) - 0.08
            closest = min(closest, gap)
        return closest, plant.fallen()

    free_gap, free_fell = run(False)
    guarded_gap, guarded_fell = run(True)
    assert free_gap < -0.05
    assert guarded_gap > 0.03
    assert not free_fell and not guarded_fell


def _locking_rule(q: np.ndarray, qd: np.ndarray, task: JointLimitsTask, side: np.ndarray) -> np.ndarray:
    """The module docstring's rule written with masks over all guarded joints (the implementation
    before the compiled ``lock_sides``)."""
    side = side.copy()
    eps, below, above = task.release_speed, task.lock_low - q, q - task.lock_high
    lock_low = (below > 0) & ((qd < -eps) | (below > 0.5 * task.margin))
    lock_high = (above > 0) & ((qd > eps) | (above > 0.5 * task.margin))
    release_low = (side == -1) & (q > task.lock_low + task.hysteresis) & (qd > eps)
    release_high = (side == 1) & (q < task.lock_high - task.hysteresis) & (qd < -eps)
    side[release_low | release_high] = 0
    side[(side == 0) & lock_low] = -1
    side[(side == 0) & lock_high] = 1
    return side


def test_the_compiled_locking_rule_matches_the_rule_on_masks(robot: RobotModel) -> None:
    """Random joints across their zones, moving either way, from random lock states."""
    rng = np.random.default_rng(31)
    task = JointLimitsTask("limits", robot, margin=0.1, hysteresis=0.02, release_speed=0.01, ramp=0.0)
    lower, upper = robot.lower_limits[task.indices], robot.upper_limits[task.indices]
    locked_some = 0
    for _ in range(300):
        q = pin.neutral(robot.model)
        near = np.where(rng.random(len(lower)) < 0.5, lower, upper)
        q[7 + task.indices] = near + rng.uniform(-0.15, 0.15, len(lower)) * np.sign(upper - near + 1e-9)
        v = np.zeros(robot.nv)
        v[6 + task.indices] = rng.normal(scale=0.05, size=len(lower))
        side = rng.integers(-1, 2, len(lower))
        expected = _locking_rule(q[7 + task.indices], v[6 + task.indices], task, side)
        task.side[:] = side
        robot.update(q, v)
        task.hold(robot)  # re-evaluates the locks at this state
        np.testing.assert_array_equal(task.side, expected)
        locked = np.flatnonzero(expected)
        position = q[7 + task.indices][locked]  # a joint locked outside its zone is held where it is
        np.testing.assert_array_equal(task.goal, np.where(expected[locked] < 0,
                                                          np.maximum(task.lock_low[locked], position),
                                                          np.minimum(task.lock_high[locked], position)))
        assert task.dim == len(locked)
        locked_some += len(locked) > 0
    assert locked_some > 100  # the cases exercise locking, not only free joints


def test_a_release_the_stack_pushes_towards_the_limit_is_refused_beside_a_held_lock(robot: RobotModel) -> None:
    """``_hold_again`` judges the releasing rows the engine reports (``TaskLevel.free_acceleration``);
    a lock held at full weight beside them, which the engine leaves unreported (NaN), must not
    stop it."""
    task = JointLimitsTask("limits", robot, joints=["right_elbow_joint", "left_elbow_joint"], margin=0.1,
                           ramp=0.05, period=0.001)
    right, left = (robot.joint_index(j) for j in task.joints)
    q = pin.neutral(robot.model)
    q[7 + right], q[7 + left] = robot.lower_limits[right] + 0.1, robot.lower_limits[left] + 0.1
    robot.update(q, np.zeros(robot.nv))
    task.side[:], task.phase[:] = -1, 1.0
    task.releasing[:] = [True, False]
    task.phase[0] = 1.0 - task.step  # the right elbow's release has just started
    level = task.evaluate(robot)
    assert level.free_acceleration is not None
    level.free_acceleration[:] = [-5.0, np.nan]  # pushed towards its lower stop; the held one not blended
    robot.update(q, np.zeros(robot.nv))
    task.evaluate(robot)
    assert not task.releasing[0] and task.phase[0] == 1.0 and task.locked_joints == task.joints
