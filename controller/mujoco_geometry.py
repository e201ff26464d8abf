"""Visual geometry of a compiled MuJoCo model: one merged triangle mesh per body.

What a viewer draws (the plant's :meth:`~wbosc.controller.mujoco_plant.MujocoPlant.visual_meshes`):
the robot's visual meshes (URDF ``<visual>``: contype = conaffinity = 0) and the scene objects'
shapes; collision-only geoms (the sole spheres, collision meshes) and the floor plane are not.
Each body's geoms are expressed in the body frame and merged, so a viewer adds every body once
and then streams only body poses.

The G1 visual meshes have about 290k triangles; :func:`cluster_vertices` (vertex clustering on a
``cell`` metre grid) brings them down to a size a software-rendered browser draws smoothly.
``cell = 0`` keeps full detail. The clustered meshes are kept on disk
(:mod:`~wbosc.controller.cluster_cache`): 0.4 s of clustering once, not at every start.
"""

from __future__ import annotations

import mujoco
import numpy as np
import trimesh

from wbosc.controller.cluster_cache import clustered
from wbosc.controller.plant import BodyMesh


def cluster_vertices(vertices: np.ndarray, faces: np.ndarray, cell: float) -> tuple[np.ndarray, np.ndarray]:
    """Simplify a mesh by merging the vertices in each ``cell``-sized voxel (winding kept)."""
    if cell <= 0 or len(faces) == 0:
        return vertices, faces
    keys = np.floor(vertices / cell).astype(np.int64)
    _, inverse = np.unique(keys, axis=0, return_inverse=True)
    inverse = inverse.reshape(-1)
    count = int(inverse.max()) + 1
    merged = np.zeros((count, 3))
    np.add.at(merged, inverse, vertices)
    merged /= np.bincount(inverse, minlength=count)[:, None]
    mapped = inverse[faces]
    keep = (mapped[:, 0] != mapped[:, 1]) & (mapped[:, 1] != mapped[:, 2]) & (mapped[:, 0] != mapped[:, 2])
    mapped = mapped[keep]
    _, unique_rows = np.unique(np.sort(mapped, axis=1), axis=0, return_index=True)
    return merged, mapped[np.sort(unique_rows)]


def _primitive(model: mujoco.MjModel, geom: int) -> trimesh.Trimesh | None:
    kind, size = model.geom_type[geom], model.geom_size[geom]
    if kind == mujoco.mjtGeom.mjGEOM_SPHERE:
        return trimesh.creation.icosphere(subdivisions=2, radius=float(size[0]))
    if kind == mujoco.mjtGeom.mjGEOM_BOX:
        return trimesh.creation.box(extents=2.0 * size)
    if kind == mujoco.mjtGeom.mjGEOM_CYLINDER:
        return trimesh.creation.cylinder(radius=float(size[0]), height=2.0 * float(size[1]), sections=24)
    if kind == mujoco.mjtGeom.mjGEOM_CAPSULE:
        return trimesh.creation.capsule(height=2.0 * float(size[1]), radius=float(size[0]))
    return None


def _geom_mesh(model: mujoco.MjModel, geom: int) -> tuple[np.ndarray, np.ndarray] | None:
    """Vertices (geom frame) and faces of a mesh or primitive geom."""
    if model.geom_type[geom] == mujoco.mjtGeom.mjGEOM_MESH:
        mesh = model.geom_dataid[geom]
        start, count = model.mesh_vertadr[mesh], model.mesh_vertnum[mesh]
        face_start, face_count = model.mesh_faceadr[mesh], model.mesh_facenum[mesh]
        return (model.mesh_vert[start:start + count].astype(float),
                model.mesh_face[face_start:face_start + face_count].astype(np.int64))
    shape = _primitive(model, geom)
    if shape is None:
        return None
    return np.asarray(shape.vertices, dtype=float), np.asarray(shape.faces, dtype=np.int64)


def _drawn(model: mujoco.MjModel, geom: int, robot_root: int) -> bool:
    """Robot: visual geoms only. Scene: every geom except planes."""
    if model.geom_type[geom] == mujoco.mjtGeom.mjGEOM_PLANE:
        return False
    if int(model.body_rootid[model.geom_bodyid[geom]]) == robot_root:
        return model.geom_contype[geom] == 0 and model.geom_conaffinity[geom] == 0
    return True


#: Geom types ``_geom_mesh`` draws (as ints: numpy's integers do not compare equal to the enum in ``in``).
_SHAPES = frozenset(int(kind) for kind in (mujoco.mjtGeom.mjGEOM_MESH, mujoco.mjtGeom.mjGEOM_SPHERE,
                                           mujoco.mjtGeom.mjGEOM_BOX, mujoco.mjtGeom.mjGEOM_CYLINDER,
                                           mujoco.mjtGeom.mjGEOM_CAPSULE))


def _has_shape(model: mujoco.MjModel, geom: int) -> bool:
    """Whether ``_geom_mesh`` gives the geom a mesh (meshes and the primitives it draws)."""
    return int(model.geom_type[geom]) in _SHAPES


def drawn_bodies(model: mujoco.MjModel, robot_root: int) -> np.ndarray:
    """Ids of the bodies :func:`scene_geometry` gives a mesh, in its order, without building any
    (a recorder stores their poses from the first tick on)."""
    return np.array(sorted({int(model.geom_bodyid[g]) for g in range(model.ngeom)
                            if _drawn(model, g, robot_root) and _has_shape(model, g)}), dtype=int)


def scene_geometry(model: mujoco.MjModel, robot_root: int, cell: float) -> list[BodyMesh]:
    """One :class:`BodyMesh` per body that has drawn geoms, in body id order.

    ``robot_root``: body id of the robot's root (its subtree is drawn from visual geoms)."""
    per_body: dict[int, list[tuple[np.ndarray, np.ndarray, np.ndarray]]] = {}
    for geom in range(model.ngeom):
        if not _drawn(model, geom, robot_root):
            continue
        mesh = _geom_mesh(model, geom)
        if mesh is None:
            continue
        rotation = np.empty(9)
        mujoco.mju_quat2Mat(rotation, model.geom_quat[geom])
        vertices = mesh[0] @ rotation.reshape(3, 3).T + model.geom_pos[geom]
        per_body.setdefault(int(model.geom_bodyid[geom]), []).append((vertices, mesh[1], model.geom_rgba[geom]))
    bodies = []
    for body_id, parts in sorted(per_body.items()):
        vertices, faces, offset = [], [], 0
        for part_vertices, part_faces, _ in parts:
            vertices.append(part_vertices)
            faces.append(part_faces + offset)
            offset += len(part_vertices)
        merged_vertices, merged_faces = np.vstack(vertices), np.vstack(faces)
        if cell > 0 and int(model.body_rootid[body_id]) == robot_root:  # scene primitives are already small
            merged_vertices, merged_faces = clustered(cluster_vertices, merged_vertices, merged_faces, cell)
        rgba = tuple(float(c) for c in parts[0][2])
        name = model.body(body_id).name or "world"
        bodies.append(BodyMesh(name, body_id, merged_vertices.astype(np.float32),
                               merged_faces.astype(np.uint32), rgba))  # type: ignore[arg-type]  # rgba: four components
    return bodies
