"""Beyond Winkler: a linear-elastic finite-element pad against the paper's Winkler e_n.

The paper (and softgrasp.contact) models the pad as a Winkler foundation: the pressure at
each point is proportional to the local interpenetration, independent of its neighbours.
A real pad is an elastic layer of thickness h and Poisson's ratio nu bonded to the finger.
Here the layer is solved by finite elements (softgrasp.contact.elastic_pad: 27-node
hexahedra of scikit-fem, frictionless unilateral contact on the front-face nodes, the back
face bonded, the sides free), pressed the paper's 2 mm into the surfaces the paper grasps,
and its e_n (the same definition: int p |r - c| dA / int p dA about the centre of pressure)
compared with the Winkler e_n of the same gap:

* the ellipsoid with semi-axes 40/30/50 mm, pressed along each axis (the longer of the
  two others along the pad's 38 mm height);
* an elliptic cylinder with cross-section semi-axes 40 x 30 mm pressed on its 30 mm axis,
  the generatrix along the pad's 22 mm width (the strip spans the width);
* a sphere of radius 20 mm (about the pad's width);
* a flat face larger than the pad (the whole pad in contact).

Pad: the Fig. 10 / default 22 x 38 mm. Thickness h from 0.25 to 20 mm, nu in {0, 0.2,
0.3, 0.4, 0.45, 0.49}. e_n does not depend on Young's modulus (linear elasticity; 1 MPa is
used for the pressures shown). The ratio reported is FEM e_n over the Winkler e_n on the
same nodes and weights (so quadrature errors cancel); the Winkler e_n of
softgrasp.contact.contact_patch on the exact quadric is in the table too, with their ratio.
A convergence check repeats the thinnest and thickest pads with half the element size.

Writes into --out:
  fem_pad_study.csv              one row per surface, h and nu
  fem_pad_study_limits.csv       per surface and nu: the thickest h within 5 % (and 2 %)
  fem_pad_study_convergence.csv  e_n at the element size and at half of it
  fem_pad_study_map.png          FEM / Winkler e_n over (h, nu), one panel per surface
  fem_pad_study_profiles.png     pressure profiles, FEM against Winkler

Run from the repository root:
  .venv/bin/python experiments/fem_pad_study.py            (about 5 min; out/fem_pad_study/)
  .venv/bin/python experiments/fem_pad_study.py --quick    (a few seconds: CI-sized)
  .venv/bin/python experiments/fem_pad_study.py --out figures --force   (the repository's)
Needs the optional extra: pip install -e '.[fem]' (scikit-fem).
"""

# ruff: noqa: E402  (the command line is parsed before the numerical imports)
import argparse
import os

# --- 0. Command line (parsed before the numerical imports, so --help answers at once) ----
parser = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
parser.add_argument("--out", metavar="DIR", default=os.path.join("out", "fem_pad_study"),
                    help="folder for the outputs, created if missing (default: %(default)s "
                         "under the current folder; the repository's copies: --out figures)")
parser.add_argument("--force", action="store_true", help="overwrite outputs that exist")
parser.add_argument("--quick", action="store_true",
                    help="a CI-sized run: 2 surfaces, 2 thicknesses, 2 Poisson's ratios, "
                         "3 mm elements (seconds; the numbers are coarse)")
parser.add_argument("--element-size", type=float, default=None, metavar="MM",
                    help="element side across the pad in mm (default: 1.5, or 3 with --quick)")
parser.add_argument("--depth", type=float, default=2.0, metavar="MM",
                    help="press depth in mm (default: %(default)s, the paper's)")
args = parser.parse_args()
if args.element_size is not None and not args.element_size > 0:
    parser.error(f"--element-size must be a positive number of mm, got {args.element_size}")
if not args.depth > 0:
    parser.error(f"--depth must be a positive number of mm, got {args.depth}")

# Every output checked before any work (and before the slow imports).
from softgrasp.outputs import atomic_output, atomic_write, check_outputs

