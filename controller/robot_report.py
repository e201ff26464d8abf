"""``wbosc describe ROBOT``: what a robot description gives a skill writer, and what it gets wrong.

The summary is read from the plant and the model built from the description, at home: total mass,
centre of mass, the root body and the height below which it counts as fallen, every named frame
with its home position and orientation (world frame), every actuated joint with its range, effort
limit and home angle, every contact with its surface (sole rectangle, normal), the gaze frame and
axis with the direction it looks at home. The checks are :mod:`wbosc.controller.robot_checks`'s.
``wbosc validate --robot FILE`` prints the findings only. Exit code: 1 when there are errors.
"""

from __future__ import annotations

import json
import sys
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pinocchio as pin

from wbosc.controller.description_yaml import RobotDescriptionError
from wbosc.controller.mujoco_plant import MujocoPlant
from wbosc.controller.robot_checks import (
    Finding,
    agreement_findings,
    balance_findings,
    contact_findings,
    findings_of,
    gaze_findings,
    home_findings,
    inertia_findings,
)
from wbosc.controller.robot_description import RobotDescription, load_robot
from wbosc.controller.robot_model import RobotModel
from wbosc.controller.xacro_expansion import is_xacro


@dataclass
class RobotReport:
    """A description's summary (None when the robot cannot be built) and its findings."""

    summary: dict | None
    findings: list[Finding] = field(default_factory=list)

    @property
    def errors(self) -> list[Finding]:
        return [finding for finding in self.findings if finding.severity == "error"]

    def as_json(self) -> dict:
        return {"ok": not self.errors, "robot": self.summary, "problems": [f.as_json() for f in self.findings]}


def describe_robot(name_or_path: str | Path) -> RobotReport:
    """Load, build and check a robot description; every problem becomes a finding."""
    try:
        robot = load_robot(name_or_path)
    except RobotDescriptionError as exc:
        return RobotReport(None, findings_of(exc))
    try:
        model = RobotModel(robot)
        findings = inertia_findings(robot, model) + home_findings(robot, model)
        if any(f.severity == "error" for f in findings):  # the plant would refuse the same
            return RobotReport(None, findings)
        plant = MujocoPlant(robot)
    except RobotDescriptionError as exc:
        return RobotReport(None, findings + findings_of(exc))
    findings += contact_findings(robot, plant)
    findings += balance_findings(robot, plant, model)
    findings += gaze_findings(robot, model)
    findings += agreement_findings(robot, plant, model)
    return RobotReport(_summary(robot, plant, model), findings)


def _rounded(values: np.ndarray, digits: int = 4) -> list[float]:
    return [round(float(v), digits) for v in values]


def _summary(robot: RobotDescription, plant: MujocoPlant, model: RobotModel) -> dict:
    q = plant.home_configuration()
    model.update(q, np.zeros(model.nv))
    home = model.home_joint_positions()
    frames = {}
    for name, frame in robot.frames.items():
        placement = model.frame_placement(name)
        frames[name] = {"body": frame.body, "position": _rounded(placement.translation),
                        "rpy": _rounded(pin.rpy.matrixToRpy(placement.rotation))}
    contacts = {}
    for name, contact in robot.contacts.items():
        placement = model.frame_placement(f"contact:{name}")
        entry: dict[str, object] = {"body": contact.body, "type": contact.kind,
                                    "center": _rounded(placement.translation)}
        if contact.kind == "flat":
            assert contact.size is not None  # flat contacts have a size
            entry |= {"size": _rounded(contact.size), "normal": _rounded(placement.rotation[:, 2]),
                      "sole_box": contact.sole_box}
        contacts[name] = entry
    joints = [{"name": name, "lower": round(float(model.lower_limits[i]), 4),
               "upper": round(float(model.upper_limits[i]), 4),
               "effort": round(float(model.effort_limits[i]), 3), "home": round(float(home[i]), 4)}
              for i, name in enumerate(model.joint_names)]
    gaze = None
    if model.model.existFrame("head"):
        gaze = {"frame": "head", "axis": _rounded(robot.gaze_axis),
                "home_direction": _rounded(model.frame_placement("head").rotation @ robot.gaze_axis)}
    kind = "mjcf" if robot.is_mjcf else "xacro" if is_xacro(robot.robot_file) else "urdf"
    com = model.com()
    return {
        "name": robot.name, "source": str(robot.source), "robot_file": str(robot.robot_file), "format": kind,
        "mass": round(model.total_mass, 4), "com": _rounded(com), "com_height": round(float(com[2]), 4),
        "root": {"body": robot.root_body, "height": round(float(q[2]), 4),
                 "fallen_below": round(plant.fallen_height, 4), "ground_links": list(robot.fall.ground_links)},
        "frames": frames, "joints": joints, "contacts": contacts, "gaze": gaze,
    }


