"""Reach models and the warnings of ``wbosc validate`` about goals the robot cannot reach.

The warnings are checked at their file positions, with their miss distances against figures
computed independently (the support polygon's edge, the gaze's pitch range); every answer of a
reach model comes with the configuration that achieves it, which is checked by identities:
forward kinematics gives the claimed point, the stance contacts are where they are at home, the
joints within their limits, the centre of mass over the support polygon.
"""

from __future__ import annotations

import json
import math
import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from wbosc.behaviors.cli import main as cli_main
from wbosc.behaviors.format.loader import check_skill
from wbosc.behaviors.format.loading.reach_checks import home_robot
from wbosc.controller.reach import BALANCE_MARGIN, ReachMiss, ReachModel, home_configuration, reach_model
from wbosc.controller.robot_description import load_robot
from wbosc.controller.robot_model import RobotModel
from wbosc.controller.support_polygon import distance_outside
from wbosc.primitives.goal_limits import REACH_TOLERANCE, GoalOutOfRange, check_goal, state_reach
from wbosc.primitives.tasks.position_task import PositionTask

SKILLS = sorted((Path(__file__).parent.parent / "yaml_skills").glob("*.yaml"))

UNREACHABLE = """\
name: unreachable
robot: g1
states:
  stand:
    abstract: true
    contacts: [left_foot, right_foot]
    tasks:
      - {name: com, type: com, kp: 400.0}
      - {name: pelvis, type: orientation, frame: pelvis, goal: [0, 0, 0], kp: 400.0}
    posture: {goal: home, kp: 50.0}
  reach:
    base: stand
    tasks:
      - {name: right_hand, type: position, frame: right_hand, goal: {ramp: {to: [0.90, 0.16, 0.10], duration: 2.0}}}
      - {name: gaze, type: gaze, goal: [1.0, 0.0, 1.25]}
    transitions:
      - {to: lean, when: {after: 3.0}}
  lean:
    base: stand
    tasks:
      - {name: com, goal: [0.20, 0.0, 0.68]}
initial_state: reach
terminal: [lean]
"""

REACHABLE = UNREACHABLE.replace("[0.90, 0.16, 0.10]", "[0.30, -0.20, 0.85]").replace(
    "[1.0, 0.0, 1.25]", "[1.0, 0.0, 0.8]").replace("[0.20, 0.0, 0.68]", "[0.04, 0.0, 0.66]")