os.makedirs(args.out, exist_ok=True)
TABLE = os.path.join(args.out, "fem_pad_study.csv")
LIMITS = os.path.join(args.out, "fem_pad_study_limits.csv")
CONVERGENCE = os.path.join(args.out, "fem_pad_study_convergence.csv")
MAP = os.path.join(args.out, "fem_pad_study_map.png")
PROFILES = os.path.join(args.out, "fem_pad_study_profiles.png")
try:
    check_outputs([(TABLE, ()), (LIMITS, ()), (CONVERGENCE, ()), (MAP, (".png",)),
                   (PROFILES, (".png",))], args.force)
except ValueError as error:
    parser.error(str(error))

import csv
import math
import time

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from softgrasp.contact import Pad, contact_patch
from softgrasp.contact.elastic_pad import constrained_modulus, pad_compliance

MM = 1e3
DEPTH = args.depth / MM  # m
PAD_WIDTH, PAD_HEIGHT = 0.022, 0.038  # m, the default pad (Fig. 10 gripper)
YOUNG = 1.0e6  # Pa; e_n does not depend on it, the pressures shown do
TOLERANCE = 0.05  # the question: within 5 % of the Winkler e_n
if args.quick:
    ELEMENT = (args.element_size or 3.0) / MM
    THICKNESSES = [0.5e-3, 4e-3]
    POISSONS = [0.0, 0.45]
    SURFACES_USED = ("sphere R20", "flat face")
else:
    ELEMENT = (args.element_size or 1.5) / MM
    THICKNESSES = [h / MM for h in (0.25, 0.5, 1, 1.5, 2, 3, 4, 6, 8, 12, 16, 20)]
    POISSONS = [0.0, 0.2, 0.3, 0.4, 0.45, 0.49]
    SURFACES_USED = None  # all


# --- 1. The surfaces, as gaps over the pad and as quadrics for softgrasp.contact ---------
# Pad coordinates: x along the 22 mm width, y along the 38 mm height, z the press
# direction; each object touches the pad plane z = 0 at the origin.
def ellipsoid(semi_x, semi_y, semi_z):
    """Gap (m) to the ellipsoid's near side and its quadric coefficients."""
    def gap(x, y):
        inside = 1.0 - (x / semi_x) ** 2 - (y / semi_y) ** 2
        return np.where(inside > 0, semi_z * (1 - np.sqrt(np.clip(inside, 0, None))), np.inf)
    return gap, [semi_x**-2, semi_y**-2, semi_z**-2, 0, 0, 0, 0, 0, -2 / semi_z, 0]


def cylinder_along_x(semi_y, semi_z):
    """Gap (m) to an elliptic cylinder whose generatrix runs along x, and its quadric."""
    def gap(x, y):
        inside = 1.0 - (y / semi_y) ** 2 + 0 * x
        return np.where(inside > 0, semi_z * (1 - np.sqrt(np.clip(inside, 0, None))), np.inf)
    return gap, [0, semi_y**-2, semi_z**-2, 0, 0, 0, 0, 0, -2 / semi_z, 0]


def flat_face():
    return (lambda x, y: np.zeros_like(x)), [0, 0, 0, 0, 0, 0, 0, 0, -1.0, 0]


SURFACES = {  # name: (gap, quadric coefficients)
    "ellipsoid on 40 mm axis": ellipsoid(0.030, 0.050, 0.040),
    "ellipsoid on 30 mm axis": ellipsoid(0.040, 0.050, 0.030),
    "ellipsoid on 50 mm axis": ellipsoid(0.030, 0.040, 0.050),
    "elliptic cylinder 40x30": cylinder_along_x(0.040, 0.030),
    "sphere R20": ellipsoid(0.020, 0.020, 0.020),
    "flat face": flat_face(),
}
if SURFACES_USED:
    SURFACES = {name: SURFACES[name] for name in SURFACES_USED}

# The paper's model, computed by the project's own code on the exact quadric.
PAD = Pad(center=[0, 0, 0], normal=[0, 0, 1], width_axis=[1, 0, 0], width=PAD_WIDTH,
          height=PAD_HEIGHT)
