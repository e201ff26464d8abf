"""Robot description files: everything robot-specific, as data.

A robot description (``controller/robots/<name>.yaml``, or any YAML file next to a user's
skills) names the robot file (URDF, xacro or MJCF), the contact surfaces with their sole
rectangles, the named operational frames, the gaze axis, the home posture, when the robot counts
as fallen and the workspace where goals set live may lie. The plant (MuJoCo) and the model
(Pinocchio) are both built from it, so adding a robot means adding one YAML file, never editing
code. ``wbosc describe ROBOT`` prints what a description gives and checks it.

Keys: ``name``; ``urdf`` or ``mjcf``; ``root_body`` (the link that gets the free joint);
``armature`` (kg m², default: the robot file's, 0 for a URDF); ``minimum_inertia`` (kg m²,
default 0: no repair); ``friction_coefficient`` (default 0.8); ``contacts`` (name -> ``body``,
``type`` flat | point, ``center``, ``size`` [x, y] of a flat sole, ``sole_box``);
``collision_boxes`` (link -> ``center``, ``size``, ``rpy``); ``frames`` (name -> ``body``,
``position``, ``rpy``); ``gaze_axis``; ``home`` (joint -> angle); ``home_base_rpy`` (the base's
orientation at home, default level: e.g. a yaw of pi for a robot whose root frame has x pointing
backwards, so that it faces +x like the others); ``workspace`` (``box: {min, max}`` and
``com_height: [low, high]``, world frame, m: where goals set live may lie; default unbounded);
``mimic_joints`` (``refuse`` (default) | ``fixed`` | ``independent``, see
:mod:`wbosc.controller.urdf_file`); ``fall`` (``root_height``: the fraction of the root body's home
height below which the robot has fallen, default 0.6; ``ground_links``: links besides the feet
that may touch the floor, default none).

``urdf:`` (a URDF, or a xacro file ``*.xacro`` expanded with ``args: {name: value}``, see
:mod:`wbosc.controller.xacro_expansion`) or ``mjcf:`` (MuJoCo's XML, see
:mod:`wbosc.controller.mjcf_robot`) is either a file (a path string, or ``{path: ...}``),
relative to the description file, or a file inside an installed package (``{package:
example-robot-data, path: ...}``, a cmeel wheel's ``share`` folder). The URDF is read with an XML
parser (:mod:`wbosc.controller.urdf_file`): Gazebo, transmission and ros2_control blocks and
comments are ignored. Mesh references are resolved by :meth:`RobotDescription.mesh_path`
whatever their form: ``package://NAME/rest``, ``package:///rest``, ``file://``, absolute, or
relative to the URDF's folder.

Dynamics the two sides must share: ``armature`` (rotor inertia on every hinge, both sides) and
``minimum_inertia`` (a link with mass whose URDF inertia has a principal moment below it, e.g.
iCub's massive but inertia-less ankle links that MuJoCo refuses, gets that moment, on both
sides: both are built from :meth:`RobotDescription.urdf_text`). The URDF's ``<dynamics damping
friction>`` (an MJCF's damping, friction loss, springs) is *not* used by either side: the
controller's model has no joint damping or friction, so the plant does not simulate them either.
"""

from __future__ import annotations

import difflib
import sys
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import TypeGuard
from urllib.parse import unquote

import numpy as np
import yaml

from wbosc.controller.description_yaml import (  # RobotDescriptionError: imported from here by all
    KeyPositions,
    RobotDescriptionError,
    error_position,
    read_description_yaml,
)
from wbosc.controller.rotations import rpy_to_matrix
from wbosc.controller.urdf_file import MIMIC_POLICIES, UrdfDocument
from wbosc.controller.xacro_expansion import expand_xacro, is_xacro

ROBOTS_DIR = Path(__file__).parent / "robots"


