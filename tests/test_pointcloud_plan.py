"""Planning on point clouds: points as obstacles, quadric patches, unseen contacts, CLI."""

from __future__ import annotations

import json

import numpy as np
import pytest
import trimesh

from softgrasp.cli import main
from softgrasp.plan_json import plan_to_dict
from softgrasp.planner import PlanSettings, plan
from softgrasp.surface import CloudSettings, PointCollider, load_cloud, write_cloud
from softgrasp.surface.views import render_view

SEMI_MM = (25.0, 18.0, 14.0)
FLOATING = PlanSettings(support="none")  # no table under the synthetic objects


def ellipsoid(semi=SEMI_MM):
    s = trimesh.creation.icosphere(4)
    return trimesh.Trimesh(s.vertices * np.asarray(semi), s.faces, process=False)


def samples(mesh, n, seed, noise=0.05):
    p, _ = trimesh.sample.sample_surface(mesh, n, seed=seed)
    return p + np.random.default_rng(seed).normal(scale=noise, size=p.shape)


@pytest.fixture(scope="module")
def cloud_plan():
    return plan(load_cloud(samples(ellipsoid(), 4000, 0), units="mm"), settings=FLOATING)


def test_point_collider_finds_exactly_the_points_in_a_box():
    rng = np.random.default_rng(0)
    points = rng.uniform(-1, 1, size=(5000, 3))
    rotation = trimesh.transformations.random_rotation_matrix(rng.random(3))
    transform = rotation.copy()
    transform[:3, 3] = [0.2, -0.1, 0.3]
    extents = np.array([0.5, 0.3, 0.8])
    local = (points - transform[:3, 3]) @ transform[:3, :3]
    expected = np.flatnonzero(np.all(np.abs(local) <= extents / 2, axis=1))
    found = PointCollider(points).elements_in_box(extents, transform)
    assert np.array_equal(found, expected) and len(found) > 50


def test_a_clean_cloud_plans_like_its_mesh(cloud_plan):
    mesh_plan = plan(ellipsoid(), units="mm", settings=FLOATING)
    assert [c.status for c in cloud_plan.candidates] == ["ok"] * 12
    assert cloud_plan.object.center_source == "convex_hull"
    by_index = {c.index: c for c in mesh_plan.candidates}
    for c in cloud_plan.candidates:
        m = by_index[c.index]
        assert np.allclose(np.abs(c.closing @ m.closing), 1.0, atol=1e-3)
        assert c.quality.epsilon.value == pytest.approx(m.quality.epsilon.value, rel=0.05)
        for contact in c.contacts:
            assert contact.seen_fraction > 0.9
        assert c.flags == ()
    # The same ranking up to near-ties: the best cloud grasp is among the mesh's best.
    best = cloud_plan.ranked[0].quality.epsilon.value
    assert best == pytest.approx(mesh_plan.ranked[0].quality.epsilon.value, rel=0.02)


def test_points_of_another_body_collide():
    body = samples(ellipsoid(), 4000, 1)
    obstacle = samples(trimesh.creation.box([8.0, 8.0, 8.0]), 600, 2) + [0.0, 0.0, 24.0]
    result = plan(load_cloud(np.vstack([body, obstacle]), units="mm"), settings=FLOATING)
    blocked = [c for c in result.candidates if c.status == "collision"]
    assert blocked
    # Closing along z means a pad above the body, inside the box's points.
    assert all(abs(c.closing[2]) < 0.9 for c in result.ranked)
    assert any("meets the object's points beyond the pads' press" in c.reason for c in blocked)


def test_single_view_flags_contacts_on_unseen_surface():
    view = render_view(ellipsoid(), units="mm", camera=[0.0, 0.0, 0.15], noise=0.05e-3,
                       resolution=(160, 120))
    result = plan(view.to_cloud(), settings=FLOATING)
    ok = [c for c in result.candidates if c.status == "ok"]
    assert ok
    for c in ok:
        seen = np.array([contact.seen_fraction for contact in c.contacts])
        # Seen from +z: a pad well below the equator touches the extrapolated quadric,
        # one well above it the observed points.
        height = np.array([contact.point[2] for contact in c.contacts])
        assert np.all(seen[height < -0.004] < 0.5) and np.all(seen[height > 0.004] > 0.5)
        assert ("unseen_contact" in c.flags) == bool(np.any(seen < 0.5))
    assert any("unseen_contact" in c.flags for c in ok)
    assert "flagged" in result.message


def test_plan_json_and_cli_on_a_cloud_file(tmp_path, cloud_plan):
    data = json.loads(json.dumps(plan_to_dict(cloud_plan)))
    assert data["mesh"]["kind"] == "point_cloud"
    assert all(s["face_count"] is None and s["point_count"] > 0 for s in data["segments"])
    c = data["candidates"][0]
    assert c["flags"] == [] and c["contacts"][0]["seen_fraction"] > 0.9
    path = tmp_path / "body.ply"
    write_cloud(path, samples(ellipsoid(), 3000, 3))
    out = tmp_path / "plan.json"
    png = tmp_path / "plan.png"
    assert main(["plan", str(path), "--units", "mm", "--json", str(out), "--figure", str(png),
                 "--voxel-size", "0.8", "--support", "none", "--quiet"]) == 0
    written = json.loads(out.read_text())
    steps = [s["step"] for s in written["mesh"]["steps"]]
    assert "voxel_down_sample" in steps and written["counts"]["ok"] > 0
    assert png.stat().st_size > 10_000


@pytest.mark.slow
def test_poisson_and_ball_pivoting_reconstructions_plan():
    points = samples(ellipsoid(), 6000, 4)
    for method in ("poisson", "ball_pivoting"):
        cloud = load_cloud(points, units="mm", settings=CloudSettings(reconstruct=method))
        assert cloud.reconstruction is not None
        result = plan(cloud, settings=FLOATING)
        assert result.counts()["ok"] > 12