WINKLER = {name: contact_patch(quadric, PAD, DEPTH) for name, (_, quadric) in SURFACES.items()}
for name, patch in WINKLER.items():
    print(f"Winkler {name:26s} e_n {patch.eccentricity * MM:6.3f} mm, area "
          f"{patch.area * MM**2:6.1f} mm^2, patch semi-axes "
          f"{patch.semi_axes[0] * MM:5.2f} x {patch.semi_axes[1] * MM:5.2f} mm"
          f"{', clipped by the pad' if patch.clipped else ''}")


# --- 2. The sweep: one pad model per (h, nu), pressed against every surface --------------
def press_all(pad, element_size):
    """One row per surface for the pad model ``pad``."""
    rows, contacts = [], {}
    for name, (gap, _) in SURFACES.items():
        contact = pad.press(gap, DEPTH, YOUNG)
        winkler = WINKLER[name]
        stiffness = YOUNG / pad.thickness  # the thin-layer Winkler modulus for nu = 0
        rows.append({
            "surface": name, "h_mm": pad.thickness * MM, "nu": pad.poisson,
            "element_mm": element_size * MM, "depth_mm": DEPTH * MM,
            "nominal_strain": DEPTH / pad.thickness,
            "en_fem_mm": contact.eccentricity * MM,
            "en_winkler_nodes_mm": contact.winkler_eccentricity * MM,
            "en_winkler_softgrasp_mm": winkler.eccentricity * MM,
            "ratio": contact.eccentricity / contact.winkler_eccentricity,
            "ratio_softgrasp": contact.eccentricity / winkler.eccentricity,
            "quadrature_control": contact.winkler_eccentricity / winkler.eccentricity,
            "force_over_E_h_winkler": contact.force / (stiffness * contact.winkler_load),
            "force_over_M_h_winkler": contact.force / (
                constrained_modulus(YOUNG, pad.poisson) / pad.thickness
                * contact.winkler_load),
            "area_fem_mm2": contact.area * MM**2,
            "area_winkler_nodes_mm2": float(np.sum(contact.weights[contact.interpenetration > 0]))
            * MM**2,
            "h_over_patch": pad.thickness / math.sqrt(winkler.area / math.pi),
            "force_N": contact.force, "iterations": contact.iterations,
            "method": contact.method, "converged": contact.converged,
        })
        contacts[name] = contact
    return rows, contacts


started = time.perf_counter()
rows, kept = [], {}
for poisson in POISSONS:
    for thickness in THICKNESSES:
        tic = time.perf_counter()
        pad = pad_compliance(PAD_WIDTH, PAD_HEIGHT, thickness, poisson, element_size=ELEMENT)
        new, contacts = press_all(pad, ELEMENT)
        rows += new
        kept.update({(name, thickness, poisson): c for name, c in contacts.items()})
        worst = max(new, key=lambda r: abs(r["ratio"] - 1))
        print(f"nu {poisson:4.2f} h {thickness * MM:5.2f} mm: {pad.dofs:6d} unknowns, "
              f"{time.perf_counter() - tic:5.1f} s; worst FEM/Winkler e_n {worst['ratio']:.4f}"
              f" ({worst['surface']})", flush=True)

print(f"sweep: {len(rows)} cases in {time.perf_counter() - started:.0f} s")

# --- 3. Convergence: the extreme pads again with half the element size -------------------
checks = []
extremes = [(nu, h) for nu in (POISSONS[0], POISSONS[-1]) for h in (THICKNESSES[0],
                                                                     THICKNESSES[-1])]
for poisson, thickness in (extremes[1:3] if args.quick else extremes):
    fine = pad_compliance(PAD_WIDTH, PAD_HEIGHT, thickness, poisson,
                          element_size=ELEMENT / 2)
    for row in press_all(fine, ELEMENT / 2)[0]:
        coarse = next(r for r in rows if r["surface"] == row["surface"]
                      and r["h_mm"] == row["h_mm"] and r["nu"] == row["nu"])
        checks.append({
            "surface": row["surface"], "h_mm": row["h_mm"], "nu": row["nu"],
            "element_mm": coarse["element_mm"], "half_element_mm": row["element_mm"],
            "en_fem_mm": coarse["en_fem_mm"], "en_fem_half_mm": row["en_fem_mm"],
            "en_change": row["en_fem_mm"] / coarse["en_fem_mm"] - 1,
            "ratio": coarse["ratio"], "ratio_half": row["ratio"],
            "ratio_change": row["ratio"] / coarse["ratio"] - 1,
        })
