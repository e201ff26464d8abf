"""Robot description files: everything robot-specific, as data.

A robot description (``controller/robots/<name>.yaml``) names the URDF, the contact
surfaces with their sole rectangles, the named operational frames, the gaze axis, the
home posture and the workspace where goals set live may lie. The plant (MuJoCo) and the model (Pinocchio) are both built from it, so adding
a robot means adding one YAML file, never editing code.
"""

from __future__ import annotations

import sys
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import yaml

ROBOTS_DIR = Path(__file__).parent / "robots"


class RobotDescriptionError(ValueError):
    """A robot description file is missing, malformed or points at missing files."""


@dataclass(frozen=True)
class ContactSurface:
    """A body that can support the robot: a flat sole rectangle (6 constraints) or a point (3).

    ``center`` is the nominal centre of pressure in the body frame (the virtual-linkage anchor of
    Eq 18); ``size`` is the sole's extent along the body x and y axes (flat contacts only).
    """

    name: str
    body: str
    kind: str
    center: np.ndarray
    size: np.ndarray | None = None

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
class RobotDescription:
    """Parsed robot description; paths are absolute."""

    name: str
    source: Path
    urdf_path: Path
    package_dir: Path
    package_prefix: str
    root_body: str
    armature: float
    friction_coefficient: float
    contacts: dict[str, ContactSurface]
    frames: dict[str, FrameSpec]
    gaze_axis: np.ndarray
    home: dict[str, float] = field(default_factory=dict)
    collision_boxes: tuple[CollisionBox, ...] = ()
    workspace: Workspace = field(default_factory=Workspace)

    def urdf_text(self) -> str:
        """The URDF with ``package://`` mesh paths rewritten to absolute paths."""
        text = self.urdf_path.read_text()
        return text.replace(self.package_prefix, str(self.package_dir) + "/")


def _find_package_share(package: str) -> Path:
    """Locate ``<site-packages>/cmeel.prefix/share/<package>`` on sys.path (cmeel wheels)."""
    for entry in sys.path:
        candidate = Path(entry) / "cmeel.prefix" / "share" / package
        if candidate.is_dir():
            return candidate
    raise RobotDescriptionError(
        f"package '{package}' not found on sys.path; install it with `pip install {package}`"
    )


def _vector(raw: object, size: int, where: str) -> np.ndarray:
    values = np.asarray(raw, dtype=float) if isinstance(raw, (list, tuple)) else None
    if values is None or values.shape != (size,) or not np.all(np.isfinite(values)):
        raise RobotDescriptionError(f"{where}: expected a list of {size} finite numbers, got {raw!r}")
    return values


def _rpy_matrix(rpy: np.ndarray) -> np.ndarray:
    """Rotation matrix R = Rz(yaw) Ry(pitch) Rx(roll), the URDF convention."""
    cr, sr = np.cos(rpy[0]), np.sin(rpy[0])
    cp, sp = np.cos(rpy[1]), np.sin(rpy[1])
    cy, sy = np.cos(rpy[2]), np.sin(rpy[2])
    return np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )


def _workspace(raw: object, where: str) -> Workspace:
    if raw is None:
        return Workspace()
    if not isinstance(raw, dict) or not isinstance(raw.get("box", {}), dict):
        raise RobotDescriptionError(f"{where}: expected a mapping with 'box: {{min, max}}' and 'com_height'")
    box = raw.get("box", {})
    low = _vector(box["min"], 3, f"{where}.box.min") if "min" in box else np.full(3, -np.inf)
    high = _vector(box["max"], 3, f"{where}.box.max") if "max" in box else np.full(3, np.inf)
    height = _vector(raw["com_height"], 2, f"{where}.com_height") if "com_height" in raw else (-np.inf, np.inf)
    if np.any(low >= high) or height[0] >= height[1]:
        raise RobotDescriptionError(f"{where}: each minimum must be below its maximum")
    return Workspace(low, high, (float(height[0]), float(height[1])))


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
        raw = yaml.safe_load(path.read_text())
    except (OSError, yaml.YAMLError) as exc:
        raise RobotDescriptionError(f"{path}: cannot read robot description: {exc}") from exc
    if not isinstance(raw, dict):
        raise RobotDescriptionError(f"{path}: expected a mapping at top level")

    def need(key: str) -> object:
        if key not in raw:
            raise RobotDescriptionError(f"{path}: missing key '{key}'")
        return raw[key]

    urdf = need("urdf")
    package_dir = _find_package_share(urdf["package"])
    urdf_path = package_dir / urdf["path"]
    if not urdf_path.is_file():
        raise RobotDescriptionError(f"{path}: urdf.path: {urdf_path} does not exist")

    contacts = {}
    for cname, spec in (need("contacts") or {}).items():
        kind = spec.get("type", "flat")
        if kind not in ("flat", "point"):
            raise RobotDescriptionError(f"{path}: contacts.{cname}.type: expected 'flat' or 'point'")
        size = _vector(spec["size"], 2, f"{path}: contacts.{cname}.size") if kind == "flat" else None
        contacts[cname] = ContactSurface(
            name=cname,
            body=spec["body"],
            kind=kind,
            center=_vector(spec.get("center", [0, 0, 0]), 3, f"{path}: contacts.{cname}.center"),
            size=size,
        )

    frames = {}
    for fname, spec in (need("frames") or {}).items():
        rpy = _vector(spec.get("rpy", [0, 0, 0]), 3, f"{path}: frames.{fname}.rpy")
        frames[fname] = FrameSpec(
            name=fname,
            body=spec["body"],
            position=_vector(spec.get("position", [0, 0, 0]), 3, f"{path}: frames.{fname}.position"),
            rotation=_rpy_matrix(rpy),
        )

    boxes = tuple(
        CollisionBox(
            link=str(link),
            center=_vector(spec.get("center", [0, 0, 0]), 3, f"{path}: collision_boxes.{link}.center"),
            size=_vector(spec.get("size"), 3, f"{path}: collision_boxes.{link}.size"),
            rotation=_rpy_matrix(_vector(spec.get("rpy", [0, 0, 0]), 3, f"{path}: collision_boxes.{link}.rpy")),
        )
        for link, spec in (raw.get("collision_boxes") or {}).items()
    )
    gaze_axis = _vector(raw.get("gaze_axis", [1, 0, 0]), 3, f"{path}: gaze_axis")
    return RobotDescription(
        name=str(need("name")),
        source=path,
        urdf_path=urdf_path,
        package_dir=package_dir,
        package_prefix=urdf.get("package_prefix", f"package://{urdf['package']}/"),
        root_body=str(need("root_body")),
        armature=float(raw.get("armature", 0.0)),
        friction_coefficient=float(raw.get("friction_coefficient", 0.8)),
        contacts=contacts,
        frames=frames,
        gaze_axis=gaze_axis / np.linalg.norm(gaze_axis),
        home={str(k): float(v) for k, v in (raw.get("home") or {}).items()},
        collision_boxes=boxes,
        workspace=_workspace(raw.get("workspace"), f"{path}: workspace"),
    )
