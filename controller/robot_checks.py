"""What a new robot description typically gets wrong, found before a run (``wbosc describe``).

Each check returns :class:`Finding`s placed at ``file:line:col``: in the description YAML (the
key at fault) or in the URDF (the element at fault). Errors make the robot unusable or its model
wrong; warnings are likely mistakes.

* a link with a degenerate inertia (mass with a principal moment of zero, moments that no rigid
  body has, a moving link that carries no mass at all), unless ``minimum_inertia`` repairs it;
* a home angle outside its joint's range or at a stop;
* a foot's contact off its sole: the sole centre above or below the floor at home, the contact's
  z axis not the floor's normal, the sole rectangle beyond the foot's collision geometry (or
  covering little of it); a contact whose centre is away from any collision geometry of its body;
* the centre of mass at home outside the feet's support polygon;
* no ``head`` frame for the gaze, or a gaze axis that looks backwards or straight up or down;
* plant (MuJoCo) and model (Pinocchio) that disagree on the dynamics.
A frame, contact or collision box on a link that does not exist is refused by the loader itself
(:func:`~wbosc.controller.robot_description.load_robot`, every one of them at once).
"""

from __future__ import annotations

import re
from dataclasses import dataclass

import mujoco
import numpy as np
from scipy.spatial import ConvexHull

from wbosc.controller.description_yaml import RobotDescriptionError
from wbosc.controller.model_agreement import dynamics_disagreement
from wbosc.controller.mujoco_plant import MujocoPlant
from wbosc.controller.robot_description import ContactSurface, RobotDescription
from wbosc.controller.robot_model import RobotModel

#: How far (m) a foot's sole centre may be from the floor at home, and a rectangle beyond its foot.
SOLE_TOLERANCE = 0.01
#: How far (degrees) a foot contact's z axis may tilt from the floor's normal at home.
NORMAL_TOLERANCE_DEG = 10.0
#: Below this share of the foot's footprint, a sole rectangle is reported as small.
SOLE_COVERAGE = 0.5
#: Largest plant/model difference (mass matrix, bias forces, CoM) that is rounding, not a mismatch.
AGREEMENT_TOLERANCE = 1e-8
_POSITION = re.compile(r"^(.*?:\d+:\d+): (.*)$", re.S)


@dataclass(frozen=True)
class Finding:
    """One problem of a robot description: where (``file:line:col``, or a file), how bad, what."""

    position: str
    severity: str  # "error" | "warning"
    message: str

    def __str__(self) -> str:
        return f"{self.position}: {self.severity}: {self.message}"

    def as_json(self) -> dict:
        file, line, col = self.position, 0, 0
        match = re.match(r"^(.*):(\d+):(\d+)$", self.position)
        if match:
            file, line, col = match.group(1), int(match.group(2)), int(match.group(3))
        return {"file": file, "line": line, "col": col, "severity": self.severity, "message": self.message}


def findings_of(error: RobotDescriptionError) -> list[Finding]:
    """The loader's error (one line per problem, each ``file:line:col: key: message``) as findings."""
    findings = []
    for line in str(error).splitlines() or [str(error)]:
        match = _POSITION.match(line)
        if match is None:  # a message without a line: "file: message"
            file, _, message = line.partition(": ")
            findings.append(Finding(file, "error", message or line))
        else:
            findings.append(Finding(match.group(1), "error", match.group(2)))
    return findings


def _at(robot: RobotDescription, *keys: object) -> tuple[str, str]:
    """The position of a description key and its dotted name."""
    position = robot.positions.position(*keys) if robot.positions else str(robot.source)
    return position, ".".join(str(key) for key in keys)


