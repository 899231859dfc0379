"""Reproduce the paper's Fig. 10: planned grasps on the five Sec. VII objects, with values.

Objects and targets (Sec. VII):
* the duck: the largest ellipsoid (the paper's body) grasped from two approach directions,
  and the second largest (the head). pybullet's scanned-style duck when pybullet is
  installed, the built-in generated duck otherwise (the script prints which); the
  built-in duck, whose body and head are exact ellipsoids, is always planned as well;
* the seasoning bottle and the sake bottle: their largest ellipsoid;
* the snack bottle and the PET bottle: every ellipsoid and elliptic cylinder (the paper
  names no region), the best grasp of each region type drawn.

Writes figures/fig10_<object>.png (object, target region coloured, fingers in the pressed
pose, contact patches shaded by pressure, values), figures/fig10_candidates.csv and .md
(every evaluated candidate with all quality values, lengths in mm) and
figures/fig10_ranking.md (does the stress-distribution e_n rank grasps differently from
the area-only e_n of ref. [16]?).

Gripper: the paper gives no dimensions. The default 85 mm gripper cannot take the sake
bottle's 90 mm body, and its 60 mm fingers do not reach that body's equator, so this
reproduction widens the opening to 100 mm and lengthens the fingers to 80 mm (palm 130 mm);
everything else is the default (22 x 38 mm pads, 2 mm press depth, mu 0.5).

Paper mode: the paper plans on objects in free space with 24 postures per region, so this
script plans with ``support="none"`` (no table under the objects, grasps from below allowed)
and ``pad_swaps=True`` (each grasp also with the fingers swapped, which softgrasp otherwise
counts once).

Run: .venv/bin/python paper_repro/fig10_results.py
"""

import csv
import importlib.util
import itertools
import os
import sys

import numpy as np

from softgrasp.compare import distinct_grasps, kendall_tau
from softgrasp.gripper import DEFAULT_GRIPPER
from softgrasp.plan_figures import plot_candidates
from softgrasp.planner import PlanSettings, plan
from softgrasp.shapes import GRASPABLE_TYPES

FIGURES = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "figures")
GRIPPER = DEFAULT_GRIPPER.replace(max_opening=0.100, finger_length=0.080, palm_width=0.130)
PAPER = PlanSettings(support="none", pad_swaps=True)  # free space, the paper's 24 postures
MM = 1000.0

# --- 1. Which duck -----------------------------------------------------------------------
HAVE_PYBULLET = importlib.util.find_spec("pybullet_data") is not None
DUCK = "pybullet_duck" if HAVE_PYBULLET else "duck"
print(f"duck mesh: {DUCK} (pybullet {'installed' if HAVE_PYBULLET else 'not installed'})")
OBJECTS = [DUCK] + (["duck"] if DUCK != "duck" else []) + [
    "seasoning_bottle", "sake_bottle", "snack_bottle", "pet_bottle"]


def largest_ellipsoids(segmentation, count):
    """Ids of the ``count`` largest ellipsoid regions (segments are sorted by area)."""
    return [s.id for s in segmentation.segments if s.type == "ellipsoid"][:count]


def graspable(segmentation):
    return [s.id for s in segmentation.segments if s.type in GRASPABLE_TYPES]


# --- 2. Plan every object on its targets --------------------------------------------------
# pybullet's duck is a free-form mesh, not exact quadric patches: at the default threshold
# (RMS 0.5 % of the half-diagonal) its body splits into many regions. At 2 % (~1.3 mm RMS)
# it comes out as the paper's Fig. 9 shows it: a body and a head ellipsoid.
THRESHOLDS = {"pybullet_duck": (1.3e-3) ** 2}  # m², a mean squared distance (1.3 mm RMS)

plans = {}
for name in OBJECTS:
    # Decomposition only, to choose the targets.
    first = plan(name, gripper=GRIPPER, targets=[], threshold=THRESHOLDS.get(name))
    seg = first.segmentation
    if name in ("duck", "pybullet_duck"):
        targets = largest_ellipsoids(seg, 2)
    elif name in ("seasoning_bottle", "sake_bottle"):
        targets = largest_ellipsoids(seg, 1)
    else:
        targets = graspable(seg)
    plans[name] = plan(seg, gripper=GRIPPER, targets=targets, settings=PAPER)
    print(f"{name}: targets {targets}: {plans[name].message}")