worst_change = max(abs(c["en_change"]) for c in checks)
print(f"convergence: halving the elements changes e_n by at most {100 * worst_change:.2f} %"
      f" and the ratio by at most {100 * max(abs(c['ratio_change']) for c in checks):.2f} %")


# --- 4. Limits: the thickest pad within 5 % (and 2 %) of the Winkler e_n -----------------
def thickest_within(surface, poisson, tolerance):
    """The largest h (mm, log-interpolated between grid points) up to which every thinner
    grid pad is within ``tolerance``; inf if all are, 0 if not even the thinnest is."""
    series = sorted((r["h_mm"], r["ratio"]) for r in rows
                    if r["surface"] == surface and r["nu"] == poisson)
    previous = None
    for h, ratio in series:
        error = abs(ratio - 1)
        if error > tolerance:
            if previous is None:
                return 0.0
            h0, e0 = previous
            share = (tolerance - e0) / (error - e0)
            return math.exp(math.log(h0) + share * (math.log(h) - math.log(h0)))
        previous = (h, error)
    return math.inf


limits = [{"surface": s, "nu": nu,
           "h_max_mm_5pct": thickest_within(s, nu, TOLERANCE),
           "h_max_mm_2pct": thickest_within(s, nu, 0.02),
           "ratio_thinnest": min((r for r in rows if r["surface"] == s and r["nu"] == nu),
                                 key=lambda r: r["h_mm"])["ratio"],
           "ratio_thickest": max((r for r in rows if r["surface"] == s and r["nu"] == nu),
                                 key=lambda r: r["h_mm"])["ratio"]}
          for s in SURFACES for nu in POISSONS]


def write_csv(path, table):
    def write(handle):
        writer = csv.DictWriter(handle, fieldnames=list(table[0]))
        writer.writeheader()
        for row in table:
            writer.writerow({k: f"{v:.6g}" if isinstance(v, float) else v
                             for k, v in row.items()})
    atomic_write(path, write)


write_csv(TABLE, rows)
write_csv(LIMITS, limits)
write_csv(CONVERGENCE, checks)
print(f"\n{'surface':26s} " + " ".join(f"nu={nu:<5g}" for nu in POISSONS)
      + "   (thickest h in mm within 5 %)")
for surface in SURFACES:
    cells = [next(x for x in limits if x["surface"] == surface and x["nu"] == nu)
             ["h_max_mm_5pct"] for nu in POISSONS]
    print(f"{surface:26s} " + " ".join(f"{c:8.2f}" if math.isfinite(c) else "     all"
                                       for c in cells))

# --- 5. Figures ----------------------------------------------------------------------------
# The map: one cell per (h, nu) with its ratio written in it; cells beyond 5 % in bold,
# the 5 % boundary drawn through the cell centres.
columns = min(3, len(SURFACES))
lines = math.ceil(len(SURFACES) / columns)
fig, axes = plt.subplots(lines, columns, figsize=(5.6 * columns, 3.2 * lines + 0.6),
                         squeeze=False, layout="constrained")
