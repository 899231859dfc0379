"""Time the Winkler contact-patch model on a quadric and on meshes at two resolutions.

One pad (40 x 40 mm) pressed 2 mm into the tip of an ellipsoid with semi-axes
(40, 30, 50) mm, given either as its exact quadric or as icospheres of increasing
tessellation. Prints, per surface, the median wall time of a full `contact_patch` call
(slide, coarse pass, refined pass, integrals) at both resolutions, their ratio, and e_n
relative to the quadric at the same resolution.

Run from the repository root:  .venv/bin/python benchmarks/bench_contact.py
"""

import statistics
import time

import numpy as np
import trimesh

from softgrasp.contact import Pad, contact_patch

RESOLUTIONS = (64, 256)
REPEATS = 7
A, B, C = 0.04, 0.03, 0.05

ellipsoid = np.array([1 / A**2, 1 / B**2, 1 / C**2, 0, 0, 0, 0, 0, 0, -1.0])
pad = Pad(center=[0.0, 0.0, C + 0.005], normal=[0, 0, -1], width_axis=[1, 0, 0],
          width=0.04, height=0.04)

surfaces = {"quadric (exact)": ellipsoid}
for subdivisions in (4, 5, 6):
    mesh = trimesh.creation.icosphere(subdivisions=subdivisions)
    mesh.apply_scale([A, B, C])
    surfaces[f"mesh, {len(mesh.faces)} faces"] = mesh


def median_time(surface, resolution):
    contact_patch(surface, pad, resolution=resolution)  # warm caches
    times = []
    for _ in range(REPEATS):
        start = time.perf_counter()
        patch = contact_patch(surface, pad, resolution=resolution)
        times.append(time.perf_counter() - start)
    return statistics.median(times), patch


reference = {resolution: median_time(ellipsoid, resolution)[1] for resolution in RESOLUTIONS}
low, high = RESOLUTIONS
print(f"contact_patch, median of {REPEATS} runs; e_n relative to the quadric at equal resolution")
print(f"{'surface':<22} {f'{low} ms':>9} {f'{high} ms':>9} {'ratio':>7}"
      f" {f'e_n/ref-1 @{low}':>15} {f'e_n/ref-1 @{high}':>16}")
for name, surface in surfaces.items():
    (t_low, p_low), (t_high, p_high) = (median_time(surface, r) for r in RESOLUTIONS)
    e_low = p_low.eccentricity / reference[low].eccentricity - 1
    e_high = p_high.eccentricity / reference[high].eccentricity - 1
    print(f"{name:<22} {1e3 * t_low:9.2f} {1e3 * t_high:9.2f} {t_high / t_low:7.2f}"
          f" {e_low:15.2e} {e_high:16.2e}")
print(f"quadric e_n at {high}: {1e3 * reference[high].eccentricity:.6f} mm, "
      f"area {1e6 * reference[high].area:.4f} mm^2")
