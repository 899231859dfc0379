"""Point-cloud input: recovery from noisy clouds without normals, cleaning, bad input."""

from __future__ import annotations

import json

import numpy as np
import pytest
import trimesh

from softgrasp.report import segmentation_to_dict
from softgrasp.segmentation import decompose
from softgrasp.surface import (
    CloudError,
    CloudSettings,
    CloudSurface,
    MeshError,
    MeshSurface,
    load_cloud,
    load_surface,
    write_cloud,
)
from softgrasp.surface.cloud_elements import point_moments, tangent_voronoi_cells
from tests.conftest import angle_deg, cylinder_mesh, ellipsoid_mesh, moved, rigid_motion

NOISE_MM = 0.1


def noisy_samples(mesh, n, seed, noise=NOISE_MM):
    points, _ = trimesh.sample.sample_surface(mesh, n, seed=seed)
    return points + np.random.default_rng(seed).normal(scale=noise, size=points.shape)


@pytest.mark.parametrize("seed", [0, 1])
def test_noisy_rotated_ellipsoid_without_normals(seed):
    semi = np.array([12.0, 25.0, 40.0])  # mm, shortest first as the output sorts them
    rot, offset = rigid_motion(seed)
    points = noisy_samples(moved(ellipsoid_mesh(semi, 5), rot, offset), 4000, seed)
    cloud = load_cloud(points, units="mm")
    assert cloud.normals_source == "estimated"
    assert cloud.noise * 1e3 == pytest.approx(NOISE_MM, rel=0.15)
    result = decompose(cloud)
    seg = result.segments[0]
    assert seg.type == "ellipsoid" and result.surface.element_name == "points"
    assert seg.element_count > 0.98 * len(cloud)
    assert np.allclose(seg.semi_axes * 1e3, semi, rtol=0.03)
    assert np.allclose(seg.center * 1e3, offset, atol=0.3)
    for axis, true_axis in zip(seg.axes, rot.T, strict=True):
        assert angle_deg(axis, true_axis) < 2.0
    # The cells' areas add up to the surface's (density-robust integrals).
    assert seg.area * 1e6 == pytest.approx(ellipsoid_mesh(semi, 5).area, rel=0.03)


@pytest.mark.parametrize("seed", [3, 4])
def test_noisy_rotated_elliptic_cylinder_without_normals(seed):
    rot, offset = rigid_motion(seed)
    points = noisy_samples(moved(cylinder_mesh((30.0, 18.0), 90.0), rot, offset), 8000, seed)
    result = decompose(load_cloud(points, units="mm"))
    cylinders = result.by_type("elliptic_cylinder")
    seg = max(cylinders, key=lambda s: s.area)
    assert np.allclose(seg.semi_axes[:2] * 1e3, [18.0, 30.0], rtol=0.03)
    assert np.isnan(seg.semi_axes[2])
    assert angle_deg(seg.axes[2], rot[:, 2]) < 2.0  # generatrix last
    assert angle_deg(seg.axes[0], rot[:, 1]) < 2.0  # shortest semi-axis first
    assert np.allclose(seg.center * 1e3, offset, atol=1.5)
    # Shorter than 90 mm by the bands along the two rims that go to small crease regions
    # (a crease-straddling cluster fits a cone to within the noise); see the report.
    assert seg.extent[2] * 1e3 == pytest.approx(90.0, rel=0.05)
    side_area = np.pi * (3 * (30 + 18) - np.sqrt((3 * 30 + 18) * (30 + 3 * 18))) * 90.0
    # Known limitation: along the sharp rims, 10-15 % of the side goes to small regions.
    assert 0.8 * side_area < seg.area * 1e6 < 1.02 * side_area
    planes = result.by_type("plane")
    for p in planes[:2]:  # the two largest planes are the end caps
        assert angle_deg(p.axes[0], rot[:, 2]) < 2.0


def test_units_convert_once_and_density_does_not_bias_the_areas():
    mesh = ellipsoid_mesh([20.0, 20.0, 30.0], 5)
    points, _ = trimesh.sample.sample_surface(mesh, 4000, seed=5)
    in_mm = load_cloud(points, units="mm")
    in_m = load_cloud(points * 1e-3, units="m")
    assert np.allclose(in_mm.points, in_m.points)
    assert in_mm.summary()["units"] == "mm"
    dense = load_cloud(trimesh.sample.sample_surface(mesh, 12000, seed=6)[0], units="mm")
    for cloud in (in_mm, dense):
        assert cloud.area.sum() * 1e6 == pytest.approx(mesh.area, rel=0.01)