# --- 3. Which grasps to draw ---------------------------------------------------------------
def panels_for(name, result):
    """(candidate, title) pairs for the figure of one object."""
    out = []
    ok = distinct_grasps(result.ranked)
    if name in ("duck", "pybullet_duck"):
        first, second = (list(result.targets) + [None, None])[:2]
        on_first = [c for c in ok if c.segment_id == first]
        seen_axes = []
        for c in on_first:  # the best grasp from each of two approach axes
            axis = c.posture.approach_axis
            if axis not in seen_axes:
                seen_axes.append(axis)
                out.append((c, f"largest ellipsoid (region {first}), approach {len(seen_axes)}"))
            if len(seen_axes) == 2:
                break
        on_second = [c for c in ok if c.segment_id == second]
        if on_second:
            out.append((on_second[0], f"second largest ellipsoid (region {second})"))
    elif name in ("seasoning_bottle", "sake_bottle"):
        if ok:
            out.append((ok[0], f"largest ellipsoid (region {result.targets[0]})"))
    else:
        for surface in ("elliptic_cylinder", "ellipsoid"):
            best = [c for c in ok if c.surface == surface]
            if best:
                out.append((best[0], f"best {surface.replace('_', ' ')} grasp"))
    return out


for name, result in plans.items():
    panels = panels_for(name, result)
    path = os.path.join(FIGURES, f"fig10_{name}.png")
    plot_candidates(result, [c for c, _ in panels], path, titles=[t for _, t in panels],
                    suptitle=f"{name} ({result.message})")
    print(f"wrote {path} ({len(panels)} grasps)")


# --- 4. The table of every evaluated candidate --------------------------------------------
COLUMNS = ["object", "region", "surface", "candidate", "rank", "rank_ciocarlie", "approach",
           "closing", "opening_mm", "area1_mm2", "area2_mm2", "en1_mm", "en2_mm",
           "en_ciocarlie1_mm", "en_ciocarlie2_mm", "en_quadric1_mm", "en_quadric2_mm",
           "quadric_model", "epsilon", "epsilon_lower", "epsilon_upper", "epsilon_ciocarlie",
           "epsilon_point", "epsilon_fc", "min_grip_force_N"]


def ciocarlie_ranks(result):
    order = sorted(result.ranked, key=lambda c: (-c.quality.epsilon_ciocarlie.value, c.index))
    return {c.index: r for r, c in enumerate(order, start=1)}


def vec(v):
    return " ".join(f"{x:+.2f}" for x in v)


rows = []
for name, result in plans.items():
    cio = ciocarlie_ranks(result)
    for c in result.ranked:
        q, (k1, k2) = c.quality, c.contacts
        rows.append({
            "object": name, "region": c.segment_id, "surface": c.surface,
            "candidate": c.index, "rank": c.rank, "rank_ciocarlie": cio[c.index],
            "approach": vec(c.approach), "closing": vec(c.closing),
            "opening_mm": f"{c.opening * MM:.2f}",
            "area1_mm2": f"{k1.area * MM**2:.1f}", "area2_mm2": f"{k2.area * MM**2:.1f}",
            "en1_mm": f"{k1.en * MM:.3f}", "en2_mm": f"{k2.en * MM:.3f}",
            "en_ciocarlie1_mm": f"{k1.en_ciocarlie * MM:.3f}",
            "en_ciocarlie2_mm": f"{k2.en_ciocarlie * MM:.3f}",
            "en_quadric1_mm": f"{k1.quadric.en * MM:.3f}",
            "en_quadric2_mm": f"{k2.quadric.en * MM:.3f}",
            "quadric_model": f"{k1.quadric.model}/{k2.quadric.model}",
            "epsilon": f"{q.epsilon.value:.5f}", "epsilon_lower": f"{q.epsilon.lower:.5f}",
            "epsilon_upper": f"{q.epsilon.upper:.5f}",
            "epsilon_ciocarlie": f"{q.epsilon_ciocarlie.value:.5f}",
            "epsilon_point": f"{q.epsilon_point.value:.5f}",
            "epsilon_fc": f"{q.epsilon_fc.value:.5f}",
            "min_grip_force_N": f"{q.min_grip_force.value:.3f}",
        })