def _vector(values: list[float]) -> str:
    return "[" + " ".join(f"{v:7.3f}" for v in values) + "]"


def format_summary(summary: dict) -> str:
    """The summary as text, one table per section."""
    lines = [f"{summary['name']}: {summary['source']}", f"  {summary['format']}: {summary['robot_file']}",
             f"mass {summary['mass']:.2f} kg, centre of mass at home {_vector(summary['com'])} "
             f"(height {summary['com_height']:.3f} m)",
             f"root body {summary['root']['body']} at {summary['root']['height']:.3f} m; fallen below "
             f"{summary['root']['fallen_below']:.3f} m or with a link on the floor that is not a foot"
             + (f" or one of {', '.join(summary['root']['ground_links'])}" if summary["root"]["ground_links"] else ""),
             "", "frames (home, world frame: position m, rpy rad):"]
    width = max(map(len, summary["frames"]), default=0)
    for name, frame in summary["frames"].items():
        lines.append(f"  {name:<{width}}  on {frame['body']:<28} {_vector(frame['position'])}  "
                     f"rpy {_vector(frame['rpy'])}")
    lines += ["", "joints (range rad, effort N m, home rad):"]
    width = max((len(j["name"]) for j in summary["joints"]), default=0)
    for joint in summary["joints"]:
        lines.append(f"  {joint['name']:<{width}}  [{joint['lower']:8.4f} {joint['upper']:8.4f}]  "
                     f"{joint['effort']:8.2f}  {joint['home']:8.4f}")
    lines += ["", "contacts (home, world frame):"]
    width = max(map(len, summary["contacts"]), default=0)
    for name, contact in summary["contacts"].items():
        text = f"  {name:<{width}}  {contact['type']:<5} on {contact['body']:<28} centre {_vector(contact['center'])}"
        if contact["type"] == "flat":
            text += (f"  sole {contact['size'][0]:.3f} x {contact['size'][1]:.3f} m, "
                     f"normal {_vector(contact['normal'])}"
                     + (", sole box" if contact["sole_box"] else ""))
        lines.append(text)
    gaze = summary["gaze"]
    lines += ["", f"gaze: frame {gaze['frame']}, axis {_vector(gaze['axis'])} in the frame, at home looking along "
                  f"{_vector(gaze['home_direction'])}" if gaze
                  else "gaze: no 'head' frame (a gaze task needs `frame:`)"]
    return "\n".join(lines)


def run_describe(robot: str, as_json: bool = False, findings_only: bool = False) -> int:
    """``wbosc describe`` (``findings_only``: ``wbosc validate --robot``): print, return the exit code."""
    report = describe_robot(robot)
    if as_json:
        print(json.dumps(report.as_json(), indent=2))
    elif report.summary is not None and not findings_only:
        print(format_summary(report.summary))
    if not as_json:
        for finding in report.findings:
            print(finding, file=sys.stderr)
        if findings_only and not report.errors:
            warnings = len(report.findings)
            print(f"{robot}: ok" + (f" ({warnings} warning{'s' if warnings != 1 else ''})" if warnings else ""))
    return 1 if report.errors else 0
