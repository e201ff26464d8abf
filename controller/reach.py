"""Where a frame of the robot can go: a reach model per robot, frame and stance, built once and cached.

A reach model answers: can frame F be put at point p (or can its axis be pointed at p) while the
stance contacts stay where they are at home, every joint within its position limits and the
centre of mass above the support polygon of the stance (static balance, :data:`BALANCE_MARGIN`
inside it)? The stance is the contacts of a state that stand on the floor at home (both feet, one
foot): contacts elsewhere (a hand on a table) are not held, so the model is the larger reach.
Nothing in it names a robot's links: it reads the robot description and the Pinocchio model.

It is built in two stages (functions on a Pinocchio model and data, as Pinocchio's algorithms):

1. :func:`stance_configurations`: :data:`STANCES` whole-body configurations with the stance
   contacts held at home (:mod:`wbosc.controller.stance_ik`), the centre of mass moved to random
   points of the support polygon at 70-103 % of its home height, the root turned by random roll,
   pitch and yaw, or held at one orientation (:class:`Upright`: a state that keeps its pelvis
   level); those that hold the contacts and balance are kept (home first).
2. :func:`sample_frame`: in each of them, the joints on the chain from the root to the frame that
   carry no stance contact are drawn within their limits (an arcsine distribution: denser near the
   stops, where the boundary of the reach is), forward kinematics only; samples whose centre of
   mass leaves the support polygon are dropped. The frame's positions and rotations are kept, the
   positions in a k-d tree (scipy's ``cKDTree``).

A query (:meth:`ReachModel.point_miss`, :meth:`ReachModel.gaze_miss`) finds the nearest samples;
when the nearest is beyond the tolerance, IK on the chain's joints (balance and joint limits kept,
each start's stance configuration too) from the :data:`REFINE` nearest samples moves the frame
towards the goal, and the miss is the closest it came: the samples find the region, the IK its
boundary. Every answer carries the configuration that achieves it. Not modelled: self-collision
(an arm may pass through the torso) and joint torques (a pose the motors cannot hold statically).

Cost, measured with the G1 on this 2-core machine under a load average of about 10 (other jobs
running; a quiet machine is several times faster, compare ratios): the first build of one model
2-4.5 s (the stance configurations are about 60 % of it and are shared by every frame of one
stance within a process: a second frame took 1.8 s), loading it from disk 50-70 ms, a query
0.1-10 ms (a sample within the tolerance, or a few IK steps to it), a miss refined about 0.5 s.
``tests/test_reach.py`` prints these figures.

Cache: ``<cache>/reach/<robot>-<frame>-<key>.npz`` in the folder the mesh cache uses
(``$WBOSC_CACHE``, else ``$XDG_CACHE_HOME/wbosc`` or ``~/.cache/wbosc``); ``key`` hashes the robot
description's and URDF's contents, the frame, the stance and :data:`BUILD_VERSION`, so a changed
robot is built again. A cache that cannot be written leaves the model in memory only.
"""

from __future__ import annotations

import hashlib
import os
import threading
import zipfile
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path

import numpy as np
import pinocchio as pin
from scipy.spatial import cKDTree

from wbosc.controller.mesh_cache import cache_dir
from wbosc.controller.robot_description import RobotDescription
from wbosc.controller.robot_model import RobotModel
from wbosc.controller.rotations import rpy_to_matrix
from wbosc.controller.stance_ik import (
    HeldFrames,
    Objective,
    balance_objective,
    com_objective,
    gaze_objective,
    ik_step,
    orientation_objective,
    position_objective,
    update_kinematics,
)
from wbosc.controller.support_polygon import halfplanes, support_points

#: How far inside the support polygon (m) the centre of mass must stay in every configuration.
BALANCE_MARGIN = 0.01
#: Stance configurations tried (home is always one of them).
STANCES = 40
#: Samples of the chain's joints, over all stance configurations.
SAMPLES = 20000
#: Samples a missed query starts the IK from, and its steps from each.
REFINE = 4
REFINE_STEPS = 40
#: A contact stands on the floor at home when its frame is this close to the lowest flat contact (m).
FLOOR_TOLERANCE = 0.01
#: Ranges of the stance configurations: CoM height (fraction of home), root roll, pitch, yaw (rad).
HEIGHT_RANGE = (0.70, 1.03)
ROOT_RPY_RANGE = ((-0.2, 0.2), (-0.3, 0.5), (-0.4, 0.4))
#: Steps of the IK that builds a stance configuration; held-contact error that counts as held.
STANCE_STEPS = 30
HELD_TOLERANCE = 1e-4
#: Part of the cache key: change it when the algorithm or its constants change.
BUILD_VERSION = 1


