"""URDF files read with an XML parser: the parts the plant and the model use, with their lines.

Real URDFs carry more than links and joints: ``<gazebo>`` blocks with ``<plugin filename=...>``,
``<transmission>`` and ``<ros2_control>`` blocks, vendor tags and comments (often holding old
XML). :class:`UrdfDocument` reads the file with an XML parser, so only what the URDF format
defines counts: meshes are the ``<mesh filename>`` of a link's ``<visual>`` or ``<collision>``
geometry, nothing else; comments are dropped while parsing; every top-level element other than
``<link>``, ``<joint>`` and ``<material>`` is dropped from the text handed to MuJoCo and
Pinocchio (:meth:`UrdfDocument.robot_text`).

lxml, not the standard library's ElementTree: its elements carry the line they were read from
(``sourceline``), so every message names ``file:line:col``. It is parsed with entity expansion
and network access off (a URDF is data from outside).

Mimic joints (``<mimic joint=...>``) couple a joint to another; the controller actuates every
joint on its own, so a mimic joint is refused naming it (:meth:`UrdfDocument.check_mimic`) unless
the description says what to make of it: ``fixed`` (locked where its leader's zero puts it) or
``independent`` (an actuated joint of its own).
"""

from __future__ import annotations

import copy
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import overload

import numpy as np
import pinocchio as pin
from lxml import etree

from wbosc.controller.description_yaml import RobotDescriptionError
from wbosc.controller.rotations import rpy_to_matrix

#: Top-level elements of the URDF format (what MuJoCo and Pinocchio read); others are dropped.
URDF_ELEMENTS = frozenset({"link", "joint", "material"})
#: What a description may make of a mimic joint (``mimic_joints:``).
MIMIC_POLICIES = ("refuse", "fixed", "independent")
_INERTIA_KEYS = ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")


@dataclass(frozen=True)
class Inertial:
    """A link's ``<inertial>``: mass (kg) and the inertia tensor (kg m², 3x3) about its CoM."""

    mass: float
    inertia: np.ndarray
    line: int


@dataclass(frozen=True)
class Link:
    """A ``<link>``: its name, line and inertial (None without one)."""

    name: str
    line: int
    inertial: Inertial | None


@dataclass(frozen=True)
class Joint:
    """A ``<joint>``: type, parent and child links, line and the joint it mimics (None for most).
    Its limits are read by MuJoCo and Pinocchio (the model's limits are those)."""

    name: str
    kind: str
    parent: str
    child: str
    line: int
    mimic: str | None


