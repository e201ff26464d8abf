"""Per-tick kinematics and dynamics of the free-floating robot (the model side of Eq 3).

``RobotModel`` wraps a constant Pinocchio model and one reusable data object. ``update(q, v)``
runs Pinocchio's algorithms once per control tick; task objects then read frame placements,
Jacobians and drift terms ``J̇ v`` from it without recomputing anything. All world quantities use
Pinocchio's LOCAL_WORLD_ALIGNED convention: origin at the frame, axes of the world, so linear
rows are the frame point's velocity and angular rows the angular velocity, both in world axes.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from wbosc.controller.pinocchio_model import build_pinocchio_model
from wbosc.controller.robot_description import RobotDescription, RobotDescriptionError

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


class RobotModel:
    """Kinematics and dynamics of the robot at the current state, recomputed by ``update``.

    After ``update``: ``mass_matrix`` (A in Eq 3), ``mass_matrix_inverse`` (A⁻¹, from
    Pinocchio's O(n²) factorised algorithm, never a dense inversion), ``bias`` (b + g),
    centre of mass quantities and frame access by name.
    """

    def __init__(self, robot: RobotDescription) -> None:
        self.robot = robot
        self.model: pin.Model = build_pinocchio_model(robot)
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

        Forward kinematics runs with zero acceleration so that frame "accelerations" are the
        drift terms J̇ v used by Eq 38-39.
        """
        model, data = self.model, self.data
        self.update_count += 1
        self.q = q
        self.v = v
        pin.forwardKinematics(model, data, q, v, self._zero_acceleration)
        pin.centerOfMass(model, data, pin.KinematicLevel.ACCELERATION, False)
        pin.crba(model, data, q)
        pin.nonLinearEffects(model, data, q, v)
        pin.computeJointJacobians(model, data)
        pin.jacobianCenterOfMass(model, data, False)
        pin.updateFramePlacements(model, data)
        pin.computeMinverse(model, data, q)

    @property
    def mass_matrix(self) -> np.ndarray:
        return self.data.M

    @property
    def mass_matrix_inverse(self) -> np.ndarray:
        return self.data.Minv

    @property
    def bias(self) -> np.ndarray:
        """Coriolis, centrifugal and gravity forces b + g of Eq 3."""
        return self.data.nle

    @property
    def joint_positions(self) -> np.ndarray:
        return self.q[7:]

    @property
    def joint_velocities(self) -> np.ndarray:
        return self.v[6:]

    def com(self) -> np.ndarray:
        return self.data.com[0]

    def com_jacobian(self) -> np.ndarray:
        return self.data.Jcom

    def com_drift(self) -> np.ndarray:
        """J̇_com v."""
        return self.data.acom[0]

    def frame_placement(self, name: str) -> pin.SE3:
        return self.data.oMf[self.frame_id(name)]

    def frame_jacobian(self, name: str) -> np.ndarray:
        """6 x nv Jacobian [linear; angular] of the frame, world axes."""
        return pin.getFrameJacobian(self.model, self.data, self.frame_id(name), _LWA)

    def frame_drift(self, name: str) -> np.ndarray:
        """J̇ v of the frame (classical acceleration at zero joint acceleration), world axes."""
        return pin.getFrameClassicalAcceleration(self.model, self.data, self.frame_id(name), _LWA).vector
