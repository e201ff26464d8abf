"""The simulated robot: a torque-controlled MuJoCo model built from a robot description.

The model is compiled at run time from the description's URDF (no copied model files), then
completed with :class:`mujoco.MjSpec` (built in :mod:`~wbosc.controller.mujoco_spec`):

* a free joint on the root body (MuJoCo imports URDFs fixed-base), so the generalized
  coordinates match Pinocchio's free-flyer model;
* one ``motor`` actuator per hinge, control range = the URDF effort limit. There are no position
  servos, welds or equality constraints: the controller's torques are the only thing holding the
  robot up;
* the description's rotor armature on every hinge (the Pinocchio model uses the same value), and
  no joint damping or friction loss: the controller's model has neither, so the URDF's
  ``<dynamics damping friction>`` (which MuJoCo's URDF import would turn into both) are dropped;
* a floor plane, a light and the scene objects (:mod:`wbosc.controller.scene`);
* ``implicitfast`` integration (the light wrists make explicit Euler unstable), 1 kHz default.

Collisions: robot collision geoms (the URDF's meshes and primitives, including the four 5 mm
sole spheres per foot) collide with the environment (floor, scene objects) but not with each
other, because the G1 meshes overlap at the joints in every posture (contype/conaffinity bits,
see :mod:`wbosc.controller.scene`). Contacts use elliptic friction cones (true Coulomb cones, as in the
controller's friction model), ``condim`` 3 and the description's friction coefficient on the
robot and the floor. With a sphere at each sole corner, a foot carries normal and tangential
force and all three moments, like a flat foot.

Joint order: MuJoCo numbers the hinges as the URDF lists them, Pinocchio by its depth-first
traversal of the tree; they agree for some robots only. The plant maps by joint name: its state,
reset and home configurations, torques and effort limits are in the order of
:attr:`MujocoPlant.joint_names`, by default the controller model's
(:func:`~wbosc.controller.pinocchio_model.model_joint_names`).

URDF links joined by fixed joints are fused into their parent body (``fusestatic``), e.g. the
G1's ``right_rubber_hand`` into ``right_wrist_yaw_link``; :meth:`MujocoPlant.link_body` maps any
URDF link to its MuJoCo body and the link origin's offset in it.
"""

from __future__ import annotations

import difflib
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np

from wbosc.controller.driven_objects import DrivenObject
from wbosc.controller.kernel_cache import njit
from wbosc.controller.mujoco_contact_wrenches import link_contact_wrenches
from wbosc.controller.mujoco_contact_wrenches import load_kernels as load_contact_wrench_kernels
from wbosc.controller.mujoco_geometry import drawn_bodies, scene_geometry
from wbosc.controller.mujoco_spec import FLOOR_NAME, build_spec, link_offsets, reference_frames
from wbosc.controller.pinocchio_model import model_joint_names
from wbosc.controller.plant import BodyMesh, PhysicsOptions
from wbosc.controller.robot_description import RobotDescription, RobotDescriptionError
from wbosc.controller.rotations import rpy_to_quat_wxyz
from wbosc.controller.scene import (
    ROBOT_COLLISION_BIT,
    SceneObject,
)
from wbosc.controller.state_conversion import pinocchio_state, pinocchio_to_mujoco

#: Penetration of the lowest sole sphere in the home pose (m): starts in contact without a drop
#: or a bounce; standing, the G1's sole spheres settle 0.55-0.65 mm deep with MuJoCo's default
#: contact softness.
HOME_PENETRATION = 5e-4
#: At home, flat-contact bodies whose lowest geom is within this height (m) of the lowest are feet.
FOOT_HEIGHT_TOLERANCE = 0.05