class UrdfDocument:
    """A parsed URDF: its links, joints and mesh references, and the cleaned text built from it.

    ``path`` is the file messages name (for a xacro file, its expansion, see
    :mod:`wbosc.controller.xacro_expansion`).
    """

    def __init__(self, text: str, path: Path) -> None:
        self.path = path
        self._text = text
        self._lines = text.splitlines()
        parser = etree.XMLParser(remove_comments=True, remove_pis=True, resolve_entities=False, no_network=True,
                                 huge_tree=False)
        try:
            self._root = etree.fromstring(text.encode(), parser)
        except etree.XMLSyntaxError as exc:
            line, column = exc.position if exc.position else (1, 1)
            raise RobotDescriptionError(f"{path}:{line}:{column}: not a readable URDF: {exc.msg}") from exc
        if self._root.tag != "robot":
            raise RobotDescriptionError(f"{self.position(self._root)}: expected a <robot> element, "
                                        f"got <{self._root.tag}>")
        self.links: dict[str, Link] = self._unique("link", self._link)
        self.joints: dict[str, Joint] = self._unique("joint", self._joint)
        #: every mesh reference of a link's visual or collision geometry: (filename, line)
        self.meshes: list[tuple[str, int]] = [(mesh.get("filename", ""), mesh.sourceline)
                                              for mesh in self._mesh_elements()]

    def __reduce__(self) -> tuple:
        """Pickled as its text (lxml trees do not pickle): a description crosses processes."""
        return UrdfDocument, (self._text, self.path)

    @classmethod
    def read(cls, path: Path) -> UrdfDocument:
        """Parse the URDF file at ``path``."""
        try:
            text = path.read_text(encoding="utf-8")
        except (OSError, UnicodeDecodeError) as exc:
            raise RobotDescriptionError(f"{path}: cannot read the URDF: {exc}") from exc
        return cls(text, path)

    # -- positions -----------------------------------------------------------------------------
    def position(self, element: etree._Element, attribute: str = "") -> str:
        """``file:line:col`` of an element (its ``<tag``) or of one of its attributes."""
        line = element.sourceline or 1
        text = self._lines[line - 1] if 0 < line <= len(self._lines) else ""
        column = text.find(f"{attribute}=") if attribute else -1
        if column < 0:
            column = text.find(f"<{element.tag}")
        return f"{self.path}:{line}:{max(column, 0) + 1}"

    def line_position(self, line: int, tag: str) -> str:
        """``file:line:col`` of the first ``<tag`` on ``line``."""
        text = self._lines[line - 1] if 0 < line <= len(self._lines) else ""
        return f"{self.path}:{line}:{max(text.find(f'<{tag}'), 0) + 1}"

    # -- reading -------------------------------------------------------------------------------
    def _unique(self, tag: str, read: Callable) -> dict:
        """The top-level ``<tag>`` elements read by ``read``, by name; a name given twice is refused."""
        entries: dict = {}
        for element in self._root.findall(tag):
            entry = read(element)
            if entry.name in entries:
                raise RobotDescriptionError(f"{self.position(element)}: {tag} '{entry.name}' is defined twice")
            entries[entry.name] = entry
        return entries

    def _name(self, element: etree._Element) -> str:
        name = element.get("name")
        if not name:
            raise RobotDescriptionError(f"{self.position(element)}: <{element.tag}> without a name")
        return name

    @overload
    def _number(self, element: etree._Element, attribute: str, default: float) -> float: ...
    @overload
    def _number(self, element: etree._Element, attribute: str, default: None = None) -> float | None: ...
    def _number(self, element: etree._Element, attribute: str, default: float | None = None) -> float | None:
        raw = element.get(attribute)
        if raw is None:
            return default
        try:
            return float(raw)
        except ValueError:
            raise RobotDescriptionError(
                f"{self.position(element, attribute)}: {attribute}=\"{raw}\" is not a number") from None

    def _link(self, element: etree._Element) -> Link:
        name = self._name(element)
        inertial = element.find("inertial")
        parsed = None
        if inertial is not None:
            mass = inertial.find("mass")
            tensor = inertial.find("inertia")
            values = [self._number(tensor, key, 0.0) if tensor is not None else 0.0 for key in _INERTIA_KEYS]
            ixx, ixy, ixz, iyy, iyz, izz = values
            parsed = Inertial(
                mass=self._number(mass, "value", 0.0) if mass is not None else 0.0,
                inertia=np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]], dtype=float),
                line=(tensor if tensor is not None else inertial).sourceline,
            )
        return Link(name=name, line=element.sourceline, inertial=parsed)

    def _joint(self, element: etree._Element) -> Joint:
        name = self._name(element)
        ends = {}
        for end in ("parent", "child"):
            node = element.find(end)
            link = node.get("link") if node is not None else None
            if not link:
                raise RobotDescriptionError(f"{self.position(element)}: joint '{name}' has no <{end} link=...>")
            if link not in self.links:
                raise RobotDescriptionError(f"{self.position(node, 'link')}: joint '{name}': {end} link '{link}' "
                                            "is not a link of the URDF")
            ends[end] = link
        limit = element.find("limit")
        for attribute in ("lower", "upper", "effort", "velocity"):  # numbers, or a message at their column
            if limit is not None:
                self._number(limit, attribute)
        mimic = element.find("mimic")
        return Joint(
            name=name,
            kind=element.get("type", ""),
            parent=ends["parent"],
            child=ends["child"],
            line=element.sourceline,
            # a <mimic> left on a fixed joint (Talos's fingers) couples nothing
            mimic=(mimic.get("joint") or "?") if mimic is not None and element.get("type") != "fixed" else None,
        )

    def _mesh_elements(self, root: etree._Element | None = None) -> list[etree._Element]:
        """The ``<mesh>`` elements of the links' visual and collision geometry, in file order."""
        root = self._root if root is None else root
        return [mesh for link in root.findall("link")
                for mesh in link.xpath("visual/geometry/mesh|collision/geometry/mesh")]

    # -- checks --------------------------------------------------------------------------------
    def check_mimic(self, policy: str, where: str) -> None:
        """Refuse the first mimic joint when ``policy`` is ``refuse``, naming it at its line
        (``where``: the description key that chooses the policy, for the hint)."""
        if policy != "refuse":
            return
        for joint in self.joints.values():
            if joint.mimic is not None:
                raise RobotDescriptionError(
                    f"{self.line_position(joint.line, 'joint')}: joint '{joint.name}' mimics '{joint.mimic}': mimic "
                    "joints are not supported (the controller actuates every joint on its own); set "
                    f"`mimic_joints: fixed` (lock it) or `mimic_joints: independent` (actuate it) in {where}")

    # -- the cleaned text ----------------------------------------------------------------------
    def robot_text(
        self,
        mesh_file: Callable[[str], str] | None = None,
        minimum_inertia: float = 0.0,
        mimic: str = "refuse",
        mujoco_compiler: Mapping[str, str] | None = None,
    ) -> str:
        """The URDF both the plant and the model are built from.

        Only links, joints and materials; every mesh filename replaced by ``mesh_file(filename)``
        (default: kept); principal moments of inertia of links with mass raised to
        ``minimum_inertia`` (diagonal tensors only); mimic joints made ``fixed`` or
        ``independent`` as ``mimic`` says; with ``mujoco_compiler``, a
        ``<mujoco><compiler .../></mujoco>`` element first (MuJoCo's URDF options)."""
        root = etree.Element("robot", {key: value for key, value in self._root.attrib.items()})
        if mujoco_compiler is not None:
            etree.SubElement(etree.SubElement(root, "mujoco"), "compiler", dict(mujoco_compiler))
        for child in self._root:
            if child.tag in URDF_ELEMENTS:
                root.append(copy.deepcopy(child))
        if mesh_file is not None:
            for mesh in self._mesh_elements(root):
                mesh.set("filename", mesh_file(mesh.get("filename", "")))
        if minimum_inertia > 0:
            for inertial in root.xpath("link/inertial"):
                _repair_inertia(inertial, minimum_inertia)
        for joint in root.xpath("joint[mimic]"):
            if joint.get("type") == "fixed" or mimic == "independent":
                joint.remove(joint.find("mimic"))  # MuJoCo would add an equality constraint for it
            elif mimic == "fixed":
                _fix_mimic_joint(joint)
        return etree.tostring(root, encoding="unicode")