h_mm = [h * MM for h in THICKNESSES]
for axis, surface in zip(axes.ravel(), SURFACES, strict=False):
    grid = np.array([[next(r["ratio"] for r in rows if r["surface"] == surface
                           and r["nu"] == nu and r["h_mm"] == h) for h in h_mm]
                     for nu in POISSONS])
    image = axis.pcolormesh(np.arange(len(h_mm) + 1), np.arange(len(POISSONS) + 1), grid,
                            cmap="RdBu_r", vmin=0.8, vmax=1.2)
    for (row, column), value in np.ndenumerate(grid):
        axis.text(column + 0.5, row + 0.5, f"{value:.3f}", ha="center", va="center",
                  fontsize=5.5,
                  fontweight="bold" if abs(value - 1) > TOLERANCE else "normal")
    if len(h_mm) > 1 and len(POISSONS) > 1:
        axis.contour(np.arange(len(h_mm)) + 0.5, np.arange(len(POISSONS)) + 0.5, grid,
                     levels=[1 - TOLERANCE, 1 + TOLERANCE], colors="k", linewidths=1.4)
    press = np.interp(math.log(DEPTH * MM), np.log(h_mm), np.arange(len(h_mm)) + 0.5)
    axis.axvline(press, color="0.3", lw=0.9, ls="--")
    axis.set_xticks(np.arange(len(h_mm)) + 0.5, [f"{h:g}" for h in h_mm], fontsize=7)
    axis.set_yticks(np.arange(len(POISSONS)) + 0.5, [f"{nu:g}" for nu in POISSONS], fontsize=7)
    axis.set_title(surface, fontsize=10)
    axis.set_xlabel("pad thickness h (mm)", fontsize=8)
    axis.set_ylabel("Poisson's ratio", fontsize=8)
for axis in axes.ravel()[len(SURFACES):]:
    axis.set_visible(False)
fig.colorbar(image, ax=axes, shrink=0.8, label="FEM e_n / Winkler e_n")
fig.suptitle(f"Elastic pad {PAD_WIDTH * MM:g} x {PAD_HEIGHT * MM:g} mm pressed "
             f"{DEPTH * MM:g} mm: FEM e_n over Winkler e_n (bold and outside the black line: "
             f"off by more than {100 * TOLERANCE:g} %; dashed: h = press depth)", fontsize=10)
with atomic_output(MAP) as tmp:
    fig.savefig(tmp, dpi=130)
plt.close(fig)

# Profiles: FEM pressure divided by its effective Winkler stiffness (force / int delta dA),
# so that it compares with the interpenetration the Winkler pressure is proportional to.
profile_surfaces = [s for s in ("sphere R20", "elliptic cylinder 40x30", "flat face")
                    if s in SURFACES]
profile_poissons = sorted({POISSONS[len(POISSONS) // 2], POISSONS[-1]})
shown = sorted({THICKNESSES[0], THICKNESSES[len(THICKNESSES) // 3],
                THICKNESSES[2 * len(THICKNESSES) // 3], THICKNESSES[-1]})
fig, axes = plt.subplots(len(profile_poissons), len(profile_surfaces),
                         figsize=(4.6 * len(profile_surfaces), 3.4 * len(profile_poissons)),
                         squeeze=False)
for row_axes, poisson in zip(axes, profile_poissons, strict=True):
    for axis, surface in zip(row_axes, profile_surfaces, strict=True):
        along_x = surface == "sphere R20"  # the cylinder and the pad vary along y
        for thickness in shown:
            c = kept[(surface, thickness, poisson)]
            stiffness = c.force / c.winkler_load
            middle = (c.pressure[len(c.y) // 2, :] if along_x else c.pressure[:, len(c.x) // 2])
            axis.plot((c.x if along_x else c.y) * MM, middle / stiffness * MM,
                      label=f"h = {thickness * MM:g} mm")
        winkler = (c.interpenetration[len(c.y) // 2, :] if along_x
                   else c.interpenetration[:, len(c.x) // 2])
        axis.plot((c.x if along_x else c.y) * MM, winkler * MM, "k--", label="Winkler")
        axis.set(title=f"{surface}, nu = {poisson:g}", xlabel=f"{'x' if along_x else 'y'} (mm)",
                 ylabel="p / k_eff (mm)")
        axis.title.set_fontsize(10)
        axis.grid(alpha=0.3)
        axis.legend(fontsize=7)
fig.suptitle("Pressure on the pad's centre line over each pad's stiffness k_eff = F / int "
             "delta dA\n(the same force as the Winkler interpenetration, dashed)", fontsize=10)
fig.tight_layout()
with atomic_output(PROFILES) as tmp:
    fig.savefig(tmp, dpi=130)
plt.close(fig)
print(f"wrote {TABLE}, {LIMITS}, {CONVERGENCE}, {MAP} and {PROFILES} "
      f"({time.perf_counter() - started:.0f} s)")
