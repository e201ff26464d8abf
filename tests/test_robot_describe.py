"""``wbosc describe ROBOT [--json]`` and ``wbosc validate --robot FILE``: a robot description's
summary, and the mistakes a new description typically makes, each at ``file:line:col``.

The summary is checked against the model and the plant it comes from; each mistake is made in a
copy of the G1's description (or in the small biped's URDF) and must be reported where it is.
"""

from __future__ import annotations

import json
import subprocess
from pathlib import Path

import numpy as np
import pytest
from console import WBOSC
from urdf_samples import biped_urdf, write_biped

from wbosc.controller.robot_description import ROBOTS_DIR, load_robot
from wbosc.controller.robot_model import RobotModel
from wbosc.controller.robot_report import describe_robot


def test_describe_json_gives_what_a_skill_writer_needs() -> None:
    run = subprocess.run([*WBOSC, "describe", "g1", "--json"], capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stderr
    report = json.loads(run.stdout)
    assert report["ok"] is True and report["problems"] == []
    robot = report["robot"]
    model = RobotModel(load_robot("g1"))
    assert robot["mass"] == pytest.approx(model.total_mass, abs=1e-4)
    assert set(robot["frames"]) == {"pelvis", "torso", "head", "left_hand", "right_hand", "right_tool", "left_foot",
                                    "right_foot"}
    assert robot["frames"]["left_foot"]["position"][2] == pytest.approx(0.0, abs=1e-3)  # on the floor at home
    assert robot["root"]["fallen_below"] == pytest.approx(0.6 * robot["root"]["height"], abs=1e-3)
    assert [joint["name"] for joint in robot["joints"]] == model.joint_names
    knee = robot["joints"][model.joint_index("left_knee_joint")]
    assert (knee["lower"], knee["upper"], knee["effort"], knee["home"]) == pytest.approx((-0.0873, 2.8798, 139.0, 0.5))
    assert robot["contacts"]["left_foot"]["size"] == [0.17, 0.05]
    assert robot["contacts"]["left_foot"]["normal"] == pytest.approx([0.0, 0.0, 1.0], abs=1e-3)
    assert robot["contacts"]["left_hand"]["type"] == "point"
    gaze = robot["gaze"]  # the G1's camera looks 48 degrees down
    assert gaze["frame"] == "head" and np.degrees(np.arcsin(-gaze["home_direction"][2])) == pytest.approx(47.6, abs=0.5)
    text = subprocess.run([*WBOSC, "describe", "g1"], capture_output=True, text=True, timeout=300)
    assert text.returncode == 0 and "frames (home" in text.stdout and "left_knee_joint" in text.stdout
    assert "gaze: frame head" in text.stdout


def broken_g1(tmp_path: Path, old: str, new: str) -> tuple[Path, int]:
    """A copy of g1.yaml with ``old`` replaced, and the line where ``new`` begins."""
    text = (ROBOTS_DIR / "g1.yaml").read_text()
    assert old in text
    broken = text.replace(old, new, 1)
    path = tmp_path / "g1.yaml"
    path.write_text(broken)
    return path, broken[:broken.index(new)].count("\n") + 1


MISTAKES = [  # what, text of g1.yaml, its replacement, severity, what the message says
    ("a frame on a link that does not exist", "  torso:       {body: torso_link}",
     "  torso:       {body: torso_lnk}", "error", "frames.torso.body: 'torso_lnk' is not a link of the URDF; "
                                                  "did you mean 'torso_link'?"),
    ("a sole centre at the ankle", "    center: [0.035, 0.0, -0.035]\n    size: [0.17, 0.05]",
     "    center: [0.035, 0.0, 0.0]\n    size: [0.17, 0.05]", "error", "the sole centre is 3.5 cm above the floor"),
    ("a sole larger than the foot", "    size: [0.17, 0.05]", "    size: [0.30, 0.05]", "error",
     "the sole rectangle reaches 6.0 cm beyond the bottom of the foot"),
    ("a sole normal along the leg", "    size: [0.17, 0.05]", "    rpy: [1.5708, 0, 0]\n    size: [0.17, 0.05]",
     "error", "the contact's z axis is 90 deg from the floor's normal"),
    ("a home angle beyond the stop", "  left_knee_joint: 0.5", "  left_knee_joint: 3.5", "error",
     "home.left_knee_joint: left_knee_joint at 3.5 rad is outside its range [-0.087267, 2.8798]"),
    ("a home angle at the stop", "  left_knee_joint: 0.5", "  left_knee_joint: 2.8798", "warning",
     "left_knee_joint rests at its upper stop at home"),
    ("a gaze axis backwards", "gaze_axis: [1.0, 0.0, 0.0]", "gaze_axis: [-1.0, 0.0, 0.0]", "warning",
     "at home the gaze axis looks backwards"),
]


@pytest.mark.parametrize(("what", "old", "new", "severity", "says"), MISTAKES, ids=[m[0] for m in MISTAKES])
def test_a_typical_mistake_is_reported_where_it_is(tmp_path: Path, what: str, old: str, new: str, severity: str,
                                                   says: str) -> None:
    path, line = broken_g1(tmp_path, old, new)
    report = describe_robot(path)
    found = [f for f in report.findings if says in f.message]
    assert len(found) == 1, [str(f) for f in report.findings]
    assert found[0].severity == severity and found[0].position.startswith(f"{path}:{line}:"), str(found[0])
    assert (report.errors != []) is (severity == "error")


def test_every_frame_on_a_missing_link_is_reported_at_once(tmp_path: Path) -> None:
    text = (ROBOTS_DIR / "g1.yaml").read_text().replace("{body: torso_link}", "{body: torso_lnk}").replace(
        "{body: left_rubber_hand, position", "{body: left_hand_link, position")
    (tmp_path / "g1.yaml").write_text(text)
    report = describe_robot(tmp_path / "g1.yaml")
    assert report.summary is None
    messages = [str(f) for f in report.errors]
    assert len(messages) == 2 and "'torso_lnk' is not a link" in messages[0] and "'left_hand_link'" in messages[1]


def test_a_degenerate_inertia_is_reported_at_its_urdf_line(tmp_path: Path) -> None:
    """The biped's left leg with mass and a zero inertia tensor: at the URDF's ``<inertia>``; with
    ``minimum_inertia`` in the description it is repaired on both sides and no longer reported."""
    urdf = biped_urdf().replace('<mass value="1.0"/>'
                                '<inertia ixx="0.008" ixy="0" ixz="0" iyy="0.008" iyz="0" izz="0.001"/>',
                                '<mass value="1.0"/><inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>', 1)
    description = write_biped(tmp_path, urdf)
    line = next(n for n, text in enumerate(urdf.splitlines(), 1) if 'ixx="0" ixy' in text)
    column = urdf.splitlines()[line - 1].index("<inertia") + 1
    report = describe_robot(description)
    assert [str(f) for f in report.errors] == [
        f"{tmp_path / 'biped.urdf'}:{line}:{column}: error: link 'left_leg' has 1 kg but a degenerate inertia "
        "(principal moments 0, 0, 0 kg m^2, with the links fixed to it): MuJoCo refuses it; fix the URDF or set "
        "`minimum_inertia: 1.0e-6` in the description (both sides get it)"]
    description.write_text(description.read_text() + "minimum_inertia: 1.0e-6\n")
    assert describe_robot(description).errors == []


def test_validate_robot_prints_the_problems_and_fails(tmp_path: Path) -> None:
    path, line = broken_g1(tmp_path, "    size: [0.17, 0.05]", "    size: [0.30, 0.05]")
    run = subprocess.run([*WBOSC, "validate", "--robot", str(path)], capture_output=True, text=True,
                         timeout=300)
    assert run.returncode == 1
    assert run.stderr.startswith(f"{path}:{line}:5: error: contacts.left_foot.size: the sole rectangle reaches"), \
        run.stderr
    good = subprocess.run([*WBOSC, "validate", "--robot", "talos"], capture_output=True, text=True,
                          timeout=300)
    assert good.returncode == 0 and good.stdout == "talos: ok\n", good.stderr


@pytest.mark.parametrize(("written", "suggested"), [
    ("left_hand_link", "left_hand"),  # a named frame, not the link 'left_knee_link' that scores higher
    ("right_foot_link", "right_foot"),
    ("left_knee_lnk", "left_knee_link"),  # no named frame is close: the link
])
def test_did_you_mean_ranks_the_robots_named_frames_first(tmp_path: Path, written: str, suggested: str) -> None:
    from wbosc.behaviors.format.loader import check_skill

    skill = tmp_path / "wave.yaml"
    skill.write_text(f"""\
name: wave
robot: g1
states:
  wave:
    contacts: [left_foot, right_foot]
    tasks:
      - {{name: com, type: com}}
      - {{name: hand, type: position, frame: {written}, goal: [0.3, 0.2, 1.0]}}
initial_state: wave
""")
    _, problems = check_skill(skill)
    assert [p.hint for p in problems if "unknown frame" in p.message] == [f"did you mean '{suggested}'?"]
