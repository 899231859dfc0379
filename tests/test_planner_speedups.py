"""The planner's cheaper paths give what the plain ones gave (issue 14).

- ferrari_canny of two soft contacts from two 3-D hulls equals the 6-D qhull value;
- drop_repeats over arrays keeps exactly the postures of the pairwise loop;
- cross3 is np.cross bit for bit;
- the quadric patch is computed for the candidates that are scored, and only for them.
"""

import numpy as np
import pytest

from softgrasp._vectors import cross3
from softgrasp.objects import builtin_object
from softgrasp.planner import plan
from softgrasp.postures import drop_repeats, generate_postures
from softgrasp.quality import Contact, ferrari_canny
from softgrasp.segmentation import decompose
from softgrasp.surface import load_mesh


def _pair(rng):
    d = rng.normal(size=3)
    d /= np.linalg.norm(d)
    q = -d + rng.normal(size=3) * rng.choice([0.0, 0.05, 0.3])
    q /= np.linalg.norm(q)
    r = rng.uniform(0.01, 0.08)
    points = (r * d + rng.normal(size=3) * 0.003, r * q)
    return [Contact(p, -p / np.linalg.norm(p), rng.uniform(0.2, 1.0), rng.uniform(0.001, 0.02),
                    "soft") for p in points]


@pytest.mark.parametrize("norm", ["L1", "Linf"])
def test_two_contact_polyhedral_epsilon_equals_the_qhull_one(norm):
    rng = np.random.default_rng(11)
    compared = closed = 0
    for _ in range(40):
        contacts = _pair(rng)
        center = rng.normal(size=3) * 0.01
        for edges in (8, 20) if norm == "L1" else (8,):
            fast = ferrari_canny(contacts, center, 0.05, norm=norm, edges=edges)
            slow = ferrari_canny(contacts, center, 0.05, norm=norm, edges=edges,
                                 method="qhull")
            if slow.facets == 0:  # qhull itself failed (issue 19); nothing to compare
                continue
            compared += 1
            assert fast.status == slow.status
            assert fast.value == pytest.approx(slow.value, rel=1e-9, abs=1e-15)
            closed += fast.status == "optimal"
    assert compared >= 30 and closed >= 10  # both verdicts were exercised


def test_two_contact_polyhedral_falls_back_for_hard_contacts():
    contacts = [Contact([0.03, 0, 0], [-1, 0, 0], 0.5, 0.0, "hard"),
                Contact([-0.03, 0, 0], [1, 0, 0], 0.5, 0.0, "hard")]
    result = ferrari_canny(contacts, np.zeros(3), 0.05, edges=8)
    assert result.status == "not_force_closure" and result.points > 16  # qhull's points
    with pytest.raises(ValueError, match="method"):
        ferrari_canny(contacts, np.zeros(3), 0.05, method="fast")


def _drop_repeats_pairwise(postures, distance, angle_deg=10.0, pad_swaps=False):
    cosine = float(np.cos(np.radians(angle_deg)))
    kept = []
    for p in postures:
        if not any(q.surface == p.surface and np.linalg.norm(q.position - p.position) < distance
                   and q.approach @ p.approach > cosine
                   and (q.closing @ p.closing if pad_swaps else abs(q.closing @ p.closing))
                   > cosine for q in kept):
            kept.append(p)
    return kept


@pytest.mark.parametrize("pad_swaps", [False, True])
def test_drop_repeats_keeps_what_the_pairwise_loop_kept(pad_swaps):
    surface = load_mesh(builtin_object("duck"), "mm")
    segments = decompose(surface).segments
    postures = generate_postures(segments) * 2  # every posture repeated once
    for distance in (1e-4, 5e-3, 2e-2):
        fast = drop_repeats(postures, distance, pad_swaps=pad_swaps)
        slow = _drop_repeats_pairwise(postures, distance, pad_swaps=pad_swaps)
        assert [id(p) for p in fast] == [id(p) for p in slow]
    assert len(drop_repeats(postures, 1e-4)) <= len(postures) // 2


def test_cross3_is_np_cross_bit_for_bit():
    rng = np.random.default_rng(5)
    for _ in range(2000):
        a, b = rng.normal(size=3) * rng.choice([1e-9, 1.0, 1e9]), rng.normal(size=3)
        assert np.array_equal(cross3(a, b), np.cross(a, b))


def test_quadric_patch_only_on_scored_candidates():
    result = plan(load_mesh(builtin_object("mug"), "mm"))
    statuses = {c.status for c in result.candidates}
    assert {"ok", "collision"} <= statuses
    for c in result.candidates:
        placed = [ct for ct in c.contacts if ct.in_contact is not None]
        if c.status == "ok":
            assert all(ct.quadric is not None and ct.quadric.en > 0 for ct in c.contacts)
        elif placed:
            assert all(ct.quadric is None for ct in c.contacts)


@pytest.mark.parametrize("name", ["teddy", "random_urdfs/001", "mug"])
def test_compiled_mesh_gap_is_the_numpy_reference_on_real_meshes(name):
    """The one-pass compiled gap (index ranges, areas and casts in one kernel) equals the
    vectorised numpy form to the bit on low-poly real meshes, pads in every direction."""
    from softgrasp.contact import MeshGap, Pad
    from softgrasp.contact._reference import mesh_gap_on_grid

    pybullet_data = pytest.importorskip("pybullet_data")
    import os

    import trimesh

    path = {"teddy": "teddy2_VHACD_CHs.obj", "mug": "objects/mug.obj",
            "random_urdfs/001": "random_urdfs/001/001.obj"}[name]
    mesh = trimesh.load(os.path.join(pybullet_data.getDataPath(), path), force="mesh")
    rng = np.random.default_rng(2)
    center = mesh.bounds.mean(axis=0)
    size = float(np.ptp(mesh.bounds, axis=0).max())
    for _ in range(12):
        normal = rng.normal(size=3)
        normal /= np.linalg.norm(normal)
        across = np.cross(normal, rng.normal(size=3))
        pad = Pad(center - 0.6 * size * normal + rng.normal(size=3) * 0.1 * size, normal,
                  across, 0.4 * size, 0.3 * size)
        xs, ys = np.linspace(-0.2 * size, 0.2 * size, 33), np.linspace(-0.15 * size,
                                                                      0.15 * size, 25)
        gap = MeshGap(mesh, pad)
        assert np.array_equal(gap.on_grid(xs, ys), mesh_gap_on_grid(gap, xs, ys))