@dataclass(frozen=True)
class ContactSurface:
    """A body that can support the robot: a flat sole rectangle (6 constraints) or a point (3).

    ``center`` is the nominal centre of pressure in the body frame (the virtual-linkage anchor of
    Eq 18); ``rotation`` orients the contact frame in the body frame: for a flat contact its z axis
    is the inward normal of the surface (pointing from the support into the body) and ``size`` the
    surface's extent along its x and y axes. A sole is axis-aligned (identity); a palm, the face of
    a hand's collision box, is not. A point contact's frame orientation is unused: its normal comes
    from the surface it touches (the support, see ``controller.contact_supports``).
    """

    name: str
    body: str
    kind: str
    center: np.ndarray
    size: np.ndarray | None = None
    rotation: np.ndarray = field(default_factory=lambda: np.eye(3))
    #: Flat contacts only: the plant replaces the body's collision geometry by a box of the
    #: sole rectangle whose bottom face holds ``center`` (for feet whose meshes are domed).
    sole_box: bool = False

    @property
    def dim(self) -> int:
        """Number of constraint rows this contact adds to J_s (Eq 5)."""
        return 6 if self.kind == "flat" else 3


@dataclass(frozen=True)
class FrameSpec:
    """A named operational frame: a body plus a fixed placement in that body's frame."""

    name: str
    body: str
    position: np.ndarray
    rotation: np.ndarray


@dataclass(frozen=True)
class CollisionBox:
    """A box collision geometry added to a link (centre, full size, rotation in the link frame)."""

    link: str
    center: np.ndarray
    size: np.ndarray
    rotation: np.ndarray


@dataclass(frozen=True)
class Workspace:
    """Where goals set live may lie (world frame): points in the box ``low``..``high`` (m), the
    centre of mass at a height in ``com_height``. Without a ``workspace:`` entry: unbounded."""

    low: np.ndarray = field(default_factory=lambda: np.full(3, -np.inf))
    high: np.ndarray = field(default_factory=lambda: np.full(3, np.inf))
    com_height: tuple[float, float] = (-np.inf, np.inf)


@dataclass(frozen=True)
class FallDetection:
    """When the plant reports a fall: the root body below ``root_height`` times its height at
    home, or a robot link touching the floor that is neither a foot nor one of ``ground_links``.

    A fraction of the home height rather than a height in metres, so that one default fits a 1 m
    iCub and a 1.7 m Talos (0.6: 0.46 m for the G1, whose threshold was a fixed 0.45 m)."""

    root_height: float = 0.6
    ground_links: tuple[str, ...] = ()


