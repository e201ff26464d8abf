"""Simplified meshes kept on disk: vertex clustering done once per mesh, grid and algorithm.

:func:`~wbosc.controller.mujoco_geometry.cluster_vertices` takes about 0.4 s for the G1's visual
meshes, on every recording's and GUI's start (the scene the recording stores, the meshes the
browser draws). Its result depends only on its inputs and its code, so :func:`clustered` keeps it
in ``<cache>/meshes/clustered-<digest>.npz`` (``mesh_cache.cache_dir``), the digest taken over
the vertices, faces, grid cell and the clustering function's source: a changed mesh or algorithm
is a new file, never a stale one. A cache that cannot be read or written is skipped (the mesh is
clustered as if there were none).
"""

from __future__ import annotations

import contextlib
import hashlib
import inspect
import os
import tempfile
import zipfile
from collections.abc import Callable
from functools import cache
from pathlib import Path

import numpy as np

from wbosc.controller.mesh_cache import cache_dir

Cluster = Callable[[np.ndarray, np.ndarray, float], tuple[np.ndarray, np.ndarray]]


@cache
def _source_digest(function: Cluster) -> bytes:
    return hashlib.blake2b(inspect.getsource(function).encode(), digest_size=16).digest()


def cache_path(function: Cluster, vertices: np.ndarray, faces: np.ndarray, cell: float) -> Path:
    """Where ``function(vertices, faces, cell)``'s result is kept."""
    digest = hashlib.blake2b(_source_digest(function), digest_size=16)
    for array in (np.ascontiguousarray(vertices, dtype=np.float64), np.ascontiguousarray(faces, dtype=np.int64)):
        digest.update(repr(array.shape).encode())
        digest.update(array.data)
    digest.update(repr(float(cell)).encode())
    return cache_dir() / "meshes" / f"clustered-{digest.hexdigest()}.npz"


def clustered(function: Cluster, vertices: np.ndarray, faces: np.ndarray,
              cell: float) -> tuple[np.ndarray, np.ndarray]:
    """``function(vertices, faces, cell)``, from the cache when it holds it (stored there after)."""
    path = cache_path(function, vertices, faces, cell)
    try:
        with np.load(path) as stored:
            return stored["vertices"], stored["faces"]
    except (OSError, KeyError, ValueError, zipfile.BadZipFile):  # absent, unreadable or cut short: cluster again
        pass
    merged, kept = function(vertices, faces, cell)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        handle = tempfile.NamedTemporaryFile(dir=path.parent, suffix=".npz", delete=False)
        try:
            with handle:
                np.savez(handle, vertices=merged, faces=kept)
            os.replace(handle.name, path)  # whole or absent, whatever else reads the folder
        except OSError:
            with contextlib.suppress(OSError):
                os.unlink(handle.name)
            raise
    except OSError:
        pass  # a read-only or full cache: the next start clusters again
    return merged, kept
