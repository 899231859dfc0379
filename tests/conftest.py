"""Shared helpers for the tests: synthetic meshes in millimetres, placed far from the origin."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh
from scipy.spatial.transform import Rotation


def ellipsoid_mesh(semi_axes, subdivisions=4) -> trimesh.Trimesh:
    sphere = trimesh.creation.icosphere(subdivisions=subdivisions)
    return trimesh.Trimesh(sphere.vertices * np.asarray(semi_axes), sphere.faces, process=False)


def cylinder_mesh(radii, height, sections=96, capped=True) -> trimesh.Trimesh:
    """An elliptic cylinder along z with semi-axes ``radii`` (x, y), centred at the origin."""
    cyl = trimesh.creation.cylinder(radius=1.0, height=height, sections=sections)
    # Split the side into bands so the side's triangles are not needle-thin.
    cyl = cyl.subdivide().subdivide()
    v = cyl.vertices.copy()
    r = np.linalg.norm(v[:, :2], axis=1)
    side = np.isclose(r, 1.0)
    v[side, :2] /= r[side, None]
    v[:, 0] *= radii[0]
    v[:, 1] *= radii[1]
    mesh = trimesh.Trimesh(v, cyl.faces, process=False)
    if not capped:
        keep = np.abs(mesh.face_normals[:, 2]) < 0.5
        mesh.update_faces(keep)
        mesh.remove_unreferenced_vertices()
    return mesh


def rigid_motion(seed: int, offset=(1000.0, -700.0, 450.0)):
    rot = Rotation.random(random_state=seed).as_matrix()
    return rot, np.asarray(offset, dtype=float)


def moved(mesh: trimesh.Trimesh, rot, offset) -> trimesh.Trimesh:
    return trimesh.Trimesh(mesh.vertices @ rot.T + offset, mesh.faces, process=False)


def angle_deg(u, v) -> float:
    """Angle between two lines (directions up to sign)."""
    c = abs(float(np.dot(u, v)) / (np.linalg.norm(u) * np.linalg.norm(v)))
    return float(np.degrees(np.arccos(min(c, 1.0))))


@pytest.fixture(scope="session")
def builtin_duck_segmentation():
    from softgrasp.segmentation import decompose

    return decompose("duck")
