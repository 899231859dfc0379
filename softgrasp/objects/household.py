"""Household objects as robotics simulation packages ship them: low-poly, flat-faced, in mm.

The paper's objects are smooth quadric patches; the meshes people have are not. These are
the kinds of mesh a new user tries first, each as coarse as a simulation asset:

* generated here, closed and outward-wound: ``box`` (a 50 mm cube, 12 triangles),
  ``flat_box`` (80 x 60 x 30 mm), ``milk_carton`` (70 x 70 mm, 195 mm high with a gable
  top), ``cereal_box`` (190 x 70 x 270 mm: only its 70 mm depth fits an 85 mm gripper),
  ``hex_bottle`` (a hexagonal prism, 60 mm across the corners, with a narrower neck),
  ``can`` (a 16-sided prism, 66 mm across, 122 mm high), ``puck`` (100 mm across, 30 mm
  thick: too wide across, graspable only across its two faces), ``tool_handle`` (a
  12-sided rod, 30 mm across, 130 mm long), ``lemon`` (a 12 x 8 UV spheroid with pointed
  ends, 56 x 56 x 80 mm), ``bread`` (a loaf of 60 x 150 x 55 mm with a bevelled top) and
  ``mug_generated`` (a 16-sided cup, 80 mm across, with a square-section handle, one
  closed body);
* read at run time from ``pybullet_data`` when pybullet is installed (never copied here):
  ``mug`` (``objects/mug.obj``: open, two bodies), ``teddy`` (``teddy2_VHACD_CHs``:
  15 overlapping convex hulls, URDF scale 0.1) and ``random_000`` ... (``random_urdfs``,
  multi-part, URDF scale 0.015).

Every mesh is z-up with its base at z = 0 (the pybullet ones as their URDFs place them,
shifted so),
and carries ``metadata["units"] == "mm"`` and ``metadata["name"]``.
"""

from __future__ import annotations

import math
import os
import re
from collections.abc import Callable
from typing import Any

import numpy as np
import trimesh

__all__ = ["GENERATED", "PYBULLET_OBJECTS", "household_names", "household_object"]


def _finish(mesh: trimesh.Trimesh, name: str) -> trimesh.Trimesh:
    """z-up, base at z = 0, outward winding, metadata."""
    mesh = trimesh.Trimesh(mesh.vertices - [0.0, 0.0, mesh.bounds[0, 2]], mesh.faces,
                           process=False)
    if mesh.is_watertight and mesh.volume < 0:
        mesh.invert()
    mesh.metadata.update({"units": "mm", "name": name})
    return mesh


def _prism(polygon: np.ndarray, height: float) -> trimesh.Trimesh:
    """A closed prism over a convex polygon (counter-clockwise, (n, 2) mm) from z = 0."""
    n = len(polygon)
    bottom = np.c_[polygon, np.zeros(n)]
    top = np.c_[polygon, np.full(n, height)]
    vertices = np.vstack([bottom, top, [[*polygon.mean(axis=0), 0.0],
                                        [*polygon.mean(axis=0), height]]])
    faces = []
    for i in range(n):
        j = (i + 1) % n
        faces += [[i, j, n + j], [i, n + j, n + i],          # side
                  [2 * n, j, i], [2 * n + 1, n + i, n + j]]  # bottom fan, top fan
    return trimesh.Trimesh(vertices, np.array(faces), process=False)


def _regular_polygon(sides: int, radius: float, phase: float = 0.0) -> np.ndarray:
    angles = phase + 2 * np.pi * np.arange(sides) / sides
    return radius * np.c_[np.cos(angles), np.sin(angles)]


def _box(x: float, y: float, z: float) -> trimesh.Trimesh:
    box = trimesh.creation.box([x, y, z])
    return trimesh.Trimesh(box.vertices + [0.0, 0.0, z / 2], box.faces, process=False)


def box() -> trimesh.Trimesh:
    return _finish(_box(50.0, 50.0, 50.0), "box")


def flat_box() -> trimesh.Trimesh:
    return _finish(_box(80.0, 60.0, 30.0), "flat_box")


