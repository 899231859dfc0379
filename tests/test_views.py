"""Single-view rendering: deterministic for a seed, only the front is seen, noise along rays."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from softgrasp.cli import main
from softgrasp.surface import load_cloud
from softgrasp.surface.views import camera_position, render_view

MM = 1e-3  # render_view takes metres


def sphere_mm(radius=20.0, center=(100.0, -50.0, 30.0)):
    s = trimesh.creation.icosphere(4)
    return trimesh.Trimesh(s.vertices * radius + center, s.faces, process=False)


def test_deterministic_for_a_seed_and_different_for_another():
    a = render_view(sphere_mm(), units="mm", noise=0.2 * MM, seed=3, resolution=(80, 60))
    b = render_view(sphere_mm(), units="mm", noise=0.2 * MM, seed=3, resolution=(80, 60))
    c = render_view(sphere_mm(), units="mm", noise=0.2 * MM, seed=4, resolution=(80, 60))
    assert np.array_equal(a.points, b.points) and np.array_equal(a.faces, b.faces)
    assert not np.array_equal(a.points, c.points)
    assert np.array_equal(a.true_points, c.true_points)


def test_sees_only_the_front_and_noise_is_along_the_rays():
    center = np.array([100.0, -50.0, 30.0])
    camera = center + [100.0, 0.0, 0.0]
    view = render_view(sphere_mm(center=center), camera=camera * MM, units="mm",
                       noise=0.1 * MM,
                       seed=0, resolution=(160, 120), max_incidence_deg=89.0)
    true = view.true_points * 1e3
    assert len(true) > 1000
    # Every hit is on the sphere and on the camera's side of it.
    assert np.allclose(np.linalg.norm(true - center, axis=1), 20.0, atol=0.05)
    assert true[:, 0].min() > center[0] + 0.5  # the silhouette is a bit in front
    toward = camera - true
    assert np.all(np.einsum("ij,ij->i", view.normals, toward) > 0)
    # Noise displaces each point along its ray from the camera, with the asked spread.
    offset = (view.points - view.true_points) * 1e3
    rays = true - camera
    rays /= np.linalg.norm(rays, axis=1)[:, None]
    assert np.allclose(np.cross(offset, rays), 0.0, atol=1e-9)
    assert np.std(np.einsum("ij,ij->i", offset, rays)) == pytest.approx(0.1, rel=0.1)


def test_camera_from_angles_and_bad_cameras():
    assert np.allclose(camera_position([0, 0, 0], 2.0, 90.0, 0.0), [0.0, 2.0, 0.0])
    view = render_view(sphere_mm(), units="mm", azimuth=90.0, elevation=0.0,
                       resolution=(40, 30))
    assert np.all(view.true_points[:, 1] * 1e3 > -50.0)  # seen from +y
    with pytest.raises(ValueError, match="sees no surface"):
        render_view(sphere_mm(), units="mm", camera=[0.0, 0.0, 0.0], target=[-0.1, 0, 0],
                    resolution=(20, 20))
    with pytest.raises(ValueError, match="noise: must be a non-negative number"):
        render_view(sphere_mm(), units="mm", noise=-1.0)
    with pytest.raises(ValueError, match="camera: must be three finite numbers"):
        render_view(sphere_mm(), units="mm", camera=[1.0, 2.0])


def test_half_visible_ellipsoid_is_still_an_ellipsoid_covering_half(tmp_path):
    semi = np.array([15.0, 20.0, 30.0])
    s = trimesh.creation.icosphere(5)
    mesh = trimesh.Trimesh(s.vertices * semi, s.faces, process=False)
    view = render_view(mesh, units="mm", noise=0.05 * MM, seed=1, resolution=(200, 150))
    path = tmp_path / "view.pcd"
    view.save(path)
    from softgrasp.segmentation import decompose
    from softgrasp.surface import segment_coverage

    cloud = load_cloud(str(path), units="mm")
    seg = decompose(cloud).segments[0]
    assert seg.type == "ellipsoid"
    assert np.allclose(seg.semi_axes * 1e3, semi, rtol=0.05)
    assert 0.3 < segment_coverage(seg, cloud.points[seg.elements]) < 0.7
    out = tmp_path / "cli.xyz"
    assert main(["view", "duck", "--out", str(out), "--noise", "0.1", "--resolution", "40",
                 "30", "--quiet"]) == 0
    assert len(np.loadtxt(out)) > 100