@dataclass(frozen=True)
class RobotDescription:
    """Parsed robot description; paths are absolute.

    ``robot_file`` is the file the description names: a URDF, a xacro file (``urdf`` then holds
    its expansion) or an MJCF file (``urdf`` is None: see :mod:`wbosc.controller.mjcf_robot`)."""

    name: str
    source: Path
    robot_file: Path
    #: the parsed URDF (a xacro file's expansion); None for an MJCF robot
    urdf: UrdfDocument | None
    #: the installed package the robot file comes from ("" for a plain file)
    package: str
    root_body: str
    #: rotor inertia on every hinge (kg m^2), the same on both sides; None: as the robot file says
    #: (a URDF has none: 0; an MJCF file's own per-joint armature)
    armature: float | None
    friction_coefficient: float
    contacts: dict[str, ContactSurface]
    frames: dict[str, FrameSpec]
    gaze_axis: np.ndarray
    home: dict[str, float] = field(default_factory=dict)
    collision_boxes: tuple[CollisionBox, ...] = ()
    minimum_inertia: float = 0.0
    home_base_rpy: np.ndarray = field(default_factory=lambda: np.zeros(3))
    workspace: Workspace = field(default_factory=Workspace)
    #: what to make of the URDF's mimic joints (:data:`~wbosc.controller.urdf_file.MIMIC_POLICIES`)
    mimic_joints: str = "refuse"
    fall: FallDetection = field(default_factory=FallDetection)
    #: where each key of the description file is written (``positions.at("contacts", "left_foot")``)
    positions: KeyPositions | None = None

    @property
    def is_mjcf(self) -> bool:
        """Whether the robot comes from an MJCF file (else from a URDF)."""
        return self.urdf is None

    @property
    def urdf_path(self) -> Path:
        """The URDF (or xacro) file of a URDF robot."""
        if self.urdf is None:
            raise RobotDescriptionError(f"{self.source}: robot '{self.name}' is an MJCF robot: it has no URDF")
        return self.robot_file

    def mesh_path(self, reference: str) -> Path:
        """The file a URDF mesh reference names, as an absolute path.

        ``package://NAME/rest`` and ``package:///rest`` (no package name): ``rest`` in the
        installed package ``NAME`` (a cmeel wheel's share folder), else under the URDF's folder or
        one of its parents, with or without ``NAME``; ``file://`` URIs and plain paths relative to
        the URDF's folder. Raises RobotDescriptionError naming the reference
        when no file exists."""
        folder = self.robot_file.parent
        if reference.startswith("package://"):
            rest = reference[len("package://"):].lstrip("/")
            package, _, inside = rest.partition("/")
            roots = [folder, *folder.parents]
            candidates = [root / tail for root in roots for tail in (rest, inside) if tail]
            share = _package_share(package)
            if share is not None:  # an installed package of that name
                candidates.insert(0, share / inside)
        elif reference.startswith("file://"):
            candidates = [Path(unquote(reference[len("file://"):]))]
        else:
            candidates = [folder / reference]
        for candidate in candidates:
            if candidate.is_file():
                return candidate.resolve()
        raise RobotDescriptionError(
            f"{self.robot_file}: mesh '{reference}' not found (looked in the installed packages, the URDF's "
            "folder and its parents); put the meshes next to the URDF or install the package that ships them")

    def urdf_text(self, mesh_file: Callable[[Path], Path] = lambda path: path,
                  mujoco_compiler: dict[str, str] | None = None) -> str:
        """The URDF both the plant and the model are built from
        (:meth:`~wbosc.controller.urdf_file.UrdfDocument.robot_text`): links, joints and
        materials only, every mesh reference an absolute path (:meth:`mesh_path`, then
        ``mesh_file``, e.g. a format MuJoCo reads), principal moments of inertia at least
        ``minimum_inertia``, mimic joints as ``mimic_joints`` says."""
        return self.urdf_document().robot_text(
            mesh_file=lambda reference: str(mesh_file(self.mesh_path(reference))),
            minimum_inertia=self.minimum_inertia, mimic=self.mimic_joints, mujoco_compiler=mujoco_compiler)

    def urdf_document(self) -> UrdfDocument:
        """The parsed URDF; RobotDescriptionError for an MJCF robot."""
        if self.urdf is None:
            raise RobotDescriptionError(f"{self.source}: robot '{self.name}' is an MJCF robot: it has no URDF")
        return self.urdf


def _package_share(package: str) -> Path | None:
    """``<site-packages>/cmeel.prefix/share/<package>`` on sys.path (cmeel wheels), if installed."""
    for entry in sys.path if package else ():
        candidate = Path(entry) / "cmeel.prefix" / "share" / package
        if candidate.is_dir():
            return candidate
    return None


def _find_package_share(package: str, where: str) -> Path:
    """The installed package's share folder; RobotDescriptionError when it is not installed."""
    share = _package_share(package)
    if share is not None:
        return share
    raise RobotDescriptionError(
        f"{where}: package '{package}' not found on sys.path; install it with `pip install {package}`"
    )


