"""Hierarchical quadric decomposition: recovery, invariance, the merge tree, awkward meshes."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from softgrasp.segmentation import DecompositionSettings, decompose
from softgrasp.surface import load_mesh
from tests.conftest import angle_deg, cylinder_mesh, ellipsoid_mesh, moved, rigid_motion

MM2 = 1e-6  # thresholds are SI: one square millimetre in m²


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_rotated_ellipsoid_far_from_origin(seed):
    semi = np.array([12.0, 25.0, 40.0])  # mm, sorted as the output sorts them
    rot, offset = rigid_motion(seed)
    result = decompose(moved(ellipsoid_mesh(semi), rot, offset), units="mm")
    assert len(result.segments) == 1
    seg = result.segments[0]
    assert seg.type == "ellipsoid"
    assert np.allclose(seg.semi_axes * 1e3, semi, rtol=0.01)
    assert np.allclose(seg.center * 1e3, offset, atol=0.05)
    for axis, true_axis in zip(seg.axes, rot.T, strict=True):
        assert angle_deg(axis, true_axis) < 1.0
    assert np.linalg.det(seg.axes) == pytest.approx(1.0)


@pytest.mark.parametrize("seed", [3, 4])
def test_rotated_elliptic_cylinder_far_from_origin(seed):
    rot, offset = rigid_motion(seed)
    mesh = moved(cylinder_mesh((30.0, 18.0), 90.0), rot, offset)
    result = decompose(mesh, units="mm")
    cylinders = result.by_type("elliptic_cylinder")
    planes = result.by_type("plane")
    assert len(cylinders) == 1 and len(planes) == 2
    seg = cylinders[0]
    assert np.allclose(seg.semi_axes[:2] * 1e3, [18.0, 30.0], rtol=0.01)
    assert np.isnan(seg.semi_axes[2])
    assert angle_deg(seg.axes[2], rot[:, 2]) < 1.0  # generatrix last
    assert angle_deg(seg.axes[0], rot[:, 1]) < 1.0  # shortest semi-axis first
    assert seg.extent[2] * 1e3 == pytest.approx(90.0, rel=0.01)  # length between end faces
    assert np.allclose(seg.center * 1e3, offset, atol=0.1)
    for p in planes:
        assert angle_deg(p.axes[0], rot[:, 2]) < 1.0  # a plane's normal first


def test_capsule_splits_into_two_caps_and_a_cylinder():
    capsule = trimesh.creation.capsule(height=60.0, radius=15.0, count=[48, 48])
    result = decompose(capsule, units="mm")
    types = sorted(s.type for s in result.segments)
    assert types == ["ellipsoid", "ellipsoid", "elliptic_cylinder"]
    for seg in result.by_type("ellipsoid"):
        assert np.allclose(seg.semi_axes * 1e3, 15.0, rtol=0.01)
    (cyl,) = result.by_type("elliptic_cylinder")
    assert np.allclose(cyl.semi_axes[:2] * 1e3, 15.0, rtol=0.01)


def test_box_gives_six_planes():
    box = trimesh.creation.box([10.0, 20.0, 30.0]).subdivide().subdivide()
    result = decompose(box, units="mm")
    assert [s.type for s in result.segments] == ["plane"] * 6
    normals = np.abs(np.array([s.axes[0] for s in result.segments]))
    assert np.allclose(np.sort(normals.argmax(axis=1)), [0, 0, 1, 1, 2, 2])
    areas = sorted(round(s.area * 1e6) for s in result.segments)
    assert areas == [200, 200, 300, 300, 600, 600]


def test_builtin_duck_gives_body_and_head(builtin_duck_segmentation):
    result = builtin_duck_segmentation
    prims = {p["name"]: p for p in result.surface.mesh.metadata.get("primitives", [])}
    if not prims:  # metadata is dropped by load_mesh copies; read the generator's own
        from softgrasp.objects import duck

        prims = {p["name"]: p for p in duck().metadata["primitives"]}
    ellipsoids = result.by_type("ellipsoid")
    assert len(ellipsoids) >= 2
    body, head = ellipsoids[0], ellipsoids[1]
    for seg, name in ((body, "body"), (head, "head")):
        truth = prims[name]
        assert np.allclose(seg.semi_axes * 1e3, np.sort(truth["semi_axes"]), rtol=0.01)
        assert np.allclose(seg.center * 1e3, truth["center"], atol=0.5)
    assert body.area > 3 * head.area


def _major(result, fraction=0.05):
    total = sum(s.area for s in result.segments)
    return [s for s in result.segments if s.area > fraction * total]


@settings(max_examples=4, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 10_000), scale=st.sampled_from([0.1, 1.0, 7.0]))
def test_invariant_under_rigid_motion_and_covariant_under_scaling(seed, scale):
    # Regions are compared by their geometry, not by face labels: a face on a seam that
    # fits both neighbours equally may go either way once rounding differs.
    from softgrasp.objects import builtin_object

    base = builtin_object("duck", faces=2000)
    rng = np.random.default_rng(seed)
    rot, offset = rigid_motion(seed, offset=rng.uniform(-500, 500, 3))
    reference = _major(decompose(base, units="mm", threshold=0.05 * MM2))
    mesh = moved(trimesh.Trimesh(base.vertices * scale, base.faces), rot, offset)
    result = _major(decompose(mesh, units="mm", threshold=0.05 * MM2 * scale**2))
    assert [s.type for s in result] == [s.type for s in reference]
    for s, r in zip(result, reference, strict=True):
        assert s.area == pytest.approx(r.area * scale**2, rel=0.02)
        assert np.allclose(s.semi_axes, r.semi_axes * scale, rtol=5e-3, equal_nan=True)
        expected_center = rot @ (r.center * scale) + offset * 1e-3
        assert np.allclose(s.center, expected_center, atol=1e-4 * scale)
        assert s.fit_error == pytest.approx(r.fit_error * scale**2, rel=0.1, abs=1e-16 * scale**2)


def test_noisy_ellipsoid_keeps_its_semi_axes():
    semi = np.array([15.0, 22.0, 35.0])
    mesh = ellipsoid_mesh(semi)
    rng = np.random.default_rng(7)
    noisy = mesh.vertices + rng.normal(scale=0.1, size=mesh.vertices.shape)  # 0.1 mm
    result = decompose(trimesh.Trimesh(noisy, mesh.faces), units="mm", threshold=0.1 * MM2)
    seg = result.segments[0]
    assert seg.type == "ellipsoid"
    assert seg.element_count > 0.95 * len(mesh.faces)
    assert np.allclose(seg.semi_axes * 1e3, semi, rtol=0.02)
    assert np.sqrt(seg.fit_error) * 1e3 == pytest.approx(0.1, rel=0.5)


def test_merge_tree_reads_any_threshold_exactly():
    from softgrasp.objects import builtin_object

    mesh = builtin_object("pet_bottle", faces=3000)
    coarse = decompose(mesh, threshold=1.0 * MM2)
    for t in (0.3 * MM2, 0.05 * MM2, 0.01 * MM2):
        direct = decompose(mesh, threshold=t)
        read = coarse.at(t)
        assert np.array_equal(read.labels, direct.labels)
        assert [s.type for s in read.segments] == [s.type for s in direct.segments]
    fine = decompose(mesh, threshold=0.01 * MM2)
    for t in (0.3 * MM2, 1.0 * MM2, 5.0 * MM2):  # coarser: read from the finer decomposition
        assert np.array_equal(fine.at(t).labels, decompose(mesh, threshold=t).labels)
    with pytest.raises(ValueError, match="threshold"):
        coarse.at(-2.0)


def test_flat_grid_is_one_compact_plane():
    # A finely triangulated square: every merge fits exactly, so only the tie-break decides.
    grid = trimesh.creation.box([50.0, 50.0, 1e-9]).subdivide_to_size(2.0)
    top = grid.face_normals[:, 2] > 0.5
    grid.update_faces(top)
    grid.remove_unreferenced_vertices()
    result = decompose(grid, units="mm")
    assert len(result.segments) == 1 and result.segments[0].type == "plane"
    # A smaller threshold read from the tree still gives one region: ties never split it.
    assert len(result.at(result.threshold / 1000).segments) == 1


def test_several_shells_and_non_manifold_edges():
    a = ellipsoid_mesh([10.0, 12.0, 14.0], subdivisions=3)
    b = moved(ellipsoid_mesh([5.0, 6.0, 7.0], subdivisions=3), np.eye(3), [60.0, 0, 0])
    both = trimesh.util.concatenate([a, b])
    # A fin: a triangle hung on an existing edge of the first shell makes it non-manifold.
    e = a.edges_unique[0]
    fin_vertex = len(both.vertices)
    vertices = np.vstack([both.vertices, both.vertices[e].mean(0) + [0, 0, 30.0]])
    faces = np.vstack([both.faces, [e[0], e[1], fin_vertex]])
    result = decompose(trimesh.Trimesh(vertices, faces, process=False), units="mm")
    ellipsoids = result.by_type("ellipsoid")
    assert len(ellipsoids) == 2
    assert np.allclose(ellipsoids[0].semi_axes * 1e3, [10, 12, 14], rtol=0.02)
    assert np.allclose(ellipsoids[1].semi_axes * 1e3, [5, 6, 7], rtol=0.02)
    assert sum(s.element_count for s in result.segments) == len(faces)


def test_loaded_mesh_and_params_are_validated():
    with pytest.raises(ValueError, match="threshold"):
        decompose("duck", threshold=-1.0)
    with pytest.raises(ValueError, match="shape_weight"):
        DecompositionSettings(shape_weight=float("nan"))
    loaded = load_mesh("duck")
    assert decompose(loaded, threshold=0.5 * MM2).surface is loaded