# -- before the plant: inertias and home names -------------------------------------------------
def inertia_findings(robot: RobotDescription, model: RobotModel) -> list[Finding]:
    """Moving bodies (a link with everything fixed to it, as both sides fuse them) without mass or
    with an inertia MuJoCo refuses or no rigid body has, after the ``minimum_inertia`` repair;
    placed at the URDF link that moves (an MJCF's own checks are MuJoCo's, at its file)."""
    findings = []
    urdf = robot.urdf
    for joint in range(1, model.model.njoints):
        inertia = model.model.inertias[joint]
        name = str(model.model.names[joint])
        link = robot.root_body if joint == 1 else urdf.joints[name].child if urdf else name
        where = str(robot.robot_file)
        if urdf is not None:
            inertial = urdf.links[link].inertial
            where = urdf.line_position(inertial.line, "inertia") if inertial else urdf.line_position(
                urdf.links[link].line, "link")
        moments = np.linalg.eigvalsh(inertia.inertia)
        if not inertia.mass > 0:
            findings.append(Finding(where, "error", (
                f"link '{link}' moves but has no mass (with the links fixed to it): MuJoCo refuses it and the mass "
                "matrix is singular; give it an <inertial>")))
        elif moments[0] <= 1e-12:
            findings.append(Finding(where, "error", (
                f"link '{link}' has {inertia.mass:g} kg but a degenerate inertia (principal moments "
                f"{', '.join(f'{m:.3g}' for m in moments)} kg m^2, with the links fixed to it): MuJoCo refuses it; fix "
                "the URDF or set `minimum_inertia: 1.0e-6` in the description (both sides get it)")))
        elif moments[0] + moments[1] < moments[2] * (1 - 1e-6):
            findings.append(Finding(where, "error", (
                f"link '{link}': principal moments {', '.join(f'{m:.3g}' for m in moments)} kg m^2 break the triangle "
                "inequality (the two smaller must add up to at least the largest): no rigid body has them")))
    return findings


def home_findings(robot: RobotDescription, model: RobotModel) -> list[Finding]:
    """Home angles naming no joint, outside their joint's range, or at a stop."""
    findings = []
    home = dict.fromkeys(model.joint_names, 0.0) | robot.home
    for name, angle in home.items():
        where, key = _at(robot, "home", name) if name in robot.home else _at(robot, "home")
        if name not in model.joint_names:
            findings.append(Finding(where, "error", f"{key}: '{name}' is not an actuated joint of the robot"))
            continue
        index = model.joint_index(name)
        low, high = model.lower_limits[index], model.upper_limits[index]
        if not low <= angle <= high:
            findings.append(Finding(where, "error", f"{key}: {name} at {angle:g} rad is outside its range "
                                                    f"[{low:g}, {high:g}]"))
        elif min(angle - low, high - angle) < 1e-3:
            stop = "lower" if angle - low < high - angle else "upper"
            unlisted = "" if name in robot.home else " (not listed: 0)"
            findings.append(Finding(where, "warning", (
                f"{key}: {name} rests at its {stop} stop at home{unlisted}; the joint-limit attractor engages "
                f"from the start: give it an angle inside [{low:g}, {high:g}]")))
    return findings


# -- on the plant at home ----------------------------------------------------------------------
def _geom_points(model: mujoco.MjModel, data: mujoco.MjData, geom: int) -> np.ndarray:
    """World points of a geom's surface extent: a mesh's vertices, a box's corners, a sphere's or
    capsule's extreme points along its axes."""
    position, rotation = data.geom_xpos[geom], data.geom_xmat[geom].reshape(3, 3)
    size = model.geom_size[geom]
    kind = model.geom_type[geom]
    if kind == mujoco.mjtGeom.mjGEOM_MESH:
        mesh = model.geom_dataid[geom]
        start, count = model.mesh_vertadr[mesh], model.mesh_vertnum[mesh]
        local = model.mesh_vert[start:start + count]
    elif kind == mujoco.mjtGeom.mjGEOM_BOX:
        local = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)]) * size
    else:  # sphere, capsule, cylinder, ellipsoid: the centres of its bounding box's faces
        half = {mujoco.mjtGeom.mjGEOM_SPHERE: size[[0, 0, 0]], mujoco.mjtGeom.mjGEOM_ELLIPSOID: size,
                mujoco.mjtGeom.mjGEOM_CAPSULE: np.array([size[0], size[0], size[0] + size[1]])}.get(
                    kind, np.array([size[0], size[0], size[1]]))
        local = np.vstack([np.diag(half), -np.diag(half)])
    return position + local @ rotation.T


