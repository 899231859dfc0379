"""Loading meshes: formats, units, cleaning, and clear errors."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from softgrasp.surface import MeshError, load_mesh
from softgrasp.units import unit_scale


@pytest.fixture
def box_mm():
    return trimesh.creation.box([10.0, 20.0, 30.0])


@pytest.mark.parametrize("suffix", [".obj", ".stl", ".ply", ".off", ".glb"])
def test_formats_round_trip_in_metres(tmp_path, box_mm, suffix):
    path = tmp_path / f"box{suffix}"
    box_mm.export(path)
    loaded = load_mesh(path, units="mm")
    assert loaded.units == "mm"
    assert len(loaded.mesh.faces) == 12
    assert np.allclose(np.ptp(loaded.mesh.vertices, axis=0), [0.01, 0.02, 0.03])
    assert loaded.mesh.is_watertight


def test_units_convert_once():
    mesh = trimesh.creation.icosphere(2)
    in_mm = load_mesh(trimesh.Trimesh(mesh.vertices * 1000, mesh.faces), units="mm")
    in_cm = load_mesh(trimesh.Trimesh(mesh.vertices * 100, mesh.faces), units="cm")
    in_m = load_mesh(mesh, units="m")
    assert np.allclose(in_mm.mesh.vertices, in_m.mesh.vertices)
    assert np.allclose(in_cm.mesh.vertices, in_m.mesh.vertices)
    assert unit_scale("mm") == 1e-3
    with pytest.raises(ValueError, match="units: unknown value 'inch'"):
        load_mesh(mesh, units="inch")


def test_seams_merged_and_bad_faces_dropped_and_counted(box_mm):
    # Split every face's vertices apart (as texture seams do), then add a duplicate face,
    # a face with a repeated vertex and a zero-area face.
    tri = box_mm.vertices[box_mm.faces].reshape(-1, 3)
    faces = np.arange(len(tri)).reshape(-1, 3)
    extra_v = np.array([[0, 0, 0], [1, 0, 0], [2, 0, 0]], dtype=float) + 100
    vertices = np.vstack([tri, extra_v])
    n = len(tri)
    faces = np.vstack([faces, faces[:1], [[0, 0, 1]], [[n, n + 1, n + 2]]])
    loaded = load_mesh(trimesh.Trimesh(vertices, faces, process=False), units="mm")
    assert loaded.merged_vertices == len(tri) - 8
    assert loaded.dropped_duplicate == 1
    assert loaded.dropped_degenerate == 2
    assert len(loaded.mesh.faces) == 12 and len(loaded.mesh.vertices) == 8
    assert loaded.mesh.is_watertight
    summary = loaded.summary()
    assert summary["dropped_degenerate_faces"] == 2 and summary["units"] == "mm"


def test_builtin_names_load_in_their_own_units():
    loaded = load_mesh("duck")
    assert loaded.units == "mm" and loaded.source == "duck"
    assert 0.05 < np.ptp(loaded.mesh.vertices, axis=0).max() < 0.15  # metres


def test_missing_file(tmp_path):
    with pytest.raises(MeshError, match="no such file"):
        load_mesh(tmp_path / "nothing.stl")


def test_not_a_mesh(tmp_path):
    path = tmp_path / "notes.obj"
    path.write_text("this is not a mesh\n")
    with pytest.raises(MeshError, match=str(path)):
        load_mesh(path)


def test_unsupported_suffix(tmp_path):
    path = tmp_path / "part.step"
    path.write_text("ISO-10303-21;")
    with pytest.raises(MeshError, match="unsupported file type '.step'"):
        load_mesh(path)


def test_point_cloud_ply_has_no_faces(tmp_path):
    path = tmp_path / "cloud.ply"
    trimesh.PointCloud(np.random.default_rng(0).normal(size=(50, 3))).export(path)
    with pytest.raises(MeshError, match="no triangle faces"):
        load_mesh(path)


def test_non_finite_coordinates_are_named(box_mm):
    v = box_mm.vertices.copy()
    v[3] = [np.nan, 0, 0]
    with pytest.raises(MeshError, match="non-finite coordinates.*vertex 3"):
        load_mesh(trimesh.Trimesh(v, box_mm.faces, process=False))


def test_empty_mesh():
    with pytest.raises(MeshError, match="no vertices"):
        load_mesh(trimesh.Trimesh())
    with pytest.raises(MeshError, match="index out of range|out of range"):
        load_mesh(trimesh.Trimesh(np.zeros((3, 3)), np.array([[0, 1, 5]]), process=False))
