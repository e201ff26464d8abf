"""Meshes MuJoCo can read: URDF meshes in other formats converted once and cached.

MuJoCo reads STL, OBJ and MSH meshes only; example-robot-data's iCub and Romeo ship COLLADA
(``.dae``). :func:`readable_mesh` converts such a file with trimesh (COLLADA through pycollada:
the scene's node transforms applied, every geometry merged into one triangle mesh), then applies
what trimesh leaves out: the file's ``<unit meter>`` scale and its ``<up_axis>`` (a ``Y_UP`` file
is turned Z-up, as URDF viewers do; iCub's meshes are Y-up), and writes a binary STL into a cache folder outside the repository, ``$WBOSC_CACHE`` or
``$XDG_CACHE_HOME/wbosc`` (default ``~/.cache/wbosc``), named after the source path, size and
modification time, so a changed source is converted again and an unchanged one never is.
"""  # noqa: E501 (docstring: rewrapping would change its text)

from __future__ import annotations

import hashlib
import os
from pathlib import Path
from typing import cast

import numpy as np

from wbosc.controller.description_yaml import RobotDescriptionError

#: Mesh formats MuJoCo compiles directly.
MUJOCO_MESH_SUFFIXES = (".stl", ".obj", ".msh")
#: COLLADA ``<up_axis>`` -> the rotation that makes it Z-up.
_TO_Z_UP = {
    "Z_UP": np.eye(3),
    "Y_UP": np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]]),  # +90 deg about x
    "X_UP": np.array([[0.0, 0.0, -1.0], [0.0, 1.0, 0.0], [1.0, 0.0, 0.0]]),  # -90 deg about y
}


def cache_dir() -> Path:
    """Where converted meshes are kept."""
    configured = os.environ.get("WBOSC_CACHE")
    if configured:
        return Path(configured)
    return Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "wbosc"


def readable_mesh(path: Path) -> Path:
    """``path`` itself when MuJoCo reads its format, else its cached STL conversion."""
    if path.suffix.lower() in MUJOCO_MESH_SUFFIXES:
        return path
    stat = path.stat()
    key = hashlib.sha1(f"{path.resolve()}:{stat.st_size}:{stat.st_mtime_ns}".encode()).hexdigest()[:16]
    target = cache_dir() / "meshes" / f"{path.stem}-{key}.stl"
    if target.is_file():
        return target
    import trimesh  # noqa: PLC0415 (only robots with such meshes need it)

    try:
        mesh = cast("trimesh.Trimesh", trimesh.load(str(path), force="mesh"))  # force="mesh": one Trimesh
        if path.suffix.lower() == ".dae":
            mesh.apply_transform(_collada_frame(path))
    except Exception as exc:  # a broken or unsupported file: name it
        raise RobotDescriptionError(f"{path}: cannot convert this mesh for MuJoCo ({type(exc).__name__}: {exc}); "
                                    "COLLADA needs the pycollada package") from exc
    if len(mesh.faces) == 0:
        raise RobotDescriptionError(f"{path}: the mesh has no triangles")
    target.parent.mkdir(parents=True, exist_ok=True)
    partial = target.with_suffix(f".{os.getpid()}.tmp")
    mesh.export(str(partial), file_type="stl")
    os.replace(partial, target)  # atomic: concurrent runs never read half a file
    return target


def _collada_frame(path: Path) -> np.ndarray:
    """4x4 transform from a COLLADA file's units and up axis to metres, Z up."""
    import collada  # noqa: PLC0415 (pycollada: what trimesh reads COLLADA with)

    asset = collada.Collada(str(path), ignore=[collada.common.DaeError]).assetInfo
    transform = np.eye(4)
    transform[:3, :3] = float(asset.unitmeter or 1.0) * _TO_Z_UP.get(str(asset.upaxis), np.eye(3))
    return transform