def _collision_points(plant: MujocoPlant, body: int) -> np.ndarray:
    model = plant.model
    points = [_geom_points(model, plant.data, g) for g in range(model.ngeom)
              if model.geom_bodyid[g] == body and model.geom_contype[g]]
    return np.vstack(points) if points else np.zeros((0, 3))


def _contact_pose(plant: MujocoPlant, contact: ContactSurface) -> tuple[np.ndarray, np.ndarray]:
    position, rotation = plant.link_pose(contact.body)
    return position + rotation @ contact.center, rotation @ contact.rotation


def contact_findings(robot: RobotDescription, plant: MujocoPlant) -> list[Finding]:
    """Feet whose contact is off the sole at home, contacts away from their body's geometry."""
    plant.reset()
    feet = {int(plant.model.geom_bodyid[g]) for g in plant.foot_geoms}
    findings = []
    for contact in robot.contacts.values():
        body = plant.link_body(contact.body)[0]
        points = _collision_points(plant, body)
        if not len(points):
            where, key = _at(robot, "contacts", contact.name, "body")
            findings.append(Finding(where, "error", f"{key}: '{contact.body}' has no collision geometry: the contact "
                                                    "can never touch anything (add one with collision_boxes)"))
            continue
        centre, rotation = _contact_pose(plant, contact)
        local = (points - centre) @ rotation  # in the contact frame
        if contact.kind == "flat" and body in feet:
            findings += _sole_findings(robot, contact, centre, rotation, local)
        else:
            low, high = local.min(axis=0), local.max(axis=0)
            outside = float(np.linalg.norm(np.maximum(0.0, np.maximum(low, -high))))
            if outside > SOLE_TOLERANCE:
                where, key = _at(robot, "contacts", contact.name, "center")
                findings.append(Finding(where, "warning", (
                    f"{key}: the contact point lies {100 * outside:.1f} cm outside the collision geometry of "
                    f"'{contact.body}': it touches nothing there")))
    return findings


def _sole_findings(robot: RobotDescription, contact: ContactSurface, centre: np.ndarray, rotation: np.ndarray,
                   local: np.ndarray) -> list[Finding]:
    """A foot's sole at home: its centre on the floor, its normal the floor's, its rectangle on the
    foot's bottom (``local``: the foot's collision points in the contact frame)."""
    findings = []
    if abs(centre[2]) > SOLE_TOLERANCE:
        where, key = _at(robot, "contacts", contact.name, "center")
        side = "above" if centre[2] > 0 else "below"
        findings.append(Finding(where, "error", (
            f"{key}: the sole centre is {100 * abs(centre[2]):.1f} cm {side} the floor at home, where the foot's "
            "lowest point touches it: it should lie on the sole's bottom face")))
    tilt = float(np.degrees(np.arccos(np.clip(rotation[2, 2], -1.0, 1.0))))
    if tilt > NORMAL_TOLERANCE_DEG:
        where, key = _at(robot, "contacts", contact.name, "rpy")
        findings.append(Finding(where, "error", (
            f"{key}: the contact's z axis is {tilt:.0f} deg from the floor's normal at home; it must point from the "
            "floor into the foot (check the contact's rpy)")))
    if contact.sole_box:  # the rectangle is the foot's geometry
        return findings
    bottom = local[local[:, 2] < local[:, 2].min() + SOLE_TOLERANCE]
    low, high = bottom[:, :2].min(axis=0), bottom[:, :2].max(axis=0)
    assert contact.size is not None  # a flat contact (the caller's test), which has a size
    half = 0.5 * contact.size
    beyond = float(max(np.max(low - (-half)), np.max(half - high), 0.0))
    where, key = _at(robot, "contacts", contact.name, "size")
    spans = f"x [{low[0]:.3f}, {high[0]:.3f}], y [{low[1]:.3f}, {high[1]:.3f}] m in the contact frame"
    if beyond > SOLE_TOLERANCE:
        findings.append(Finding(where, "error", (
            f"{key}: the sole rectangle reaches {100 * beyond:.1f} cm beyond the bottom of the foot's collision "
            f"geometry ({spans}): the controller would put the CoP where the foot does not touch")))
    elif contact.size.prod() < SOLE_COVERAGE * np.prod(high - low):
        findings.append(Finding(where, "warning", (
            f"{key}: the sole rectangle covers {100 * contact.size.prod() / np.prod(high - low):.0f} % of the "
            f"foot's bottom ({spans}): balance is kept within a smaller support than the foot has")))
    return findings