def _repair_inertia(inertial: etree._Element, minimum: float) -> None:
    """Raise the diagonal moments of a link with mass to ``minimum`` (massless frame links are
    left alone, as both sides ignore them; only diagonal tensors are repaired, others must be
    valid already)."""
    mass, tensor = inertial.find("mass"), inertial.find("inertia")
    if mass is None or tensor is None or not float(mass.get("value", "0")) > 0:
        return
    values = {key: float(tensor.get(key, "0")) for key in _INERTIA_KEYS}
    diagonal = [values[key] for key in ("ixx", "iyy", "izz")]
    off = [abs(values[key]) for key in ("ixy", "ixz", "iyz")]
    if min(diagonal) >= minimum or max(off) > 1e-3 * minimum:
        return
    for key, value in zip(("ixx", "iyy", "izz"), diagonal):
        tensor.set(key, repr(max(value, minimum)))
    for key in ("ixy", "ixz", "iyz"):
        tensor.set(key, "0")


def _fix_mimic_joint(joint: etree._Element) -> None:
    """Turn a mimic joint into a fixed one, where its leader at zero puts it (its ``offset``: a
    rotation about its axis for a revolute joint, a translation along it for a prismatic one)."""
    mimic = joint.find("mimic")
    offset = float(mimic.get("offset", "0"))
    axis_element = joint.find("axis")
    axis = np.array([float(v) for v in (axis_element.get("xyz", "1 0 0") if axis_element is not None
                                        else "1 0 0").split()])
    origin = joint.find("origin")
    if origin is None:
        origin = etree.SubElement(joint, "origin")
    xyz = np.array([float(v) for v in origin.get("xyz", "0 0 0").split()])
    rotation = rpy_to_matrix(np.array([float(v) for v in origin.get("rpy", "0 0 0").split()]))
    if offset and joint.get("type") in ("revolute", "continuous"):
        rotation = rotation @ pin.exp3(offset * axis / np.linalg.norm(axis))
    elif offset and joint.get("type") == "prismatic":
        xyz = xyz + rotation @ (offset * axis / np.linalg.norm(axis))
    origin.set("xyz", " ".join(repr(float(v)) for v in xyz))
    origin.set("rpy", " ".join(repr(float(v)) for v in pin.rpy.matrixToRpy(rotation)))
    for tag in ("mimic", "axis", "limit", "dynamics", "calibration", "safety_controller"):
        for element in joint.findall(tag):
            joint.remove(element)
    joint.set("type", "fixed")
