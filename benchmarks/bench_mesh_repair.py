"""Winding repair and mass properties on meshes as they come, side by side in one run.

1. ``repair_orientation`` (vectorised breadth-first propagation) against trimesh's
   ``fix_winding`` (the same propagation, one face pair at a time), on icospheres with a
   random half of the faces reversed; both must give the same faces.
2. ``mesh_mass_properties`` (bodies split, holes filled, union of overlapping bodies)
   against trimesh's plain ``mass_properties`` on the built-in objects with several or
   open bodies, with the volumes each gives.

Run: .venv/bin/python benchmarks/bench_mesh_repair.py
"""

import time

import numpy as np
import trimesh

from softgrasp.objects import builtin_object
from softgrasp.surface import load_mesh
from softgrasp.surface.bodies import mesh_mass_properties
from softgrasp.surface.orientation import repair_orientation


def scrambled(subdivisions, seed=0):
    sphere = trimesh.creation.icosphere(subdivisions)
    faces = sphere.faces.copy()
    flip = np.random.default_rng(seed).random(len(faces)) < 0.5
    faces[flip] = faces[flip][:, ::-1]
    return sphere, faces


def best_of(fn, repeats=3):
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return min(times)


def trimesh_repair(mesh):
    trimesh.repair.fix_winding(mesh)
    trimesh.repair.fix_inversion(mesh)


def winding():
    print("winding repair, half the faces reversed (best of 3, seconds)")
    print(f"{'faces':>8} {'softgrasp':>10} {'trimesh':>9} {'ratio':>6}  same faces")
    for subdivisions in (4, 5, 6):
        sphere, faces = scrambled(subdivisions)
        ours = trimesh.Trimesh(sphere.vertices, faces, process=False)
        theirs = trimesh.Trimesh(sphere.vertices, faces, process=False)

        t_ours = best_of(lambda v=sphere.vertices, f=faces: repair_orientation(
            trimesh.Trimesh(v, f, process=False)))
        t_theirs = best_of(lambda v=sphere.vertices, f=faces: trimesh_repair(
            trimesh.Trimesh(v, f, process=False)), repeats=1 if subdivisions == 6 else 3)
        repair_orientation(ours)
        trimesh_repair(theirs)
        same = np.array_equal(np.sort(ours.faces, axis=1), np.sort(theirs.faces, axis=1)) \
            and np.allclose(ours.face_normals, theirs.face_normals)
        print(f"{len(faces):>8} {t_ours:>10.3f} {t_theirs:>9.3f} {t_theirs / t_ours:>6.1f}  "
              f"{same}")


def mass():
    print("\nmass properties (best of 3, milliseconds; volumes in cm^3)")
    print(f"{'object':<12} {'bodies':>6} {'softgrasp':>10} {'trimesh':>8}  "
          f"{'volume':>8} {'naive':>8} {'hull':>8}  source")
    for name in ("mug", "teddy", "random_000", "random_002"):
        mesh = load_mesh(builtin_object(name), units="mm").mesh
        t_ours = best_of(lambda m=mesh: mesh_mass_properties(m, 1000.0))
        t_naive = best_of(lambda m=mesh: trimesh.Trimesh(m.vertices, m.faces).mass_properties)
        props = mesh_mass_properties(mesh, 1000.0)
        print(f"{name:<12} {props.bodies:>6} {t_ours * 1e3:>10.1f} {t_naive * 1e3:>8.1f}  "
              f"{props.volume * 1e6:>8.2f} {mesh.volume * 1e6:>8.2f} "
              f"{mesh.convex_hull.volume * 1e6:>8.2f}  {props.center_source}")


if __name__ == "__main__":
    winding()
    mass()