def _robot_file(raw: dict, path: Path, at: Callable[..., str]) -> tuple[Path, str, UrdfDocument | None, _Links]:
    """The robot file the description names (``urdf:`` or ``mjcf:``, a path or ``{path, package,
    args}``): its absolute path, its package, the parsed URDF (a xacro file expanded with
    ``args``; None for MJCF) and the names of its links (MJCF: bodies)."""
    kinds = [kind for kind in ("urdf", "mjcf") if kind in raw]
    if not kinds:
        raise RobotDescriptionError(f"{at()}: missing key 'urdf' (a URDF or xacro file) or 'mjcf' (a MuJoCo XML file)")
    if len(kinds) > 1:
        raise RobotDescriptionError(f"{at('mjcf')}: one robot file: 'urdf' or 'mjcf', not both")
    kind = kinds[0]
    entry = raw[kind]
    if isinstance(entry, str):
        entry = {"path": entry}
    if not isinstance(entry, dict) or not isinstance(entry.get("path"), str):
        raise RobotDescriptionError(f"{at(kind)}: expected a file path or {{path: ..., package: ...}}")
    unknown = sorted(set(entry) - {"path", "package", "args"})
    if unknown:
        raise RobotDescriptionError(f"{at(kind, unknown[0])}: unknown key; expected path, package or args")
    package = str(entry.get("package") or "")
    if package:
        robot_file = _find_package_share(package, at(kind, "package")) / entry["path"]
    else:  # a plain file, relative to this description
        robot_file = (path.parent / Path(entry["path"]).expanduser()).resolve()
    if not robot_file.is_file():
        raise RobotDescriptionError(f"{at(kind, 'path')}: {robot_file} does not exist")
    args = _mapping(entry.get("args"), at(kind, "args"))
    if args and (kind != "urdf" or not is_xacro(robot_file)):
        raise RobotDescriptionError(f"{at(kind, 'args')}: arguments are for xacro files (.xacro) only")
    if kind == "mjcf":
        from wbosc.controller.mjcf_robot import mjcf_body_names  # noqa: PLC0415 (MuJoCo: MJCF robots only)

        return robot_file, package, None, _MjcfBodies(mjcf_body_names(robot_file, at(kind, "path")))
    if is_xacro(robot_file):
        for key, value in args.items():
            if not isinstance(value, (str, int, float, bool)):
                raise RobotDescriptionError(f"{at(kind, 'args', key)}: expected a plain value, got {value!r}")
        values = {str(key): (str(value).lower() if isinstance(value, bool) else str(value))
                  for key, value in args.items()}
        text, expanded = expand_xacro(robot_file, values)
        urdf = UrdfDocument(text, expanded)
    else:
        urdf = UrdfDocument.read(robot_file)
    return robot_file, package, urdf, _Links(urdf.links)


class _Links(frozenset):
    """The names of a robot file's links (an MJCF file's bodies), and how to call them."""

    noun = "a link of the URDF"


class _MjcfBodies(_Links):
    noun = "a body of the MJCF file"


def _link_problem(body: str, links: _Links, where: str) -> str:
    """The message for a body that is not a link of the robot file ("" when it is one)."""
    if body in links:
        return ""
    close = difflib.get_close_matches(body, sorted(links), n=1)
    hint = f"; did you mean '{close[0]}'?" if close else ""
    return f"{where}: '{body}' is not {links.noun}{hint}"


def _vector(raw: object, size: int, where: str) -> np.ndarray:
    numbers = isinstance(raw, (list, tuple)) and all(_is_number(v) for v in raw)
    values = np.asarray(raw, dtype=float) if numbers else None
    if values is None or values.shape != (size,) or not np.all(np.isfinite(values)):
        raise RobotDescriptionError(f"{where}: expected a list of {size} finite numbers, got {raw!r}")
    return values


def _is_number(value: object) -> TypeGuard[float]:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def _number(raw: object, where: str, low: float = -np.inf, above: bool = False) -> float:
    """A finite number of at least ``low`` (above it, with ``above``)."""
    if not _is_number(raw) or not np.isfinite(raw) or raw < low or (above and raw == low):
        bound = (f" {'above' if above else 'of at least'} {low:g}") if np.isfinite(low) else ""
        raise RobotDescriptionError(f"{where}: expected a finite number{bound}, got {raw!r}")
    return float(raw)


def _mapping(raw: object, where: str) -> dict:
    """A mapping: a section or one of its entries (an absent or empty one reads as empty)."""
    if raw is None:
        return {}
    if not isinstance(raw, dict):
        raise RobotDescriptionError(f"{where}: expected a mapping of keys to values, got {raw!r}")
    return raw


def _body(spec: dict, where: str) -> str:
    """The ``body`` of a contact or frame entry (``where``: that key's position)."""
    body = spec.get("body")
    if not isinstance(body, str) or not body:
        raise RobotDescriptionError(f"{where}: expected the URDF link it is attached to, got {body!r}")
    return body