def cereal_box() -> trimesh.Trimesh:
    return _finish(_box(190.0, 70.0, 270.0), "cereal_box")


def milk_carton() -> trimesh.Trimesh:
    """A 70 x 70 mm box 170 mm high under a gable roof rising to 195 mm (the ridge along x)."""
    w, h, ridge = 35.0, 170.0, 195.0
    profile = np.array([[-w, 0.0], [w, 0.0], [w, h], [0.0, ridge], [-w, h]])  # in (y, z)
    n = len(profile)
    front = np.c_[np.full(n, -w), profile]
    back = np.c_[np.full(n, w), profile]
    vertices = np.vstack([front, back])
    faces = [[0, 2, 1], [0, 3, 2], [0, 4, 3]]            # front (x = -w), fan
    faces += [[n + 0, n + 1, n + 2], [n + 0, n + 2, n + 3], [n + 0, n + 3, n + 4]]
    for i in range(n):
        j = (i + 1) % n
        faces += [[i, j, n + j], [i, n + j, n + i]]
    return _finish(trimesh.Trimesh(vertices, np.array(faces), process=False), "milk_carton")


def hex_bottle() -> trimesh.Trimesh:
    """A hexagonal body (30 mm to the corners, 150 mm high) under a hexagonal neck."""
    body = _prism(_regular_polygon(6, 30.0), 150.0)
    neck = _prism(_regular_polygon(6, 12.0), 40.0)
    neck.apply_translation([0.0, 0.0, 150.0])
    return _finish(_union([body, neck]), "hex_bottle")


def can() -> trimesh.Trimesh:
    return _finish(_prism(_regular_polygon(16, 33.0), 122.0), "can")


def puck() -> trimesh.Trimesh:
    return _finish(_prism(_regular_polygon(24, 50.0), 30.0), "puck")


def tool_handle() -> trimesh.Trimesh:
    """A 12-sided rod lying along x (130 mm long, 30 mm across), as a handle lies on a table."""
    rod = _prism(_regular_polygon(12, 15.0), 130.0)
    rod.apply_transform(trimesh.transformations.rotation_matrix(math.pi / 2, [0, 1, 0]))
    return _finish(rod, "tool_handle")


def lemon() -> trimesh.Trimesh:
    """A 12 x 8 UV spheroid (semi-axes 28, 28, 40 mm) whose poles are pulled into tips."""
    sphere = trimesh.creation.uv_sphere(radius=1.0, count=[8, 12])
    v = sphere.vertices * [28.0, 28.0, 36.0]
    tip = np.abs(sphere.vertices[:, 2]) > 0.999
    v[tip, 2] = np.sign(v[tip, 2]) * 40.0
    return _finish(trimesh.Trimesh(v, sphere.faces, process=False), "lemon")


def bread() -> trimesh.Trimesh:
    """A loaf 60 mm wide, 150 mm long: straight sides to 40 mm, a bevelled top at 55 mm."""
    w, length = 30.0, 75.0
    profile = np.array([[-w, 0.0], [w, 0.0], [w, 40.0], [18.0, 55.0], [-18.0, 55.0],
                        [-w, 40.0]])  # (x, z), extruded along y
    n = len(profile)
    front = np.c_[profile[:, 0], np.full(n, -length), profile[:, 1]]
    back = np.c_[profile[:, 0], np.full(n, length), profile[:, 1]]
    vertices = np.vstack([front, back])
    faces = [[0, k + 1, k + 2] for k in range(n - 2)]  # front fan (y = -length)
    faces += [[n, n + k + 2, n + k + 1] for k in range(n - 2)]
    for i in range(n):
        j = (i + 1) % n
        faces += [[i, n + j, j], [i, n + i, n + j]]
    mesh = trimesh.Trimesh(vertices, np.array(faces), process=False)
    if mesh.volume < 0:
        mesh.invert()
    return _finish(mesh, "bread")