@dataclass(frozen=True)
class _JointLayout:
    """Where each actuated joint (in the controller's order, ``names``) lives in MuJoCo: its
    ``qpos`` and ``qvel`` addresses and its actuator (named after the joint)."""

    names: list[str]
    qpos: np.ndarray
    qvel: np.ndarray
    ctrl: np.ndarray

    @classmethod
    def of(cls, m: mujoco.MjModel, robot: RobotDescription, joint_order: Sequence[str] | None,
           root_id: int) -> _JointLayout:
        """The layout of the robot's hinges (the bodies under ``root_id``), checked: the root's free
        joint first, then the hinges, which ``joint_order`` (default: the model's order) names."""
        hinges = [j for j in range(m.njnt)
                  if m.jnt_type[j] == mujoco.mjtJoint.mjJNT_HINGE and int(m.body_rootid[m.jnt_bodyid[j]]) == root_id]
        if m.jnt_type[0] != mujoco.mjtJoint.mjJNT_FREE or hinges != list(range(1, len(hinges) + 1)):
            raise RobotDescriptionError(f"{robot.source}: expected the root free joint first, then the robot's hinges")
        hinge_ids = {m.joint(j).name: j for j in hinges}
        names = list(model_joint_names(robot) if joint_order is None else joint_order)
        if sorted(names) != sorted(hinge_ids):
            raise RobotDescriptionError(
                f"{robot.source}: joint_order {names} does not name the URDF's hinges {sorted(hinge_ids)}")
        return cls(names,
                   np.array([m.jnt_qposadr[hinge_ids[name]] for name in names], dtype=int),
                   np.array([m.jnt_dofadr[hinge_ids[name]] for name in names], dtype=int),
                   np.array([mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_ACTUATOR, name) for name in names], dtype=int))


def _write_configuration(data: mujoco.MjData, qpos_index: np.ndarray, q: np.ndarray) -> None:
    """Put Pinocchio configuration ``q`` into MuJoCo's ``qpos`` (joint j at ``qpos_index[j]``)."""
    data.qpos[:7] = pinocchio_to_mujoco(q[:7], np.zeros(6))[0]
    data.qpos[qpos_index] = q[7:]


def _home_configuration(m: mujoco.MjModel, data: mujoco.MjData, robot: RobotDescription, layout: _JointLayout,
                        floor_geom: int, flat_geoms: list[int]) -> tuple[np.ndarray, list[int]]:
    """The home configuration (Pinocchio ``q``) and the feet: the geoms of the flat-contact bodies
    that are lowest at home (within :data:`FOOT_HEIGHT_TOLERANCE`), the ones that stand on the
    floor (a flat hand contact is not a foot: a hand on the floor is a fall). Leaves ``data`` at
    that configuration."""
    q = np.zeros(7 + len(layout.names))
    q[3:7] = rpy_to_quat_wxyz(robot.home_base_rpy)[[1, 2, 3, 0]]  # Pinocchio: x, y, z, w
    for name, angle in robot.home.items():
        if name not in layout.names:
            where = robot.positions.at("home", name) if robot.positions else f"{robot.source}: home"
            close = difflib.get_close_matches(name, layout.names, n=1)
            hint = f"; did you mean '{close[0]}'?" if close else ""
            raise RobotDescriptionError(f"{where}: '{name}' is not an actuated joint{hint}")
        q[7 + layout.names.index(name)] = angle
    _write_configuration(data, layout.qpos, q)
    mujoco.mj_kinematics(m, data)
    heights = {g: mujoco.mj_geomDistance(m, data, g, floor_geom, 10.0, None) for g in flat_geoms}
    lowest = min(heights.values())
    standing = {int(m.geom_bodyid[g]) for g, h in heights.items() if h <= lowest + FOOT_HEIGHT_TOLERANCE}
    q[2] = -lowest - HOME_PENETRATION
    return q, [g for g in flat_geoms if int(m.geom_bodyid[g]) in standing]