def _workspace(raw: object, at: Callable[..., str]) -> Workspace:
    """The ``workspace:`` entry; ``at(*keys)`` names where a key is written (``KeyPositions.at``)."""
    if raw is None:
        return Workspace()
    if not isinstance(raw, dict) or not isinstance(raw.get("box", {}), dict):
        raise RobotDescriptionError(f"{at('workspace')}: expected a mapping with 'box: {{min, max}}' and 'com_height'")
    box = raw.get("box", {})
    low = _vector(box["min"], 3, at("workspace", "box", "min")) if "min" in box else np.full(3, -np.inf)
    high = _vector(box["max"], 3, at("workspace", "box", "max")) if "max" in box else np.full(3, np.inf)
    height = (_vector(raw["com_height"], 2, at("workspace", "com_height")) if "com_height" in raw
              else (-np.inf, np.inf))
    if np.any(low >= high) or height[0] >= height[1]:
        raise RobotDescriptionError(f"{at('workspace')}: each minimum must be below its maximum")
    return Workspace(low, high, (float(height[0]), float(height[1])))


def _fall_detection(raw: object, links: _Links, at: Callable[..., str]) -> FallDetection:
    """The ``fall:`` entry (``root_height``: a fraction of the home height in (0, 1);
    ``ground_links``: links of the robot file)."""
    spec = _mapping(raw, at("fall"))
    unknown = sorted(set(spec) - {"root_height", "ground_links"})
    if unknown:
        raise RobotDescriptionError(f"{at('fall', unknown[0])}: unknown key; expected root_height or ground_links")
    height = _number(spec.get("root_height", FallDetection.root_height), at("fall", "root_height"), 0.0, above=True)
    if height >= 1.0:
        raise RobotDescriptionError(f"{at('fall', 'root_height')}: expected a fraction of the home height below 1, "
                                    f"got {height:g}")
    ground = spec.get("ground_links", [])
    if not isinstance(ground, list) or not all(isinstance(link, str) for link in ground):
        raise RobotDescriptionError(f"{at('fall', 'ground_links')}: expected a list of link names, got {ground!r}")
    misplaced = [_link_problem(link, links, at("fall", "ground_links", index)) for index, link in enumerate(ground)]
    if any(misplaced):
        raise RobotDescriptionError("\n".join(filter(None, misplaced)))
    return FallDetection(root_height=height, ground_links=tuple(ground))


def available_robots() -> list[str]:
    """Names of the robot descriptions shipped in ``controller/robots``."""
    return sorted(p.stem for p in ROBOTS_DIR.glob("*.yaml"))