with open(os.path.join(FIGURES, "fig10_candidates.csv"), "w", newline="") as fh:
    writer = csv.DictWriter(fh, fieldnames=COLUMNS)
    writer.writeheader()
    writer.writerows(rows)
with open(os.path.join(FIGURES, "fig10_candidates.md"), "w") as fh:
    fh.write("# Fig. 10 reproduction: every evaluated (ok) candidate\n\n"
             "Generated by `paper_repro/fig10_results.py`. Lengths in mm, areas in mm², "
             "forces in N, epsilons dimensionless (L1, torque scale = largest distance from "
             "the centre of mass to the surface). Contacts 1 and 2 are the fingers on the "
             "+closing and -closing sides. `en` is the Winkler patch on the mesh, "
             "`en_ciocarlie` = 8/15 sqrt(area/pi), `en_quadric` the closed form on the fitted "
             "quadric.\n\n")
    fh.write("| " + " | ".join(COLUMNS) + " |\n|" + "---|" * len(COLUMNS) + "\n")
    for row in rows:
        fh.write("| " + " | ".join(str(row[c]) for c in COLUMNS) + " |\n")
print(f"wrote figures/fig10_candidates.csv and .md ({len(rows)} rows)")


# --- 5. Does the stress-distribution e_n change the ranking? ------------------------------
def significant_swaps(a, b, tol=1e-2):
    """Pairs that the two scores order oppositely, each by more than ``tol`` (relative)."""
    return sum(1 for i, j in itertools.combinations(range(len(a)), 2)
               if (a[i] > a[j] * (1 + tol) and b[j] > b[i] * (1 + tol))
               or (a[j] > a[i] * (1 + tol) and b[i] > b[j] * (1 + tol)))


lines = ["# Stress-distribution e_n versus the area-only e_n of ref. [16]", "",
         "Generated by `paper_repro/fig10_results.py`. Distinct grasps only (a grasp and "
         "the same grasp with the fingers swapped count once). Ratio = epsilon / "
         "epsilon_ciocarlie; e_n ratio = e_n / (8/15 sqrt(A/pi)) over both pads.", "",
         "Swapped pairs: pairs ordered oppositely by the two epsilons; 'by > 1 %': "
         "both differences exceed 1 % (the certificate's tolerance), the rest are "
         "near-ties (e.g. a cylinder grasped at +l/4 and at -l/4).", "",
         "| object | distinct ok grasps | best by epsilon | best by epsilon_ciocarlie | "
         "Kendall tau | swapped pairs | by > 1 % | epsilon ratio min-max | "
         "e_n ratio min-max |",
         "|---|---|---|---|---|---|---|---|---|"]
for name, result in plans.items():
    grasps = distinct_grasps(result.ranked)
    if not grasps:
        lines.append(f"| {name} | 0 | - | - | - | - | - | - | - |")
        continue
    eps = [c.quality.epsilon.value for c in grasps]
    cio = [c.quality.epsilon_ciocarlie.value for c in grasps]
    tau, swapped = kendall_tau(eps, cio)
    ratio = np.array(eps) / np.array(cio)
    en_ratio = np.array([k.en / k.en_ciocarlie for c in grasps for k in c.contacts])
    best_cio = grasps[int(np.argmax(cio))].index
    lines.append(f"| {name} | {len(grasps)} | #{grasps[0].index} | #{best_cio} | {tau:.3f} | "
                 f"{swapped} of {len(grasps) * (len(grasps) - 1) // 2} | "
                 f"{significant_swaps(eps, cio)} | "
                 f"{ratio.min():.3f}-{ratio.max():.3f} | "
                 f"{en_ratio.min():.3f}-{en_ratio.max():.3f} |")
with open(os.path.join(FIGURES, "fig10_ranking.md"), "w") as fh:
    fh.write("\n".join(lines) + "\n")
print("\n".join(lines))
sys.exit(0)