def test_tangent_voronoi_cells_of_a_regular_grid_are_its_squares():
    h = 0.5
    xs = np.arange(40) * h
    points = np.c_[np.meshgrid(xs, xs)[0].ravel(), np.meshgrid(xs, xs)[1].ravel(),
                   np.zeros(1600)]
    normals = np.tile([0.0, 0.0, 1.0], (1600, 1))
    area, perimeter, ea, eb, length = tangent_voronoi_cells(points, normals)
    interior = (np.abs(points[:, :2] - xs.mean()).max(axis=1) < 8)
    assert np.allclose(area[interior], h * h, rtol=1e-9)
    assert np.allclose(perimeter[interior], 4 * h, rtol=1e-9)
    # Four natural neighbours at distance h share a side h; diagonal ones share nothing.
    d = np.linalg.norm(points[ea] - points[eb], axis=1)
    inner = interior[ea] & interior[eb]
    assert np.allclose(d[inner], h) and np.allclose(length[inner], h)
    assert np.all(ea < eb) and len(np.unique(ea * 1600 + eb)) == len(ea)


def test_disc_moments_integrate_a_flat_disc_exactly():
    rng = np.random.default_rng(0)
    normal = rng.normal(size=3)
    normal /= np.linalg.norm(normal)
    centroid, M, V = point_moments(np.zeros((1, 3)), normal[None], np.array([2.0]), "disc")
    # Dense polar quadrature of the same disc (radius sqrt(2/pi)).
    from softgrasp.moments import monomial_gradients, monomials

    t1 = np.cross(normal, [1.0, 0.0, 0.0])
    t1 /= np.linalg.norm(t1)
    t2 = np.cross(normal, t1)
    r = np.sqrt(2.0 / np.pi)
    rr, tt = np.meshgrid((np.arange(400) + 0.5) / 400 * r, np.arange(400) / 400 * 2 * np.pi)
    q = (rr * np.cos(tt))[..., None] * t1 + (rr * np.sin(tt))[..., None] * t2
    w = (rr * (r / 400) * (2 * np.pi / 400)).ravel()
    p = monomials(q.reshape(-1, 3))
    g = monomial_gradients(q.reshape(-1, 3))
    assert np.allclose(M[0], np.einsum("n,ni,nj->ij", w, p, p), atol=1e-6)
    assert np.allclose(V[0], np.einsum("n,nki,nkj->ij", w, g, g), atol=1e-6)


def test_cleaning_steps_are_reported():
    mesh = ellipsoid_mesh([20.0, 20.0, 30.0], 4)
    points = noisy_samples(mesh, 5000, 7)
    far = np.array([[200.0, 0.0, 0.0], [0.0, -300.0, 10.0], [150.0, 150.0, 150.0]])
    settings = CloudSettings(voxel_size=1.5e-3, outlier_neighbors=20, outlier_std=3.0)
    cloud = load_cloud(np.vstack([points, far]), units="mm", settings=settings)
    steps = {s["step"]: s for s in cloud.steps}
    assert steps["statistical_outlier_removal"]["removed"] >= 3
    assert np.abs(cloud.points * 1e3).max() < 35  # the three far points are gone
    voxel = steps["voxel_down_sample"]
    assert voxel["voxel_size"] == 1.5 and voxel["removed"] > 0
    assert voxel["remaining"] == len(cloud)
    assert "estimate_normals" in steps
    summary = cloud.summary()
    assert summary["kind"] == "point_cloud" and summary["points_read"] == 5003
    # Outward normals on a closed surface.
    assert np.all(np.einsum("ij,ij->i", cloud.normals, cloud.points) > 0)


def test_file_formats_normals_from_the_file_and_a_ply_with_faces_is_a_mesh(tmp_path):
    mesh = ellipsoid_mesh([20.0, 20.0, 30.0], 4)
    points, faces = trimesh.sample.sample_surface(mesh, 3000, seed=8)
    normals = mesh.face_normals[faces]
    for suffix in (".ply", ".pcd", ".xyz", ".pts"):
        path = tmp_path / f"cloud{suffix}"
        write_cloud(path, points, normals if suffix in (".ply", ".pcd") else None)
        loaded = load_surface(str(path), units="mm")
        assert isinstance(loaded, CloudSurface), suffix
        assert loaded.source == str(path)
        assert np.allclose(np.ptp(loaded.points, axis=0), np.ptp(points, axis=0) * 1e-3,
                           rtol=1e-3)
        expected = "file" if suffix in (".ply", ".pcd") else "estimated"
        assert loaded.normals_source == expected, suffix
    plain = tmp_path / "columns.xyz"
    np.savetxt(plain, points)
    assert len(load_cloud(str(plain), units="mm", settings=CloudSettings(outlier_neighbors=0))
               ) == 3000
    meshfile = tmp_path / "mesh.ply"
    mesh.export(meshfile)
    assert isinstance(load_surface(str(meshfile), units="mm"), MeshSurface)
    assert isinstance(load_surface("duck"), MeshSurface)