class MujocoPlant:
    """MuJoCo simulation of one robot plus scene objects, driven by joint torques (a
    :class:`~wbosc.controller.plant.Plant`).

    State in and out uses Pinocchio's conventions (``q`` (nq,), ``v`` (nv,), see
    :mod:`wbosc.controller.state_conversion`), joints in the order of ``joint_order`` (default:
    the controller model's), mapped to MuJoCo's by name. The robot's coordinates come first in
    MuJoCo's ``qpos``/``qvel``; the scene objects' joints follow.
    """

    def __init__(
        self,
        robot: RobotDescription,
        scene: Sequence[SceneObject] = (),
        timestep: float = 0.001,
        physics: PhysicsOptions = PhysicsOptions(),  # noqa: B008 (a frozen dataclass: one shared default is safe)
        joint_order: Sequence[str] | None = None,
    ) -> None:
        self.robot = robot
        self.physics = physics
        spec = build_spec(robot, scene, timestep)
        spec.option.impratio = physics.impratio
        spec.option.noslip_iterations = physics.noslip_iterations
        frames = reference_frames(spec)
        try:
            self.model: mujoco.MjModel = spec.compile()
        except ValueError as exc:  # e.g. an inertia the description's settings leave invalid
            raise RobotDescriptionError(f"{robot.source}: MuJoCo cannot compile the robot: {exc}") from exc
        self.data = mujoco.MjData(self.model)
        m = self.model

        self._root_id = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, robot.root_body)
        self._body_ids: dict[tuple[str, ...], np.ndarray] = {}  # MuJoCo bodies of link-name tuples (contact_wrenches)
        self._links = {
            name: entry
            for name, entry in link_offsets(frames, m).items()
            if self._is_robot_body(entry[0])
        }
        layout = _JointLayout.of(m, robot, joint_order, self._root_id)
        self.joint_names: list[str] = layout.names
        self._qpos_index, self._qvel_index, self._ctrl_index = layout.qpos, layout.qvel, layout.ctrl
        self.effort_limit: np.ndarray = m.actuator_ctrlrange[self._ctrl_index, 1].copy()
        self._nq = 7 + len(layout.names)
        self._nv = 6 + len(layout.names)
        self._scene_names = [obj.name for obj in scene]
        #: driven (``mocap``) objects and their commanded motion (:mod:`wbosc.controller.driven_objects`)
        self._driven = {obj.name: DrivenObject.of(m, obj.name) for obj in scene if obj.mobility == "mocap"}

        self._floor_geom = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, FLOOR_NAME)
        flat_bodies = {self.link_body(c.body)[0] for c in robot.contacts.values() if c.kind == "flat"}
        robot_geoms = [
            g for g in range(m.ngeom)
            if m.geom_contype[g] == ROBOT_COLLISION_BIT and self._is_robot_body(m.geom_bodyid[g])
        ]
        flat_geoms = [g for g in robot_geoms if m.geom_bodyid[g] in flat_bodies]
        if not flat_geoms:
            raise RobotDescriptionError(f"{robot.source}: no collision geom on any flat contact body")
        self._home_q, self._foot_geoms = _home_configuration(m, self.data, robot, layout, self._floor_geom, flat_geoms)
        ground_bodies = {self.link_body(link)[0] for link in robot.fall.ground_links}
        allowed = set(self._foot_geoms) | {g for g in robot_geoms if m.geom_bodyid[g] in ground_bodies}
        self._non_foot_mask = np.zeros(m.ngeom, dtype=np.bool_)  # robot geoms that must not touch the floor: ``fallen``
        self._non_foot_mask[sorted(set(robot_geoms) - allowed)] = True
        #: root body height below which the robot has fallen (m): the description's fraction of home
        self.fallen_height = robot.fall.root_height * float(self._home_q[2])
        self.reset()
        self._load_kernels()

    def _load_kernels(self) -> None:
        """Compile or load the plant's kernels (the floor-touch check, the contact wrenches) now,
        on a copy of its state at home, where the feet touch the floor: with all its contacts
        (strided views) and with one (contiguous, as numba types any single contact, or none).
        Each was first called mid-run: the first tick with contacts (0.7 s on a fresh cache,
        measured), and the first tick with a single contact (screws.yaml, 3.5 s in)."""
        scratch = mujoco.MjData(self.model)
        scratch.qpos[:] = self.data.qpos
        mujoco.mj_forward(self.model, scratch)
        contacts = scratch.contact
        for cut in (slice(None), slice(1)):
            _touches_floor(contacts.geom1[cut], contacts.geom2[cut], self._floor_geom, self._non_foot_mask)
            load_contact_wrench_kernels(self.model, scratch, cut)

    # ------------------------------------------------------------------ lookups
    def _is_robot_body(self, body_id: int) -> bool:
        return int(self.model.body_rootid[body_id]) == self._root_id

    def link_body(self, link: str) -> tuple[int, np.ndarray, np.ndarray]:
        """MuJoCo body holding URDF link ``link``: ``(body id, position (3,), rotation (3, 3))``.

        The link frame's placement in the body frame: a point ``p`` of the link is at
        ``position + rotation @ p`` in the body. Non-identity only for links that ``fusestatic``
        fused into a parent body (e.g. G1 ``right_rubber_hand`` into ``right_wrist_yaw_link``).
        """
        if link not in self._links:
            raise KeyError(f"'{link}' is not a link of robot '{self.robot.name}'")
        body_id, position, rotation = self._links[link]
        return body_id, position.copy(), rotation.copy()

    def _scene_object_check(self, name: str) -> None:
        if name not in self._scene_names:
            raise KeyError(f"no scene object named '{name}'; objects: {self._scene_names}")

    # ------------------------------------------------------------------ state
    @property
    def foot_geoms(self) -> tuple[int, ...]:
        """MuJoCo geoms of the feet: those of the flat-contact bodies that stand on the floor at home."""
        return tuple(self._foot_geoms)

    def home_configuration(self) -> np.ndarray:
        """Pinocchio ``q`` of the home posture, base at x = y = 0 turned by the description's
        ``home_base_rpy`` (default level), soles on the floor.

        The base height puts the lowest sole sphere :data:`HOME_PENETRATION` into the floor.
        """
        return self._home_q.copy()

    def reset(self, q: np.ndarray | None = None) -> None:
        """Reset the simulation (time, scene objects) and put the robot at ``q`` at rest."""
        q = self._home_q if q is None else np.asarray(q, dtype=float)
        if q.shape != (self._nq,) or not np.all(np.isfinite(q)):
            raise ValueError(
                f"reset: expected a finite configuration of shape ({self._nq},), got {q.shape}"
            )
        mujoco.mj_resetData(self.model, self.data)
        self._write_configuration(q)
        for driven in self._driven.values():
            driven.hold(self.data.qpos)
        mujoco.mj_forward(self.model, self.data)

    def set_state(self, q: np.ndarray, v: np.ndarray) -> None:
        """Put the robot at Pinocchio ``(q, v)`` without stepping (time and objects unchanged),
        MuJoCo's kinematics and dynamics computed there (``mj_forward``): to compare them with
        the controller's model (:mod:`wbosc.controller.model_agreement`)."""
        self._write_configuration(np.asarray(q, dtype=float))
        qvel = pinocchio_to_mujoco(np.asarray(q, dtype=float), np.asarray(v, dtype=float))[1]
        self.data.qvel[:6] = qvel[:6]
        self.data.qvel[self._qvel_index] = qvel[6:]
        mujoco.mj_forward(self.model, self.data)

    @property
    def dof_index(self) -> np.ndarray:
        """Where each of the robot's velocity coordinates, in the model's order (base first),
        lives in MuJoCo's ``qvel``."""
        return np.concatenate([np.arange(6), self._qvel_index])

    def _write_configuration(self, q: np.ndarray) -> None:
        """Put Pinocchio configuration ``q`` into MuJoCo's ``qpos`` (joints mapped by name)."""
        _write_configuration(self.data, self._qpos_index, q)

    def state(self) -> tuple[np.ndarray, np.ndarray]:
        """The robot's current Pinocchio ``(q, v)`` (fresh arrays)."""
        return pinocchio_state(self.data.qpos, self.data.qvel, self._qpos_index, self._qvel_index)

    def step(self, tau: np.ndarray) -> None:
        """Apply joint torques ``tau`` (in the order of ``joint_names``) for one time step.

        MuJoCo clips them to the effort limits. Raises ValueError for a wrong shape or any
        non-finite value, so a NaN from the controller never reaches the simulation.
        """
        tau = np.asarray(tau, dtype=float)
        if tau.shape != self.effort_limit.shape or not np.isfinite(tau).all():
            raise ValueError(
                f"step: expected {self.effort_limit.shape[0]} finite joint torques, got {tau!r}"
            )
        self.data.ctrl[self._ctrl_index] = tau
        for driven in self._driven.values():  # on their commanded path through the step
            driven.apply(self.data)
        mujoco.mj_step(self.model, self.data)

    def physics_state(self) -> np.ndarray:
        """Everything MuJoCo needs to continue bit for bit (``mj_getState`` with
        ``mjSTATE_INTEGRATION``: time, positions, velocities, actuation, warm start, mocap...), as
        one float64 vector; what a recording's checkpoints hold and a fork compares."""
        spec = int(mujoco.mjtState.mjSTATE_INTEGRATION)
        state = np.empty(mujoco.mj_stateSize(self.model, spec))
        mujoco.mj_getState(self.model, self.data, state, spec)
        return state

    @property
    def time(self) -> float:
        """Simulated time (s)."""
        return float(self.data.time)

    @property
    def timestep(self) -> float:
        """Simulation time step (s)."""
        return float(self.model.opt.timestep)

    def apply_external_force(self, link: str, force: np.ndarray, point: np.ndarray | None = None) -> None:
        """Push URDF link ``link`` with the world ``force`` (N) at the world ``point`` (default the
        link frame's origin, where it is now) from the next step on, until set again (zero: none);
        :meth:`reset` clears it. MuJoCo's ``xfrc_applied`` acts at the body's centre of mass: the
        moment of the offset is added. Contact sensing does not see it (an unmodelled push)."""
        body_id, _, _ = self.link_body(link)
        force = np.asarray(force, dtype=float).reshape(3)
        point = self.link_pose(link)[0] if point is None else np.asarray(point, dtype=float).reshape(3)
        self.data.xfrc_applied[body_id, :3] = force
        self.data.xfrc_applied[body_id, 3:] = np.cross(point - self.data.xipos[body_id], force)

    # ------------------------------------------------------------------ contacts
    def contact_wrenches(self, bodies: Sequence[str], points: Sequence[np.ndarray]) -> np.ndarray:
        """Contact wrench ``[force; moment]`` of the environment on each robot link (world axes).

        ``bodies`` are URDF link names, ``points`` the world points the moments are taken about.
        Sums every active contact of the link's MuJoCo body (after fusion, the link's whole fused
        body): :func:`~wbosc.controller.mujoco_contact_wrenches.link_contact_wrenches`.
        """
        if len(bodies) == 0 and len(points) == 0:  # a state without contacts (in flight)
            return np.zeros((0, 6))
        at = np.ascontiguousarray(points, dtype=float)
        if at.shape != (len(bodies), 3):
            raise ValueError(f"contact_wrenches: need one 3D point per body, got shape {at.shape}")
        key = tuple(bodies)
        ids = self._body_ids.get(key)
        if ids is None:
            ids = self._body_ids[key] = np.array([self.link_body(name)[0] for name in bodies], dtype=np.int64)
        return link_contact_wrenches(self.model, self.data, ids, at)

    def export_model(self, path: str | Path) -> dict[str, list[int]]:
        """Save the compiled simulation (MuJoCo's binary ``.mjb``) to ``path`` and say where each
        coordinate of the controller's order lives in it (``qpos``, ``qvel`` and ``ctrl`` indices of
        the joints), so that another process (another controller, e.g. ``tsid_compare``) can drive
        the very same simulated robot. The free joint is ``qpos[:7]`` / ``qvel[:6]``."""
        mujoco.mj_saveModel(self.model, str(path), None)
        return {"qpos_index": self._qpos_index.tolist(), "qvel_index": self._qvel_index.tolist(),
                "ctrl_index": self._ctrl_index.tolist(), "joint_names": list(self.joint_names)}

    def fallen(self) -> bool:
        """True if the root body is below :attr:`fallen_height` (the description's ``fall:
        root_height`` times its home height) or a robot geom touches the floor that is neither on
        a foot (a body of one of the description's flat contacts standing at home) nor on one of
        the description's ``fall: ground_links`` (their MuJoCo bodies: a link fused into its
        parent allows the parent's geoms too)."""
        if self.data.xpos[self._root_id, 2] < self.fallen_height:
            return True
        contacts = self.data.contact
        return _touches_floor(contacts.geom1, contacts.geom2, self._floor_geom, self._non_foot_mask)

    def link_pose(self, link: str) -> tuple[np.ndarray, np.ndarray]:
        """World position (3,) and rotation (3, 3) of URDF link ``link``'s frame in the simulation
        (what a motion-capture system would measure; fused links included)."""
        body_id, position, rotation = self.link_body(link)
        body_rotation = self.data.xmat[body_id].reshape(3, 3)
        return self.data.xpos[body_id] + body_rotation @ position, body_rotation @ rotation

    # ------------------------------------------------------------------ scene
    def object_names(self) -> list[str]:
        """Names of the scene objects, in declaration order."""
        return list(self._scene_names)

    def object_radius(self, name: str) -> float:
        """Radius of the sphere enclosing a scene object's geom."""
        self._scene_object_check(name)
        return float(self.model.geom_rbound[mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_GEOM, name)])

    def object_pose(self, name: str) -> tuple[np.ndarray, np.ndarray]:
        """World position and wxyz quaternion of a scene object (its geom, so fixed ones work); a
        driven object's is its commanded pose, where the next step has it."""
        self._scene_object_check(name)
        if name in self._driven:
            pose = self._driven[name].pose
            return pose[:3].copy(), pose[3:].copy()
        geom_id = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_GEOM, name)
        quat = np.empty(4)
        mujoco.mju_mat2Quat(quat, self.data.geom_xmat[geom_id])
        return self.data.geom_xpos[geom_id].copy(), quat

    def set_mocap_pose(self, name: str, position: np.ndarray, quat_wxyz: np.ndarray | None = None,
                       velocity: np.ndarray | None = None, angular_velocity: np.ndarray | None = None,
                       acceleration: np.ndarray | None = None,
                       angular_acceleration: np.ndarray | None = None) -> None:
        """Move a ``mocap`` scene object; takes effect at the next step, with the given velocity and
        accelerating through that step with the given accelerations (world axes; default at rest: a
        jump), which is what contacts with it feel."""
        self._scene_object_check(name)
        if name not in self._driven:
            raise ValueError(f"scene object '{name}' is not a mocap object")
        self._driven[name].command(position, quat_wxyz, velocity, angular_velocity, acceleration, angular_acceleration)

    # ------------------------------------------------------------------ drawing
    def visual_meshes(self, cell: float) -> list[BodyMesh]:
        """Merged visual mesh per body (:mod:`wbosc.controller.mujoco_geometry`)."""
        return scene_geometry(self.model, self._root_id, cell)

    def drawn_body_ids(self) -> np.ndarray:
        """Ids of the bodies :meth:`visual_meshes` draws, in its order (cheap: no mesh is built)."""
        return drawn_bodies(self.model, self._root_id)

    def body_poses(self, body_ids: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """World positions and wxyz quaternions of MuJoCo bodies (ids of :meth:`visual_meshes`)."""
        return self.data.xpos[body_ids].copy(), self.data.xquat[body_ids].copy()


@njit(cache=True)
def _touches_floor(geom1: np.ndarray, geom2: np.ndarray, floor: int, non_foot: np.ndarray) -> bool:
    """Whether a contact pairs the floor with a geom ``non_foot`` marks (by geom id): one compiled
    pass (the plant checks every tick; in the interpreter it took 2.6 µs with 8 contacts, 1.2 so)."""
    for c in range(geom1.shape[0]):
        if (geom1[c] == floor and non_foot[geom2[c]]) or (geom2[c] == floor and non_foot[geom1[c]]):
            return True
    return False