# -- the robot at home --------------------------------------------------------------------------
def home_configuration(model: pin.Model, data: pin.Data, description: RobotDescription) -> np.ndarray:
    """``q`` of the description's home posture: the base turned by ``home_base_rpy`` above x = y = 0,
    at the height that puts the lowest flat contact on the floor (z = 0)."""
    q = pin.neutral(model)
    q[3:7] = pin.Quaternion(rpy_to_matrix(description.home_base_rpy)).coeffs()  # x, y, z, w
    for joint, angle in description.home.items():
        q[model.joints[model.getJointId(joint)].idx_q] = angle
    pin.framesForwardKinematics(model, data, q)
    flat = [model.getFrameId(f"contact:{c.name}") for c in description.contacts.values() if c.kind == "flat"]
    if flat:
        q[2] -= min(float(data.oMf[f].translation[2]) for f in flat)
    return q


def floor_contacts(model: pin.Model, data: pin.Data, q_home: np.ndarray, names: Sequence[str]) -> tuple[str, ...]:
    """The contacts among ``names`` that stand on the floor at home (sorted): the stance a reach
    model holds."""
    pin.framesForwardKinematics(model, data, q_home)
    return tuple(sorted(name for name in names
                        if data.oMf[model.getFrameId(f"contact:{name}")].translation[2] <= FLOOR_TOLERANCE))


def held_frames(model: pin.Model, data: pin.Data, q: np.ndarray, description: RobotDescription,
                names: Sequence[str], upright: Upright | None = None) -> HeldFrames:
    """The contacts ``names`` held where they are at configuration ``q`` (a flat contact its pose,
    a point contact its position) and, with ``upright``, a frame of the root body held at a world
    orientation."""
    pin.framesForwardKinematics(model, data, q)
    frames = [model.getFrameId(f"contact:{name}") for name in names]
    placements = [data.oMf[f].copy() for f in frames]
    holds = ["pose" if description.contacts[name].kind == "flat" else "position" for name in names]
    if upright is not None:
        frames.append(model.getFrameId(upright.frame))
        placements.append(pin.SE3(upright.rotation, np.zeros(3)))
        holds.append("orientation")
    return HeldFrames(tuple(frames), tuple(placements), tuple(holds))


@dataclass(frozen=True)
class Upright:
    """A frame on the root body held at a world ``rotation`` (a state's orientation task on the
    pelvis, above the task whose reach is asked): the root does not lean then."""

    frame: str
    rotation: np.ndarray

    def key(self) -> str:
        return f"{self.frame}:" + ",".join(f"{v:.3f}" for v in pin.rpy.matrixToRpy(self.rotation))


def stance_support(description: RobotDescription, names: Sequence[str], held: HeldFrames) -> np.ndarray:
    """World x, y support points of the held stance contacts (the first ``len(names)`` held frames)."""
    return support_points([description.contacts[name] for name in names], held.placements[: len(names)])


# -- stage 1: stance configurations -------------------------------------------------------------
def stance_configurations(model: pin.Model, data: pin.Data, q_home: np.ndarray, held: HeldFrames,
                          support: np.ndarray, root_frame: int, rng: np.random.Generator,
                          count: int = STANCES) -> np.ndarray:
    """``(S, nq)`` configurations that keep ``held``, within the joint limits, with the centre of
    mass at least :data:`BALANCE_MARGIN` inside the polygon of ``support`` (module docstring);
    home first when it balances. The root is turned at random unless ``held`` holds an
    orientation. Empty when the stance has no area to balance on."""
    edges = halfplanes(support)
    if edges is None:
        return np.zeros((0, model.nq))
    com_home = pin.centerOfMass(model, data, q_home, False).copy()
    root_home = _frame_rotation(model, data, q_home, root_frame)
    turn_root = "orientation" not in held.holds
    low, high = support.min(axis=0), support.max(axis=0)
    update_kinematics(model, data, q_home)
    kept = [q_home.copy()] if held.error(model, data) <= HELD_TOLERANCE and _balanced(com_home, edges) else []
    for _ in range(count - 1):
        target = np.empty(3)
        for _ in range(100):  # a random point of the polygon, BALANCE_MARGIN inside it
            target[:2] = rng.uniform(low, high)
            if _balanced(target, edges):
                break
        target[2] = com_home[2] * rng.uniform(*HEIGHT_RANGE)
        objectives = [com_objective(target)]
        if turn_root:
            turn = rpy_to_matrix(np.array([rng.uniform(*bounds) for bounds in ROOT_RPY_RANGE]))
            objectives.append(orientation_objective(root_frame, turn @ root_home, weight=0.3))
        q = q_home.copy()
        for _ in range(STANCE_STEPS):
            q = ik_step(model, data, q, held, objectives)
        update_kinematics(model, data, q)
        if held.error(model, data) <= HELD_TOLERANCE and _balanced(data.com[0], edges):
            kept.append(q)
    return np.array(kept).reshape(-1, model.nq)