@pytest.fixture(scope="module")
def unreachable(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("skills") / "unreachable.yaml"
    path.write_text(UNREACHABLE)
    return path


@pytest.fixture(scope="module")
def warnings(unreachable: Path) -> dict[str, str]:
    """The warnings of the unreachable skill by ``line:col``."""
    skill, problems = check_skill(unreachable)
    assert skill is not None and all(p.severity == "warning" for p in problems)
    assert set(skill.warnings) == set(problems)
    return {f"{p.span.line}:{p.span.col}": str(p) for p in problems}


def _number(pattern: str, text: str) -> float:
    match = re.search(pattern, text)
    assert match, f"{pattern!r} not in {text!r}"
    return float(match.group(1))


def assert_achieves(model: ReachModel, miss: ReachMiss) -> pin.Data:
    """The configuration of ``miss`` is a real one: stance contacts at home, joints within limits,
    centre of mass inside the support polygon by the margin; its data is returned."""
    q = miss.configuration
    data = model.model.createData()
    pin.framesForwardKinematics(model.model, data, q)
    com = pin.centerOfMass(model.model, data, q)
    for frame, home, hold in zip(model.held.frames, model.held.placements, model.held.holds, strict=True):
        if hold in ("pose", "position"):
            assert np.allclose(data.oMf[frame].translation, home.translation, atol=1e-3)
        if hold in ("pose", "orientation"):
            assert np.allclose(data.oMf[frame].rotation, home.rotation, atol=1e-3)
    assert np.all(q[7:] >= model.model.lowerPositionLimit[7:] - 1e-9)
    assert np.all(q[7:] <= model.model.upperPositionLimit[7:] + 1e-9)
    assert distance_outside(com[:2], model.support) <= -BALANCE_MARGIN + 2e-3
    return data


# -- the warnings -------------------------------------------------------------------------------
def test_unreachable_hand_goal_is_warned_at_its_position_with_the_miss(warnings: dict[str, str]) -> None:
    text = warnings["14:81"]  # the ramp's `to:` value
    assert ": warning: state 'reach': goal of 'right_hand' [0.9, 0.16, 0.1] is out of reach" in text
    miss = _number(r"by ([0-9.]+) m", text)
    nearest = np.array([float(v) for v in re.search(r"nearest it gets is \[([^\]]+)\]", text).group(1).split(",")])
    assert 0.3 < miss < 0.7  # the robot fell 0.7 s into this reach
    assert abs(np.linalg.norm(nearest - [0.90, 0.16, 0.10]) - miss) < 0.01


def test_com_goal_outside_the_feet_is_warned_by_the_distance_past_their_front_edge(warnings: dict[str, str]) -> None:
    robot = home_robot("g1")
    front = max(robot.frame_placement(f"contact:{foot}").translation[0] for foot in ("left_foot", "right_foot")) \
        + robot.robot.contacts["left_foot"].size[0] / 2  # soles level and facing +x at home
    text = warnings["21:27"]
    assert "state 'lean': CoM goal of 'com' [0.2, 0, 0.68] is" in text and "outside the support polygon" in text
    assert _number(r"is ([0-9.]+) m outside", text) == pytest.approx(0.20 - front, abs=1.5e-3)


def test_gaze_at_head_height_is_warned_by_the_angle_the_waist_cannot_pitch_back(warnings: dict[str, str]) -> None:
    """The G1 has no neck and its head camera looks ~48° down: with the pelvis held level (the
    state's orientation task above the gaze), only the waist pitch lifts it, by its lower limit."""
    robot = home_robot("g1")
    model, data = robot.model, robot.model.createData()
    q = robot.q.copy()
    pitch = robot.joint_index("waist_pitch_joint")
    q[7 + pitch] = robot.lower_limits[pitch]
    pin.framesForwardKinematics(model, data, q)
    head = data.oMf[model.getFrameId("head")]
    axis = head.rotation @ robot.robot.gaze_axis
    sight = np.array([1.0, 0.0, 1.25]) - head.translation
    expected = math.degrees(math.asin(sight[2] / np.linalg.norm(sight)) - math.asin(axis[2]))
    text = warnings["15:40"]
    assert "gaze target of 'gaze' [1, 0, 1.25] cannot be looked at within the joint limits" in text
    assert "'pelvis' held at its orientation goal" in text
    assert _number(r"turns to ([0-9.]+)° of it", text) == pytest.approx(expected, abs=2.0)
    assert expected > 10.0


def test_reachable_goals_get_no_warning(tmp_path: Path) -> None:
    path = tmp_path / "reachable.yaml"
    path.write_text(REACHABLE)
    skill, problems = check_skill(path)
    assert skill is not None and problems == []


#: Shipped skills whose goal is out of reach on purpose, with the warning validation must give.
DELIBERATELY_UNREACHABLE = {  # seed Fig. 10: a reach beyond the joint limits and balance
    "reach_beyond": "warning: state 'reach': goal of 'right_hand' [0.3, -0.85, 0.45] "
                    "is out of reach of 'right_hand' by",
}


@pytest.mark.parametrize("path", SKILLS, ids=[p.stem for p in SKILLS])
def test_every_shipped_skill_validates_without_a_warning(path: Path) -> None:
    skill, problems = check_skill(path)
    assert skill is not None
    expected = DELIBERATELY_UNREACHABLE.get(path.stem)
    if expected is None:
        assert [str(p) for p in problems] == []
    else:
        assert len(problems) == 1 and expected in str(problems[0]), [str(p) for p in problems]


def test_validate_warns_with_exit_0_and_strict_makes_warnings_errors(unreachable: Path,
                                                                    capsys: pytest.CaptureFixture) -> None:
    assert cli_main(["validate", str(unreachable)]) == 0
    out, err = capsys.readouterr()
    assert f"{unreachable}: ok (3 warnings)" in out
    assert f"{unreachable}:14:81: warning: " in err
    assert cli_main(["validate", "--strict", str(unreachable)]) == 1
    out, err = capsys.readouterr()
    assert "ok" not in out and err.count(": warning: ") == 3
    assert cli_main(["validate", "-W", str(unreachable)]) == 1
    assert cli_main(["validate", "--warnings-as-errors", str(unreachable)]) == 1
    assert cli_main(["validate", "--strict", str(SKILLS[0])]) == 0


def test_a_run_says_the_warnings_before_it_starts(unreachable: Path, tmp_path: Path) -> None:
    run = subprocess.run([sys.executable, "-m", "wbosc.gui.cli", "run", str(unreachable), "--headless", "--duration",
                          "0.05", "--no-plots", "--quiet", "--out", str(tmp_path / "run")],
                         capture_output=True, text=True, timeout=600)
    assert f"{unreachable}:14:81: warning: state 'reach': goal of 'right_hand'" in run.stderr, run.stderr
    assert (tmp_path / "run" / "metrics.json").is_file()  # the run went on


# -- the live check shares the function ---------------------------------------------------------
def test_live_goal_check_refuses_with_the_reach_model_what_validation_warns_about() -> None:
    robot = home_robot("g1")
    hand = PositionTask("right_hand", frame="right_hand")
    feet = [robot.robot.contacts["left_foot"], robot.robot.contacts["right_foot"]]

    lookup = state_reach(robot, ["left_foot", "right_foot"], [])
    check_goal(hand, np.array([0.30, -0.20, 0.85]), np.zeros(3), robot, feet, lookup)
    with pytest.raises(GoalOutOfRange, match=r"out of reach of 'right_hand' by 0\.[3-9]"):
        check_goal(hand, np.array([0.90, 0.16, 0.10]), np.zeros(3), robot, feet, lookup)
    check_goal(hand, np.array([0.90, 0.16, 0.10]), np.zeros(3), robot, feet)  # no lookup: the chain bound alone


# -- the model ----------------------------------------------------------------------------------
def test_answers_come_with_configurations_that_achieve_them() -> None:
    robot = home_robot("g1")
    model = reach_model(robot, "right_hand", ["left_foot", "right_foot"])
    frame = model.model.getFrameId("right_hand")
    for goal in ([0.30, -0.20, 0.85], [0.90, 0.16, 0.10], [0.35, -0.25, 0.05]):
        miss = model.point_miss(np.array(goal), REACH_TOLERANCE)
        data = assert_achieves(model, miss)
        assert np.allclose(data.oMf[frame].translation, miss.closest, atol=1e-6)
        assert miss.distance == pytest.approx(np.linalg.norm(miss.closest - goal), abs=1e-6)
    assert model.point_miss(np.array([0.30, -0.20, 0.85]), REACH_TOLERANCE).distance <= REACH_TOLERANCE
    head = reach_model(robot, "head", ["left_foot", "right_foot"])
    miss = head.gaze_miss(np.array([1.0, 0.0, 2.5]), robot.robot.gaze_axis, math.radians(2.0))
    data = assert_achieves(head, miss)
    placement = data.oMf[head.model.getFrameId("head")]
    sight = np.array([1.0, 0.0, 2.5]) - placement.translation
    cosine = (placement.rotation @ robot.robot.gaze_axis) @ sight / np.linalg.norm(sight)
    assert miss.distance == pytest.approx(math.acos(cosine), abs=1e-6) and miss.distance > math.radians(20)


_BUILD_AND_QUERY = """
import json, sys, time
import numpy as np
t0 = time.perf_counter()
from wbosc.controller.reach import reach_model
from wbosc.controller.robot_description import load_robot
from wbosc.controller.robot_model import RobotModel
robot = RobotModel(load_robot("g1"))
t1 = time.perf_counter()
model = reach_model(robot, "left_hand", ["left_foot", "right_foot"])
t2 = time.perf_counter()
inside = [model.point_miss(np.array([0.30, 0.20, 0.85]), 0.01) for _ in range(20)]
t3 = time.perf_counter()
outside = model.point_miss(np.array([0.90, -0.16, 0.10]), 0.01)
t4 = time.perf_counter()
print(json.dumps({"origin": model.origin, "seconds": t2 - t1, "query_ms": (t3 - t2) / 20 * 1e3,
                  "miss_query_ms": (t4 - t3) * 1e3, "samples": len(model.positions),
                  "checksum": float(np.sum(model.positions)), "miss": outside.distance}))
"""


def test_a_model_is_built_once_then_loaded_from_the_disk_cache(tmp_path: Path) -> None:
    """Two processes on one cache folder: the first builds and saves, the second loads the same
    model. The costs are printed (noisy: the machine is shared)."""
    env = {**os.environ, "WBOSC_CACHE": str(tmp_path)}
    runs = [json.loads(subprocess.run([sys.executable, "-c", _BUILD_AND_QUERY], env=env, check=True,
                                      capture_output=True, text=True, timeout=600).stdout) for _ in range(2)]
    first, second = runs
    print(f"reach model g1 left_hand: first build {first['seconds']:.2f} s, load {second['seconds'] * 1e3:.0f} ms, "
          f"query {second['query_ms']:.2f} ms, refined miss {second['miss_query_ms']:.0f} ms, "
          f"{first['samples']} samples")
    assert (first["origin"], second["origin"]) == ("built", "disk")
    assert second["checksum"] == first["checksum"] and second["miss"] == first["miss"] > 0.3
    assert len(list((tmp_path / "reach").glob("g1-left_hand-*.npz"))) == 1
    assert second["seconds"] < first["seconds"]


# -- any robot ------------------------------------------------------------------------------------
TALOS = """\
name: talos
urdf: talos.urdf
root_body: base_link
contacts:
  left_foot: {body: left_sole_link, type: flat, size: [0.20, 0.10]}
  right_foot: {body: right_sole_link, type: flat, size: [0.20, 0.10]}
frames:
  right_hand: {body: gripper_right_base_link}
home: {leg_left_3_joint: -0.411354, leg_left_4_joint: 0.859395, leg_left_5_joint: -0.448041,
       leg_right_3_joint: -0.411354, leg_right_4_joint: 0.859395, leg_right_5_joint: -0.448041,
       arm_left_1_joint: 0.25847, arm_left_2_joint: 0.173046, arm_left_4_joint: -0.525366,
       arm_right_1_joint: -0.25847, arm_right_2_joint: -0.173046, arm_right_4_joint: -0.525366}
"""


@pytest.mark.parametrize("robot_name", ["icub", "talos"])
def test_the_model_works_on_robots_other_than_the_g1(robot_name: str, tmp_path: Path) -> None:
    """iCub (shipped) and Talos (example-robot-data, described here): the hand at home is within
    reach, a point 1.5 m in front of it is not, by about as much as the arm is too short."""
    if robot_name == "talos":  # its URDF's Gazebo plugin tags read as meshes to the description loader today: drop them
        urdf = load_robot("g1").urdf_path.parents[2] / "talos_data" / "robots" / "talos_reduced.urdf"
        text = re.sub(r"<gazebo\b.*?</gazebo>", "", re.sub(r"<!--.*?-->", "", urdf.read_text(), flags=re.S), flags=re.S)
        (tmp_path / "talos.urdf").write_text(text)
        (tmp_path / "talos.yaml").write_text(TALOS)
        robot = RobotModel(load_robot(tmp_path / "talos.yaml"))
    else:
        robot = RobotModel(load_robot(robot_name))
    model = reach_model(robot, "right_hand", ["left_foot", "right_foot"])
    assert model.stance == ("left_foot", "right_foot") and len(model.positions) > 1000
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, home_configuration(robot.model, data, robot.robot))
    hand = data.oMf[robot.model.getFrameId("right_hand")].translation.copy()
    near = model.point_miss(hand, REACH_TOLERANCE)
    assert near.distance <= REACH_TOLERANCE
    far = model.point_miss(hand + [1.5, 0.0, 0.0], REACH_TOLERANCE)
    assert_achieves(model, far)
    assert 0.5 < far.distance < 1.5
