"""Clustered meshes kept on disk: the same meshes as clustering, whatever the cache holds."""

from __future__ import annotations

import numpy as np
import pytest

from wbosc.controller import cluster_cache
from wbosc.controller.mujoco_geometry import cluster_vertices
from wbosc.controller.plant import simulated_plant
from wbosc.controller.robot_description import load_robot


@pytest.fixture
def cache(tmp_path, monkeypatch):
    """The cache folder, in this test's own directory."""
    monkeypatch.setattr(cluster_cache, "cache_dir", lambda: tmp_path)
    return tmp_path / "meshes"


def _mesh(seed: int) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    vertices = rng.random((600, 3)) * 0.2
    return vertices, rng.integers(0, 600, size=(900, 3))


def test_the_g1_meshes_from_the_cache_equal_the_clustered_ones(cache):
    plant = simulated_plant(load_robot("g1"))
    first = plant.visual_meshes(0.01)  # clusters and stores
    stored = sorted(cache.glob("clustered-*.npz"))
    assert len(stored) >= 20  # one per robot body with visual meshes
    again = plant.visual_meshes(0.01)  # reads them back
    assert [mesh.name for mesh in again] == [mesh.name for mesh in first]
    for kept, fresh in zip(again, first):
        assert np.array_equal(kept.vertices, fresh.vertices) and np.array_equal(kept.faces, fresh.faces)
    assert len(plant.visual_meshes(0.02)[1].faces) < len(first[1].faces)  # another cell: clustered again
    assert len(sorted(cache.glob("clustered-*.npz"))) == 2 * len(stored)
    full = plant.visual_meshes(0.0)  # full detail is never stored
    assert len(sorted(cache.glob("clustered-*.npz"))) == 2 * len(stored) and len(full) == len(first)


def test_a_changed_mesh_is_another_entry_and_a_damaged_one_is_clustered_again(cache):
    vertices, faces = _mesh(1)
    expected = cluster_vertices(vertices, faces, 0.05)
    got = cluster_cache.clustered(cluster_vertices, vertices, faces, 0.05)
    assert all(np.array_equal(a, b) for a, b in zip(got, expected))
    moved = vertices.copy()
    moved[0, 0] += 1e-12
    assert cluster_cache.cache_path(cluster_vertices, moved, faces, 0.05) != \
        cluster_cache.cache_path(cluster_vertices, vertices, faces, 0.05)
    path = cluster_cache.cache_path(cluster_vertices, vertices, faces, 0.05)
    path.write_bytes(path.read_bytes()[:100])  # cut short, as by a full disk
    got = cluster_cache.clustered(cluster_vertices, vertices, faces, 0.05)
    assert all(np.array_equal(a, b) for a, b in zip(got, expected))
    assert np.array_equal(np.load(path)["faces"], expected[1])  # stored whole again


def test_a_cache_that_cannot_be_written_still_gives_the_meshes(tmp_path, monkeypatch):
    blocker = tmp_path / "not-a-folder"
    blocker.write_text("a file where the cache folder would be")
    monkeypatch.setattr(cluster_cache, "cache_dir", lambda: blocker)
    vertices, faces = _mesh(2)
    got = cluster_cache.clustered(cluster_vertices, vertices, faces, 0.05)
    assert all(np.array_equal(a, b) for a, b in zip(got, cluster_vertices(vertices, faces, 0.05)))
    assert sorted(path.name for path in tmp_path.iterdir()) == ["not-a-folder"]