def load_robot(name_or_path: str | Path) -> RobotDescription:
    """Load a robot description by shipped name (``"g1"``) or by path to a YAML file."""
    path = Path(name_or_path)
    if path.suffix not in (".yaml", ".yml"):
        path = ROBOTS_DIR / f"{name_or_path}.yaml"
        if not path.is_file():
            raise RobotDescriptionError(
                f"unknown robot '{name_or_path}'; available: {', '.join(available_robots())}"
            )
    try:
        raw, positions = read_description_yaml(path)
    except (OSError, UnicodeDecodeError, yaml.YAMLError) as exc:
        raise RobotDescriptionError(f"{error_position(path, exc)}: cannot read robot description: {exc}") from exc
    except RecursionError as exc:
        raise RobotDescriptionError(f"{path}: cannot read robot description: nested too deeply") from exc
    at = positions.at  # "file:line:col: key.path", for every message below
    if not isinstance(raw, dict):
        raise RobotDescriptionError(f"{path}: expected a mapping at top level")

    def need(key: str) -> object:
        if key not in raw:
            raise RobotDescriptionError(f"{at()}: missing key '{key}'")
        return raw[key]

    robot_file, package, urdf, links = _robot_file(raw, path, at)
    mimic_joints = raw.get("mimic_joints", "refuse")
    if mimic_joints not in MIMIC_POLICIES:
        raise RobotDescriptionError(f"{at('mimic_joints')}: expected one of {', '.join(MIMIC_POLICIES)}, "
                                    f"got {mimic_joints!r}")
    if urdf is not None:
        urdf.check_mimic(mimic_joints, at("mimic_joints") if "mimic_joints" in raw else str(path))

    contacts = {}
    for cname, spec in _mapping(need("contacts"), at("contacts")).items():
        spec = _mapping(spec, at("contacts", cname))
        kind = spec.get("type", "flat")
        if kind not in ("flat", "point"):
            raise RobotDescriptionError(f"{at('contacts', cname, 'type')}: expected 'flat' or 'point'")
        size = _vector(spec.get("size"), 2, at("contacts", cname, "size")) if kind == "flat" else None
        sole_box = spec.get("sole_box", False)
        if not isinstance(sole_box, bool) or (sole_box and kind != "flat"):
            raise RobotDescriptionError(f"{at('contacts', cname, 'sole_box')}: true or false, flat contacts only")
        contacts[cname] = ContactSurface(
            name=str(cname),
            body=_body(spec, at("contacts", cname, "body")),
            kind=kind,
            center=_vector(spec.get("center", [0, 0, 0]), 3, at("contacts", cname, "center")),
            size=size,
            rotation=rpy_to_matrix(_vector(spec.get("rpy", [0, 0, 0]), 3, at("contacts", cname, "rpy"))),
            sole_box=sole_box,
        )

    frames = {}
    for fname, spec in _mapping(need("frames"), at("frames")).items():
        spec = _mapping(spec, at("frames", fname))
        rpy = _vector(spec.get("rpy", [0, 0, 0]), 3, at("frames", fname, "rpy"))
        frames[fname] = FrameSpec(
            name=str(fname),
            body=_body(spec, at("frames", fname, "body")),
            position=_vector(spec.get("position", [0, 0, 0]), 3, at("frames", fname, "position")),
            rotation=rpy_to_matrix(rpy),
        )

    boxes = []
    for link, spec in _mapping(raw.get("collision_boxes"), at("collision_boxes")).items():
        spec = _mapping(spec, at("collision_boxes", link))
        boxes.append(CollisionBox(
            link=str(link),
            center=_vector(spec.get("center", [0, 0, 0]), 3, at("collision_boxes", link, "center")),
            size=_vector(spec.get("size"), 3, at("collision_boxes", link, "size")),
            rotation=rpy_to_matrix(_vector(spec.get("rpy", [0, 0, 0]), 3, at("collision_boxes", link, "rpy"))),
        ))
    root_body = need("root_body")
    misplaced = [_link_problem(str(root_body), links, at("root_body"))]
    for section, entries in (("contacts", contacts), ("frames", frames)):
        misplaced += [_link_problem(entry.body, links, at(section, name, "body")) for name, entry in entries.items()]
    misplaced += [_link_problem(box.link, links, at("collision_boxes", box.link)) for box in boxes]
    misplaced = [problem for problem in misplaced if problem]
    if misplaced:  # every one of them: a new description often gets several wrong
        raise RobotDescriptionError("\n".join(misplaced))
    gaze_axis = _vector(raw.get("gaze_axis", [1, 0, 0]), 3, at("gaze_axis"))
    if not np.linalg.norm(gaze_axis) > 0.0:
        raise RobotDescriptionError(f"{at('gaze_axis')}: expected a direction, got the zero vector")
    home = {str(joint): _number(value, at("home", joint))
            for joint, value in _mapping(raw.get("home"), at("home")).items()}
    return RobotDescription(
        name=str(need("name")),
        source=path,
        robot_file=robot_file,
        urdf=urdf,
        package=package,
        root_body=str(root_body),
        armature=_number(raw["armature"], at("armature"), 0.0) if "armature" in raw else None,
        friction_coefficient=_number(raw.get("friction_coefficient", 0.8), at("friction_coefficient"), 0.0,
                                     above=True),
        contacts=contacts,
        frames=frames,
        gaze_axis=gaze_axis / np.linalg.norm(gaze_axis),
        home=home,
        collision_boxes=tuple(boxes),
        minimum_inertia=_number(raw.get("minimum_inertia", 0.0), at("minimum_inertia"), 0.0),
        home_base_rpy=_vector(raw.get("home_base_rpy", [0, 0, 0]), 3, at("home_base_rpy")),
        workspace=_workspace(raw.get("workspace"), at),
        mimic_joints=str(mimic_joints),
        fall=_fall_detection(raw.get("fall"), links, at),
        positions=positions,
    )