def test_nan_points_are_named_or_dropped_on_request(tmp_path):
    points = noisy_samples(ellipsoid_mesh([20.0, 20.0, 30.0], 4), 2000, 9)
    points[17] = [np.nan, 1.0, 2.0]
    points[40] = [np.inf, 0.0, 0.0]
    path = tmp_path / "holes.xyz"
    np.savetxt(path, points)
    with pytest.raises(CloudError, match=r"holes\.xyz: 2 of 2000 points have non-finite "
                                         r"coordinates \(first: point 17"):
        load_cloud(str(path))
    cloud = load_cloud(str(path), units="mm", settings=CloudSettings(drop_nonfinite=True))
    assert len(cloud) <= 1998 and cloud.steps[0]["removed"] == 2


def test_too_few_points_a_line_and_a_spot_are_refused(tmp_path):
    with pytest.raises(CloudError, match="<points>: 6 points in the input; a quadric needs "
                                         "at least 10"):
        load_cloud(np.random.default_rng(0).normal(size=(6, 3)))
    t = np.linspace(0.0, 1.0, 200)
    line = np.c_[t, 2 * t, -t] + [5.0, 5.0, 5.0]
    path = tmp_path / "line.ply"
    write_cloud(path, line)
    with pytest.raises(CloudError, match=r"line\.ply: all 200 points lie on one line"):
        load_surface(str(path))
    with pytest.raises(CloudError, match="all 50 points coincide"):
        load_cloud(np.ones((50, 3)))
    with pytest.raises(MeshError, match="no such file"):
        load_cloud(str(tmp_path / "missing.pcd"))
    with pytest.raises(CloudError, match=r"after voxel down-sampling \(voxel_size 100"):
        load_cloud(noisy_samples(ellipsoid_mesh([20.0, 20.0, 30.0], 3), 500, 1), units="mm",
                   settings=CloudSettings(voxel_size=0.1))
    with pytest.raises(ValueError, match="reconstruct: unknown value 'marching'"):
        CloudSettings(reconstruct="marching")
    with pytest.raises(ValueError, match="voxel_size: must be a non-negative number"):
        CloudSettings(voxel_size=-1.0)


def test_json_has_point_counts_and_no_face_counts():
    points = noisy_samples(ellipsoid_mesh([15.0, 20.0, 30.0], 4), 3000, 11)
    result = decompose(load_cloud(points, units="mm"))
    data = json.loads(json.dumps(segmentation_to_dict(result)))
    assert data["units"] == "mm" and data["mesh"]["kind"] == "point_cloud"
    for s in data["segments"]:
        assert s["face_count"] is None
        assert {"id", "type", "center", "axes", "semi_axes", "area", "fit_error",
                "point_count"} <= set(s)
    assert sum(s["point_count"] for s in data["segments"]) == data["mesh"]["points"]
    top = data["segments"][0]
    assert top["type"] == "ellipsoid" and top["visible_fraction"] > 0.95
    assert np.allclose(top["semi_axes"], [15.0, 20.0, 30.0], rtol=0.03)  # millimetres
    coarser = result.at(result.threshold * 4)  # reading the tree works for clouds
    assert len(coarser.segments) <= len(result.segments)
    assert sum(s.element_count for s in coarser.segments) == len(result.surface.points)


def test_a_cloud_saved_five_times_over_is_the_cloud_once():
    from softgrasp.segmentation import decompose
    from softgrasp.surface import load_cloud

    rng = np.random.default_rng(3)
    sphere = rng.normal(size=(3000, 3))
    sphere = 20.0 * sphere / np.linalg.norm(sphere, axis=1, keepdims=True)
    once = load_cloud(sphere, units="mm")
    five = load_cloud(np.tile(sphere, (5, 1)), units="mm")
    merge = next(s for s in five.steps if s["step"] == "merge_duplicate_points")
    assert merge["removed"] == 4 * 3000
    assert np.array_equal(five.points, once.points)
    assert len(decompose(five).segments) == len(decompose(once).segments)
