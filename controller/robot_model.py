"""Per-tick kinematics and dynamics of the free-floating robot (the model side of Eq 3).

``RobotModel`` wraps a constant Pinocchio model and one reusable data object. ``update(q, v)``
runs Pinocchio's algorithms once per control tick; task objects then read frame placements,
Jacobians and drift terms ``J̇ v`` from it without recomputing anything. Frames are tracked from
their first request on: every update fills their placements, Jacobians and drifts, and the centre
of mass, in one compiled call into one buffer (``frame_kinematics``, ``frame_work``: what the
compiled tasks and the engine read), and ``frame_jacobian``/``frame_drift`` return read-only views
of those buffers (valid until the next update), not fresh arrays. All world quantities use
Pinocchio's LOCAL_WORLD_ALIGNED convention: origin at the frame, axes of the world, so linear
rows are the frame point's velocity and angular rows the angular velocity, both in world axes.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from wbosc.controller.frame_kinematics import (
    SE3_DOUBLES,
    FrameArrays,
    frame_arrays,
    frame_kinematics,
    frame_placements,
    placement_table,
    support_columns,
)
from wbosc.controller.pinocchio_model import build_pinocchio_model
from wbosc.controller.robot_description import RobotDescription, RobotDescriptionError


class RobotModel:
    """Kinematics and dynamics of the robot at the current state, recomputed by ``update``.

    After ``update``: ``mass_matrix_inverse`` (A⁻¹, from Pinocchio's O(n²) factorised algorithm,
    never a dense inversion), ``bias`` (b + g), centre of mass quantities and frame access by
    name. ``mass_matrix`` (A in Eq 3) is computed on request only: the controller never uses it.
    """

    def __init__(self, robot: RobotDescription, model: pin.Model | None = None) -> None:
        """``model``: ``robot``'s Pinocchio model (:func:`build_pinocchio_model`) when it is built
        already; it is constant, so models may share it (each has data of its own)."""
        self.robot = robot
        self.model: pin.Model = build_pinocchio_model(robot) if model is None else model
        self.data: pin.Data = self.model.createData()
        self.nq: int = self.model.nq
        self.nv: int = self.model.nv
        self.n_actuated: int = self.nv - 6
        self.joint_names: list[str] = [self.model.names[i] for i in range(2, self.model.njoints)]
        self.lower_limits: np.ndarray = self.model.lowerPositionLimit[7:].copy()
        self.upper_limits: np.ndarray = self.model.upperPositionLimit[7:].copy()
        self.effort_limits: np.ndarray = self.model.effortLimit[6:].copy()
        self.total_mass: float = float(sum(inertia.mass for inertia in self.model.inertias))
        self.q = pin.neutral(self.model)
        self.v = np.zeros(self.nv)
        self._zero_acceleration = np.zeros(self.nv)
        self._frame_ids: dict[str, int] = {}
        self.update_count = 0  # increments on every update: lets tasks cache per-tick work
        self._mass_matrix_stamp = -1
        # live views into the data Pinocchio writes in place (its matrices and vectors keep their
        # size): each attribute access or std::vector index builds a new view, ~1 µs in a tick
        self._com = self.data.com[0]
        self._acom = self.data.acom[0]
        self._com_jacobian = self.data.Jcom
        self._bias = self.data.nle
        self._mass_matrix_inverse = self.data.Minv
        self._joint_jacobians = self.data.J
        self._joint_jacobian_rates = self.data.dJ
        #: every frame's placement as one (frames, 12) array: a view of Pinocchio's, or a copy
        #: refreshed for the tracked frames each update where Pinocchio's is not contiguous
        self._placement_view = placement_table(self.data)
        self._placements = (self._placement_view if self._placement_view is not None
                            else np.zeros((self.model.nframes, SE3_DOUBLES)))
        # tracked frames: slot per frame id, support columns, the buffer the kernels fill
        self._slots: dict[str, int] = {}
        self._tracked: list[int] = []
        self._supports: list[np.ndarray] = []
        self._translations: list[np.ndarray] = []  # live views of data.oMf[frame].translation
        self._rotations: list[np.ndarray] = []  # live views of data.oMf[frame].rotation
        self._placement_refs: dict[str, pin.SE3] = {}  # live references into data.oMf
        #: ``FrameArrays`` of the tracked frames (rebuilt, larger, when a frame is first tracked)
        self.frame_work = frame_arrays([], [], self.nv)
        self._frames: FrameArrays = self.frame_work.views[FrameArrays]
        self._jacobian_views: list[np.ndarray] = []
        self._drift_views: list[np.ndarray] = []

    # -- naming -----------------------------------------------------------------------------
    def frame_id(self, name: str) -> int:
        """Id of a named frame (description frame, ``contact:<name>`` or any URDF link)."""
        fid = self._frame_ids.get(name)
        if fid is None:
            if not self.model.existFrame(name):
                known = ", ".join(sorted(self.robot.frames))
                raise RobotDescriptionError(f"unknown frame '{name}'; named frames: {known}")
            fid = self._frame_ids[name] = self.model.getFrameId(name)
        return fid

    def rigid_body_of(self, frame: str) -> str:
        """Name of the joint that moves a frame's body (frames on links welded by fixed joints
        share it: they are on one rigid body)."""
        return str(self.model.names[self.model.frames[self.frame_id(frame)].parentJoint])

    def joints_carrying(self, frame: str) -> list[str]:
        """The actuated joints between a frame's body and the floating base, base first (the chain
        a contact on that frame closes with the ground)."""
        path = self.model.supports[self.model.frames[self.frame_id(frame)].parentJoint]
        return [str(self.model.names[joint]) for joint in path if joint > 1]  # 0: the universe, 1: the base

    def joint_index(self, name: str) -> int:
        """Index of an actuated joint in the 0..n-1 joint vector."""
        try:
            return self.joint_names.index(name)
        except ValueError:
            raise RobotDescriptionError(f"unknown joint '{name}'") from None

    def home_joint_positions(self) -> np.ndarray:
        """Joint angles of the description's home posture (unlisted joints at 0)."""
        home = np.zeros(self.n_actuated)
        for name, value in self.robot.home.items():
            home[self.joint_index(name)] = value
        return home

    # -- per tick ---------------------------------------------------------------------------
    def update(self, q: np.ndarray, v: np.ndarray) -> None:
        """Compute everything a control tick needs at state (q, v), once.

        The centre of mass runs with zero acceleration so that its "acceleration" is the drift
        J̇_com v of Eq 38-39; frame drifts come from the joint Jacobians' time variation. No
        ``crba``: A⁻¹ comes from its own O(n²) algorithm and A itself is never needed per tick.
        """
        model, data = self.model, self.data
        self.update_count += 1
        self.q = q
        self.v = v
        pin.centerOfMass(model, data, q, v, self._zero_acceleration, False)
        pin.computeJointJacobiansTimeVariation(model, data, q, v)
        pin.jacobianCenterOfMass(model, data, False)
        pin.nonLinearEffects(model, data, q, v)
        pin.updateFramePlacements(model, data)
        pin.computeMinverse(model, data, q)
        self._update_frames()

    def update_kinematics(self, q: np.ndarray, v: np.ndarray) -> None:
        """Positions and velocities only: frame placements and the centre of mass at (q, v).

        The servo ticks of a multi-rate loop (seed section 5) run this: task errors are fresh,
        while Jacobians, drifts, A⁻¹ and b + g stay those of the last ``update`` (the model tick).
        """
        self.update_count += 1
        self.q = q
        self.v = v
        pin.centerOfMass(self.model, self.data, q, v, False)
        pin.updateFramePlacements(self.model, self.data)
        frame_placements(self._copied_placements(), self._com, *self.frame_work.arrays)

    def _update_frames(self) -> None:
        frame_kinematics(self._joint_jacobians, self._joint_jacobian_rates, self.v, self._copied_placements(),
                         self._com, self._com_jacobian, self._acom, *self.frame_work.arrays)

    def _copied_placements(self) -> np.ndarray:
        """The placement table, refreshed for the tracked frames where it is a copy."""
        if self._placement_view is None:
            for frame, translation, rotation in zip(self._tracked, self._translations, self._rotations):
                self._placements[frame, :9] = rotation.T.reshape(-1)
                self._placements[frame, 9:] = translation
        return self._placements

    def frame_slot(self, name: str) -> int:
        """Index of a frame in ``frame_jacobians``/``frame_drifts``; a frame asked for the first
        time is tracked from now on (the buffers grow: index them again after this call)."""
        slot = self._slots.get(name)
        if slot is None:
            frame = self.frame_id(name)
            if frame in self._tracked:
                slot = self._slots[name] = self._tracked.index(frame)
                return slot
            slot = self._slots[name] = len(self._tracked)
            self._tracked.append(frame)
            self._supports.append(support_columns(self.model, frame))
            self._translations.append(self.data.oMf[frame].translation)
            self._rotations.append(self.data.oMf[frame].rotation)
            self.frame_work = frame_arrays(self._supports, self._tracked, self.nv)
            self._frames = self.frame_work.views[FrameArrays]
            self._jacobian_views = [self._read_only(self._frames.jacobians[i]) for i in range(len(self._tracked))]
            self._drift_views = [self._read_only(self._frames.drifts[i]) for i in range(len(self._tracked))]
            self._update_frames()
        return slot

    def tracked_frame(self, name: str) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """World position and rotation (live views, as ``tracked_pose``), Jacobian and drift
        (read-only views, as ``frame_jacobian`` and ``frame_drift``) of a frame, tracked from now
        on: what a frame task reads every tick, in one call."""
        slot = self.frame_slot(name)
        return self._translations[slot], self._rotations[slot], self._jacobian_views[slot], self._drift_views[slot]

    def tracked_pose(self, slot: int) -> tuple[np.ndarray, np.ndarray]:
        """World position and rotation of the tracked frame in ``slot`` (``frame_slot``): live views
        into the model data, which follow every update (``update_kinematics`` too); copy to keep."""
        return self._translations[slot], self._rotations[slot]

    @property
    def frame_jacobians(self) -> np.ndarray:
        """(k, 6, nv) Jacobians of the tracked frames, by ``frame_slot`` (read only)."""
        return self._frames.jacobians

    @property
    def frame_drifts(self) -> np.ndarray:
        """(k, 6) drifts J̇ v of the tracked frames, by ``frame_slot`` (read only)."""
        return self._frames.drifts

    @staticmethod
    def _read_only(view: np.ndarray) -> np.ndarray:
        view.flags.writeable = False
        return view

    @property
    def mass_matrix(self) -> np.ndarray:
        """A (Eq 3) at the last update, computed (``crba``) on the first request after it."""
        if self._mass_matrix_stamp != self.update_count:
            pin.crba(self.model, self.data, self.q)
            self._mass_matrix_stamp = self.update_count
        return self.data.M

    @property
    def mass_matrix_inverse(self) -> np.ndarray:
        return self._mass_matrix_inverse

    @property
    def bias(self) -> np.ndarray:
        """Coriolis, centrifugal and gravity forces b + g of Eq 3."""
        return self._bias

    @property
    def joint_positions(self) -> np.ndarray:
        return self.q[7:]

    @property
    def joint_velocities(self) -> np.ndarray:
        return self.v[6:]

    def com(self) -> np.ndarray:
        """World centre of mass at the last update: a live view (it follows updates; copy to keep)."""
        return self._com

    def com_jacobian(self) -> np.ndarray:
        return self._com_jacobian

    def com_drift(self) -> np.ndarray:
        """J̇_com v of the last ``update`` (``update_kinematics`` keeps it)."""
        return self._frames.com_drift

    def frame_placement(self, name: str) -> pin.SE3:
        """World placement of a frame: a live reference into the model data (it follows updates)."""
        placement = self._placement_refs.get(name)
        if placement is None:
            placement = self._placement_refs[name] = self.data.oMf[self.frame_id(name)]
        return placement

    def frame_jacobian(self, name: str) -> np.ndarray:
        """6 x nv Jacobian [linear; angular] of the frame, world axes (read-only view)."""
        slot = self.frame_slot(name)  # may grow the buffers: look it up first
        return self._jacobian_views[slot]

    def frame_drift(self, name: str) -> np.ndarray:
        """J̇ v of the frame (classical acceleration at zero joint acceleration), world axes
        (read-only view)."""
        slot = self.frame_slot(name)
        return self._drift_views[slot]