def balance_findings(robot: RobotDescription, plant: MujocoPlant, model: RobotModel) -> list[Finding]:
    """The centre of mass at home outside the feet's support polygon."""
    feet = {int(plant.model.geom_bodyid[g]) for g in plant.foot_geoms}
    corners = []
    for contact in robot.contacts.values():
        if contact.kind == "flat" and plant.link_body(contact.body)[0] in feet:
            centre, rotation = _contact_pose(plant, contact)
            assert contact.size is not None  # flat contacts have a size
            half = 0.5 * contact.size
            corners += [centre + rotation @ np.array([x * half[0], y * half[1], 0.0]) for x in (-1, 1) for y in (-1, 1)]
    if len(corners) < 3:
        return []
    q = plant.home_configuration()
    model.update(q, np.zeros(model.nv))
    com = model.com()[:2]
    hull = ConvexHull(np.array(corners)[:, :2])
    outside = float(np.max(hull.equations[:, :2] @ com + hull.equations[:, 2]))  # > 0: outside by that much
    if outside <= 0.0:
        return []
    where, key = _at(robot, "home")
    return [Finding(where, "warning", (
        f"{key}: the centre of mass at home is {100 * outside:.1f} cm outside the feet's support polygon: the robot "
        "starts falling (check the home posture and the contacts' sole rectangles)"))]


def gaze_findings(robot: RobotDescription, model: RobotModel) -> list[Finding]:
    """No ``head`` frame for gaze tasks, or a gaze axis that does not look ahead at home."""
    where, key = _at(robot, "gaze_axis")
    if not model.model.existFrame("head"):
        return [Finding(where, "warning", "no frame named 'head': a gaze task then needs `frame:`; add a `head` frame "
                                          "(e.g. on the camera's link) to give gaze tasks their default")]
    direction = model.frame_placement("head").rotation @ robot.gaze_axis
    forward = np.array([1.0, 0.0, 0.0])  # every robot faces +x at home (home_base_rpy turns it so)
    if abs(direction[2]) > 0.95:
        return [Finding(where, "warning", f"{key}: at home the gaze axis looks straight "
                                          f"{'up' if direction[2] > 0 else 'down'} "
                                          f"({_vector(direction)}): check the axis in the head frame")]
    if direction @ forward < 0.0:
        return [Finding(where, "warning", f"{key}: at home the gaze axis looks backwards ({_vector(direction)}; robots "
                                          "face +x at home): check the axis in the head frame")]
    return []


def agreement_findings(robot: RobotDescription, plant: MujocoPlant, model: RobotModel) -> list[Finding]:
    """Plant and model that disagree on the mass matrix, the bias forces or the centre of mass."""
    disagreement = dynamics_disagreement(plant, model)
    if disagreement.largest() <= AGREEMENT_TOLERANCE:
        return []
    return [Finding(str(robot.robot_file), "error", (
        f"the plant (MuJoCo) and the controller's model (Pinocchio) disagree: mass matrix by "
        f"{disagreement.mass_matrix:.2g}, bias forces by {disagreement.bias:.2g}, CoM by {disagreement.com:.2g} m; "
        "the robot file uses something one of them does not read"))]


def _vector(values: np.ndarray) -> str:
    return "[" + ", ".join(f"{v:.3f}" for v in values) + "]"