def mug_generated() -> trimesh.Trimesh:
    """A 16-sided cup (40 mm to the corners, 95 mm high) with a square-section handle."""
    cup = _prism(_regular_polygon(16, 40.0), 95.0)
    parts = [cup]
    for z0, z1, x0, x1 in ((20.0, 30.0, 36.0, 62.0), (65.0, 75.0, 36.0, 62.0),
                           (20.0, 75.0, 52.0, 62.0)):
        part = _box(x1 - x0, 12.0, z1 - z0)
        part.apply_translation([0.5 * (x0 + x1), 0.0, z0])
        parts.append(part)
    return _finish(_union(parts), "mug_generated")


def _union(meshes: list) -> trimesh.Trimesh:
    """An exact boolean union (manifold3d), so the result is one closed body."""
    import manifold3d

    result: Any = None
    for mesh in meshes:
        m = manifold3d.Manifold(manifold3d.Mesh(
            vert_properties=np.asarray(mesh.vertices, dtype=np.float32),
            tri_verts=np.asarray(mesh.faces, dtype=np.uint32)))
        result = m if result is None else result + m
    out = result.to_mesh()
    return trimesh.Trimesh(np.asarray(out.vert_properties)[:, :3],
                           np.asarray(out.tri_verts), process=True)


GENERATED: dict[str, Callable[[], trimesh.Trimesh]] = {
    "box": box, "flat_box": flat_box, "milk_carton": milk_carton, "cereal_box": cereal_box,
    "hex_bottle": hex_bottle, "can": can, "puck": puck, "tool_handle": tool_handle,
    "lemon": lemon, "bread": bread, "mug_generated": mug_generated,
}

# name -> (file inside pybullet_data, the URDF's mesh scale in mm per unit, y-up?)
PYBULLET_OBJECTS = {
    "mug": ("objects/mug.obj", 1000.0, False),
    "teddy": ("teddy2_VHACD_CHs.obj", 100.0, False),
    **{f"random_{i:03d}": (f"random_urdfs/{i:03d}/{i:03d}.obj", 15.0, False)
       for i in (0, 1, 2, 3, 4)},
}


def _pybullet_path(relative: str) -> str | None:
    try:
        import pybullet_data
    except ImportError:
        return None
    path = os.path.join(pybullet_data.getDataPath(), relative)
    return path if os.path.isfile(path) else None


def urdf_mesh_scale(urdf_path: str) -> float | None:
    """The first ``<mesh ... scale="s s s">`` of a URDF file (a uniform scale), or None."""
    with open(urdf_path, encoding="utf-8") as fh:
        found = re.search(r'<mesh[^>]*scale="\s*([0-9.eE+-]+)', fh.read())
    return float(found.group(1)) if found else None


def pybullet_object(name: str) -> trimesh.Trimesh:
    """A mesh shipped with pybullet_data, as the URDF scales it, z-up, in mm (as it is in
    the file otherwise: open, several bodies, overlapping hulls)."""
    relative, scale, y_up = PYBULLET_OBJECTS[name]
    path = _pybullet_path(relative)
    if path is None:
        raise ValueError(f"{name}: needs pybullet_data's {relative}: pip install pybullet")
    loaded: Any = trimesh.load(path, force="mesh", process=False)
    vertices = np.asarray(loaded.vertices, dtype=np.float64) * scale
    if y_up:
        vertices = vertices @ np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]])
    mesh = trimesh.Trimesh(vertices, np.asarray(loaded.faces), process=False)
    mesh = trimesh.Trimesh(mesh.vertices - [0.0, 0.0, mesh.bounds[0, 2]], mesh.faces,
                           process=False)
    mesh.metadata.update({"units": "mm", "name": name})
    return mesh


def household_names() -> tuple[str, ...]:
    """The generated objects, then the pybullet ones that are installed."""
    return tuple(GENERATED) + tuple(n for n, (rel, _, _) in PYBULLET_OBJECTS.items()
                                    if _pybullet_path(rel) is not None)


def household_object(name: str) -> trimesh.Trimesh:
    """A household object by name (see the module docstring), in mm."""
    if name in GENERATED:
        return GENERATED[name]()
    if name in PYBULLET_OBJECTS:
        return pybullet_object(name)
    raise ValueError(f"unknown household object {name!r}; valid names: "
                     f"{', '.join(household_names())}")