def _frame_rotation(model: pin.Model, data: pin.Data, q: np.ndarray, frame: int) -> np.ndarray:
    pin.framesForwardKinematics(model, data, q)
    return data.oMf[frame].rotation.copy()


def _balanced(com: np.ndarray, edges: np.ndarray, slack: float = 0.0) -> bool:
    return bool(np.max(edges[:, :2] @ com[:2] + edges[:, 2]) <= -BALANCE_MARGIN + slack)


# -- stage 2: samples of the frame --------------------------------------------------------------
def chain_joints(model: pin.Model, frame: int, held: HeldFrames) -> np.ndarray:
    """Velocity indices of the actuated joints on the chain from the root to ``frame`` that move
    none of the held frames (what the samples draw)."""
    carrying = {joint for f in held.frames for joint in model.supports[model.frames[f].parentJoint]}
    path = model.supports[model.frames[frame].parentJoint]
    return np.array([model.joints[j].idx_v for j in path if j > 1 and j not in carrying], dtype=np.int64)


def sample_frame(model: pin.Model, data: pin.Data, configurations: np.ndarray, frame: int, chain: np.ndarray,
                 edges: np.ndarray, rng: np.random.Generator, count: int = SAMPLES
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Frame positions ``(N, 3)``, rotations ``(N, 3, 3)``, the stance configuration of each
    sample ``(N,)`` and its chain joint angles ``(N, len(chain))``: the stance configurations
    themselves, then ``count`` draws of the chain's joints spread over them, balanced ones only."""
    per_stance = count // max(len(configurations), 1) if len(chain) else 0
    low, high = model.lowerPositionLimit[chain + 1], model.upperPositionLimit[chain + 1]
    total = len(configurations) * (per_stance + 1)
    positions, rotations, coms = np.empty((total, 3)), np.empty((total, 3, 3)), np.empty((total, 3))
    stances = np.repeat(np.arange(len(configurations), dtype=np.int32), per_stance + 1)
    angles = np.empty((total, len(chain)))
    row = 0
    for base in configurations:
        angles[row] = base[chain + 1]
        angles[row + 1: row + 1 + per_stance] = low + (high - low) * rng.beta(0.5, 0.5, size=(per_stance, len(chain)))
        q = base.copy()
        for _ in range(per_stance + 1):
            q[chain + 1] = angles[row]
            coms[row] = pin.centerOfMass(model, data, q, False)
            placement = pin.updateFramePlacement(model, data, frame)
            positions[row], rotations[row] = placement.translation, placement.rotation
            row += 1
    keep = np.max(coms[:, :2] @ edges[:, :2].T + edges[:, 2], axis=1) <= -BALANCE_MARGIN
    return positions[keep], rotations[keep].astype(np.float32), stances[keep], angles[keep].astype(np.float32)


# -- the model and its queries ------------------------------------------------------------------
@dataclass(frozen=True)
class ReachMiss:
    """The closest a frame came to a goal: the distance (m; for a gaze the angle, rad), where it
    came (its position; for a gaze the point of the line of sight nearest the target) and the
    whole-body configuration that does it. A search stops at the first one within its tolerance."""

    distance: float
    closest: np.ndarray
    configuration: np.ndarray


@dataclass
class ReachModel:
    """The reach of one frame in one stance (module docstring). Queries refine misses with the
    model's own Pinocchio data (a lock serialises them)."""

    frame: str
    stance: tuple[str, ...]
    positions: np.ndarray  # (N, 3) world positions of the frame
    rotations: np.ndarray  # (N, 3, 3) its world rotations
    configurations: np.ndarray  # (S, nq) stance configurations
    sample_stance: np.ndarray  # (N,) the stance configuration of each sample
    chain: np.ndarray  # velocity indices of the sampled joints
    chain_values: np.ndarray  # (N, len(chain)) their angles
    held: HeldFrames  # the stance contacts at home (and the root, when held upright)
    support: np.ndarray  # world x, y of the stance's support
    model: pin.Model
    origin: str = "built"  # "built" or "disk": where this instance came from
    _tree: cKDTree = field(init=False, repr=False)
    _data: pin.Data = field(init=False, repr=False)
    _lock: threading.Lock = field(init=False, repr=False, default_factory=threading.Lock)

    def __post_init__(self) -> None:
        self._tree = cKDTree(self.positions) if len(self.positions) else None
        self._data = self.model.createData()
        self._frame = self.model.getFrameId(self.frame)
        self._edges = halfplanes(self.support)
        self._centre = self.support.mean(axis=0) if len(self.support) else np.zeros(2)
        self._axes_by_axis: dict[bytes, np.ndarray] = {}

    @property
    def empty(self) -> bool:
        """True when no configuration balances on the stance (e.g. a point contact alone)."""
        return len(self.positions) == 0

    def _axes(self, axis: np.ndarray) -> np.ndarray:
        """World directions ``(N, 3)`` of the frame's ``axis`` in every sample (kept per axis)."""
        key = axis.tobytes()
        axes = self._axes_by_axis.get(key)
        if axes is None:
            axes = self._axes_by_axis[key] = np.ascontiguousarray(self.rotations.astype(float) @ axis)
        return axes

    def configuration(self, sample: int) -> np.ndarray:
        """The whole-body configuration of a sample."""
        q = self.configurations[self.sample_stance[sample]].copy()
        q[self.chain + 1] = self.chain_values[sample]
        return q

    def point_miss(self, point: np.ndarray, tolerance: float) -> ReachMiss:
        """The closest the frame's origin comes to the world ``point`` (within ``tolerance``:
        reachable)."""
        point = np.asarray(point, dtype=float).reshape(3)
        if self.empty:
            return ReachMiss(np.inf, point, np.zeros(0))
        distances, indices = self._tree.query(point, k=min(64, len(self.positions)))
        indices = np.atleast_1d(indices)
        first = int(indices[0])
        best = ReachMiss(float(np.atleast_1d(distances)[0]), self.positions[first].copy(), self.configuration(first))

        def measure(data: pin.Data) -> tuple[float, np.ndarray]:
            position = data.oMf[self._frame].translation
            return float(np.linalg.norm(point - position)), position.copy()

        return self._refine(indices, [position_objective(self._frame, point)], measure, best, tolerance)

    def gaze_miss(self, target: np.ndarray, axis: np.ndarray, tolerance: float) -> ReachMiss:
        """The smallest angle (rad) the frame's ``axis`` (frame coordinates) makes with the
        direction to the world point ``target`` (within ``tolerance``: reachable)."""
        target = np.asarray(target, dtype=float).reshape(3)
        axis = np.asarray(axis, dtype=float).reshape(3) / np.linalg.norm(axis)
        if self.empty:
            return ReachMiss(np.inf, target, np.zeros(0))
        angles = _angles(self._axes(axis), target - self.positions)
        nearest = np.argpartition(angles, 63)[:64] if len(angles) > 64 else np.arange(len(angles))
        order = nearest[np.argsort(angles[nearest])]
        first = int(order[0])
        sight = _sight_point(self.positions[first], self.rotations[first] @ axis, target)
        best = ReachMiss(float(angles[first]), sight, self.configuration(first))

        def measure(data: pin.Data) -> tuple[float, np.ndarray]:
            placement = data.oMf[self._frame]
            u = placement.rotation @ axis
            return float(_angles(u[None, :], (target - placement.translation)[None, :])[0]), \
                _sight_point(placement.translation, u, target)

        return self._refine(order, [gaze_objective(self._frame, axis, target)], measure, best, tolerance)

    def _refine(self, nearest: np.ndarray, objectives: list[Objective],
                measure: Callable[[pin.Data], tuple[float, np.ndarray]], best: ReachMiss,
                tolerance: float) -> ReachMiss:
        """``best`` (the nearest sample) when it is within ``tolerance``; else IK on the chain's
        joints from the :data:`REFINE` nearest samples (of different stance configurations
        first), balance kept, and the closest balanced configuration it passed through."""
        if best.distance <= tolerance or not len(self.chain):
            return best
        assert self._edges is not None  # samples exist (callers return early when empty): the support has an area
        starts: list[int] = []
        for index in nearest:  # spread the starts over stance configurations
            if self.sample_stance[index] not in {self.sample_stance[s] for s in starts}:
                starts.append(int(index))
            if len(starts) == REFINE:
                break
        starts += [int(i) for i in nearest if int(i) not in starts][: REFINE - len(starts)]
        movable = np.zeros(self.model.nv, dtype=bool)
        movable[self.chain] = True
        balance = [balance_objective(self._edges, self._centre, BALANCE_MARGIN, weight=10.0)]
        with self._lock:
            model, data = self.model, self._data
            for start in starts:
                q = self.configuration(start)
                for _ in range(REFINE_STEPS):  # each step leaves ``data`` at the configuration it started from
                    q_next = ik_step(model, data, q, self.held, balance + objectives, movable)
                    if _balanced(data.com[0], self._edges, slack=2e-3):
                        distance, closest = measure(data)
                        if distance < best.distance:
                            best = ReachMiss(distance, closest, q)
                            if distance <= tolerance:
                                return best
                    if np.max(np.abs(q_next - q)) < 1e-5:  # converged from this start
                        break
                    q = q_next
        return best


def _angles(axes: np.ndarray, sights: np.ndarray) -> np.ndarray:
    """Angles (rad) between rows of unit ``axes`` and rows of ``sights`` (any length)."""
    lengths = np.maximum(np.linalg.norm(sights, axis=1), 1e-9)
    return np.arccos(np.clip(np.einsum("ij,ij->i", axes, sights) / lengths, -1.0, 1.0))


def _sight_point(origin: np.ndarray, axis: np.ndarray, target: np.ndarray) -> np.ndarray:
    """The point of the line of sight (``origin`` along ``axis``) nearest ``target``."""
    return origin + max(float((target - origin) @ axis), 0.0) * axis


# -- building, caching ---------------------------------------------------------------------------
_LOADED: dict[str, ReachModel] = {}
_BUILDING: dict[str, threading.Lock] = {}
_LOADED_LOCK = threading.Lock()


def reach_model(robot: RobotModel, frame: str, contacts: Sequence[str], upright: Upright | None = None) -> ReachModel:
    """The reach model of ``frame`` with the stance of ``contacts`` (:func:`stance_contacts`) and,
    with ``upright``, the root held at that orientation: from memory, from the disk cache, or built
    and saved (module docstring). ``robot``'s own data is not touched."""
    digest = _content_digest(robot.robot)
    home = _home(robot, digest)
    stance = tuple(sorted(c for c in contacts if c in home.floor))
    key = cache_key(digest, frame, stance, upright)
    loaded = _LOADED.get(key)
    if loaded is None:  # one build per key at a time; lookups of other models go on meanwhile
        with _LOADED_LOCK:
            lock = _BUILDING.setdefault(key, threading.Lock())
        with lock:
            loaded = _LOADED.get(key)
            if loaded is None:
                path = cache_file(robot.robot, frame, key)
                loaded = _LOADED[key] = load_or_build(robot.robot, home.model, home.q, frame, stance, upright, path)
    return loaded


def stance_contacts(robot: RobotModel, contacts: Sequence[str]) -> tuple[str, ...]:
    """The contacts among ``contacts`` that stand on the floor at home (sorted): the stance a
    reach model holds (:func:`floor_contacts`)."""
    home = _home(robot, _content_digest(robot.robot))
    return tuple(sorted(c for c in contacts if c in home.floor))


@dataclass(frozen=True)
class _Home:
    """A robot's model (a copy: reach models only read it) and its home configuration."""

    model: pin.Model
    q: np.ndarray
    floor: frozenset[str]  # its contacts that stand on the floor at home


_HOMES: dict[str, _Home] = {}


def _home(robot: RobotModel, digest: str) -> _Home:
    home = _HOMES.get(digest)
    if home is None:
        model = pin.Model(robot.model)
        data = model.createData()
        q = home_configuration(model, data, robot.robot)
        home = _HOMES[digest] = _Home(model, q, frozenset(floor_contacts(model, data, q, list(robot.robot.contacts))))
    return home


def cache_key(digest: str, frame: str, stance: Sequence[str], upright: Upright | None) -> str:
    """SHA-256 of what a reach model depends on: the robot's files (``digest``,
    :func:`_content_digest`), the frame, the stance, the upright hold and the build's constants."""
    held = upright.key() if upright is not None else ""
    text = f"{digest}|{frame}|{','.join(stance)}|{held}|{BUILD_VERSION}|{STANCES}|{SAMPLES}"
    return hashlib.sha256(text.encode()).hexdigest()


def cache_file(description: RobotDescription, frame: str, key: str) -> Path:
    safe = "".join(c if c.isalnum() or c in "-_" else "_" for c in f"{description.name}-{frame}")
    return cache_dir() / "reach" / f"{safe}-{key[:16]}.npz"


def _content_digest(description: RobotDescription) -> str:
    """SHA-256 of the robot description file and its URDF (re-read when either changes)."""
    stamps = []
    for path in (Path(description.source), Path(description.urdf_path)):
        stat = path.stat()
        stamps.append((str(path), stat.st_mtime_ns, stat.st_size))
    return _digest_of(tuple(stamps))


@lru_cache(maxsize=32)
def _digest_of(stamps: tuple[tuple[str, int, int], ...]) -> str:
    digest = hashlib.sha256()
    for path, _, _ in stamps:
        digest.update(Path(path).read_bytes())
    return digest.hexdigest()


def load_or_build(description: RobotDescription, model: pin.Model, q_home: np.ndarray, frame: str,
                  stance: tuple[str, ...], upright: Upright | None, path: Path) -> ReachModel:
    """The reach model stored at ``path`` when it is readable and whole, else built and stored
    there (atomically: concurrent runs never read half a file)."""
    data = model.createData()
    held = held_frames(model, data, q_home, description, stance, upright)
    support = stance_support(description, stance, held)
    stored = _read(path)
    if stored is not None:
        return ReachModel(frame, stance, **stored, held=held, support=support, model=model, origin="disk")
    configurations = _stances(description, model, q_home, stance, upright, held, support)
    fid = model.getFrameId(frame)
    chain = chain_joints(model, fid, held)
    edges = halfplanes(support)
    if edges is None or not len(configurations):
        positions, rotations = np.zeros((0, 3)), np.zeros((0, 3, 3), dtype=np.float32)
        stances, angles = np.zeros(0, dtype=np.int32), np.zeros((0, len(chain)), dtype=np.float32)
    else:
        positions, rotations, stances, angles = sample_frame(model, data, configurations, fid, chain, edges,
                                                             np.random.default_rng(0))
    arrays: dict[str, np.ndarray] = {"positions": positions, "rotations": rotations, "configurations": configurations,
              "sample_stance": stances, "chain": chain, "chain_values": angles}
    _write(path, arrays)
    return ReachModel(frame, stance, **arrays, held=held, support=support, model=model)  # type: ignore[arg-type]  # keys: the array fields (_ARRAYS), never origin


def _stances(description: RobotDescription, model: pin.Model, q_home: np.ndarray, stance: tuple[str, ...],
             upright: Upright | None, held: HeldFrames, support: np.ndarray) -> np.ndarray:
    """The stance configurations of a stance, computed once per process (every frame shares them)."""
    key = cache_key(_content_digest(description), "", stance, upright)
    cached = _STANCE_MEMO.get(key)
    if cached is None:
        root = model.getFrameId(description.root_body)
        cached = _STANCE_MEMO[key] = stance_configurations(model, model.createData(), q_home, held, support, root,
                                                           np.random.default_rng(0))
    return cached


_STANCE_MEMO: dict[str, np.ndarray] = {}
_ARRAYS = ("positions", "rotations", "configurations", "sample_stance", "chain", "chain_values")


def _read(path: Path) -> dict[str, np.ndarray] | None:
    try:
        with np.load(path, allow_pickle=False) as stored:
            arrays = {name: stored[name] for name in _ARRAYS}
    except (OSError, KeyError, ValueError, EOFError, zipfile.BadZipFile):  # absent, unreadable, another layout
        return None
    n = len(arrays["positions"])
    if arrays["rotations"].shape != (n, 3, 3) or arrays["sample_stance"].shape != (n,) or \
            arrays["chain_values"].shape != (n, len(arrays["chain"])):
        return None
    return arrays


def _write(path: Path, arrays: dict[str, np.ndarray]) -> None:
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        partial = path.with_suffix(f".{os.getpid()}.{threading.get_ident()}.tmp.npz")
        np.savez(partial, **arrays)  # type: ignore[arg-type]  # the keys are array names (_ARRAYS), never allow_pickle
        os.replace(partial, path)
    except OSError:  # a read-only cache: the model lives in memory only
        pass
