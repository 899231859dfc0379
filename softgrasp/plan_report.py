"""Plain-data (JSON) and figure views of a grasp plan, lengths in the input's units.

The JSON of ``softgrasp plan`` is a contract read by tests outside this repository. Top
level: ``units``, ``quantities`` (the unit of every quantity), ``gripper`` (with
``max_opening``, ``pad_width``, ``pad_height``, ``press_depth``, ``mu`` and the other
fields of :class:`softgrasp.gripper.Gripper`), ``segments`` (exactly as in ``softgrasp
decompose``), ``candidates``. Each candidate has ``rank`` (null unless ``ok``),
``segment_id``, ``surface``, ``status`` (``"ok"``, ``"too_wide"``, ``"too_sharp"``,
``"collision"``, ``"no_contact"``), ``position`` [3], ``approach`` [3], ``closing`` [3],
``opening``, ``contacts`` (always two: finger 1 on the ``+closing`` side, then finger 2;
each with ``point``, ``normal`` (into the object), ``area``, ``semi_axes`` [2] or null,
``en``, ``en_ciocarlie``; the measured fields are null when no patch was computed, and
``point`` is then where the pad would touch the quadric) and ``quality`` (``epsilon``,
``epsilon_bounds`` [2], ``epsilon_ciocarlie``, ``epsilon_point``, ``epsilon_fc``,
``min_grip_force``; all null unless ``ok``). More fields may be added; none of these is
renamed.

The figure follows the paper's Fig. 10: per grasp, the object with the target region
coloured, the two fingers in the pressed pose, the contact patches shaded by pressure,
and the values.
"""

from __future__ import annotations

import math

import numpy as np

from .planner import FC_EDGES, STATUSES, Candidate, PlanResult, initial_pads
from .report import SCHEMA_VERSION, _list, _num, segmentation_to_dict

__all__ = ["candidate_to_dict", "distinct_grasps", "plan_to_dict", "plot_candidates",
           "plot_plan"]

QUALITY_KEYS = ("epsilon", "epsilon_bounds", "epsilon_status", "epsilon_ciocarlie",
                "epsilon_ciocarlie_bounds", "epsilon_ciocarlie_status", "epsilon_point",
                "epsilon_point_status", "epsilon_fc", "min_grip_force",
                "min_grip_force_status")


def _quantities(u: str) -> dict:
    return {
        "length": u,
        "area": f"{u}^2",
        "volume": f"{u}^3",
        "fit_error": f"{u}^2 (mean squared distance)",
        "curvature": f"1/{u}",
        "en": f"{u} (eccentricity: max torsional friction / max tangential friction)",
        "epsilon": "dimensionless: radius of the largest wrench ball per unit total normal "
                   "force (L1), forces in N and torques in N*m divided by torque_scale",
        "force": "N",
        "mass": "kg",
        "density": "kg/m^3",
        "mu": "dimensionless",
        "direction": "unit vector (no unit)",
    }


def _vector(v, k=1.0):
    return None if v is None else _list(np.asarray(v, dtype=float), k)


def _contact_dict(contact, k: float) -> dict:
    q = contact.quadric
    return {
        "point": _vector(contact.point, k),
        "normal": _vector(contact.normal),
        "in_contact": bool(contact.in_contact),
        "area": _num(contact.area * k * k),
        "semi_axes": _vector(contact.semi_axes, k),
        "en": _num(contact.en * k),
        "en_ciocarlie": _num(contact.en_ciocarlie * k),
        "clipped": bool(contact.clipped),
        "slide_offset": _num(contact.patch.slide_offset * k),
        "seen_fraction": None if contact.seen_fraction is None else _num(contact.seen_fraction),
        "quadric": {
            "model": q.model,
            "area": _num(q.area * k * k),
            "semi_axes": _vector(q.semi_axes, k),
            "half_sides": _vector(q.half_sides, k),
            "en": _num(q.en * k),
            "en_ciocarlie": _num(8.0 / 15.0 * math.sqrt(q.area / math.pi) * k),
        },
    }


def _planned_contacts(candidate: Candidate, result: PlanResult, k: float) -> list:
    """The two contacts of a candidate whose patches were never computed."""
    out = []
    for pad in initial_pads(candidate.posture, result.gripper):
        out.append({
            "point": _vector(pad.center, k), "normal": _vector(pad.normal),
            "in_contact": None, "area": None, "semi_axes": None, "en": None,
            "en_ciocarlie": None, "clipped": None, "slide_offset": None, "seen_fraction": None,
            "quadric": None,
        })
    return out


def _quality_dict(quality) -> dict:
    if quality is None:
        return dict.fromkeys(QUALITY_KEYS)
    out = {}
    for key in QUALITY_KEYS:
        value = getattr(quality, key)
        if isinstance(value, str):
            out[key] = value
        elif isinstance(value, tuple):
            out[key] = [_num(v) for v in value]
        else:
            out[key] = _num(value)
    return out


def candidate_to_dict(candidate: Candidate, result: PlanResult) -> dict:
    """One candidate as plain data (lengths in the input's units)."""
    k = 1.0 / result.loaded.scale
    p = candidate.posture
    contacts = ([_contact_dict(c, k) for c in candidate.contacts] if candidate.contacts
                else _planned_contacts(candidate, result, k))
    return {
        "index": candidate.index,
        "rank": candidate.rank,
        "segment_id": candidate.segment_id,
        "surface": candidate.surface,
        "status": candidate.status,
        "reason": candidate.reason,
        "position": _vector(candidate.position, k),
        "approach": _vector(candidate.approach),
        "closing": _vector(candidate.closing),
        "height": _num(p.height * k),
        "opening": _num(candidate.opening * k),
        "curvatures": _list(p.curvatures, 1.0 / k),
        "collision_parts": list(candidate.collision_parts),
        "contacts": contacts,
        "quality": _quality_dict(candidate.quality),
        "flags": list(candidate.flags),
    }


def plan_to_dict(result: PlanResult) -> dict:
    """The JSON document of a plan (see the module docstring)."""
    loaded = result.loaded
    u, s = loaded.units, loaded.scale
    k = 1.0 / s
    segments = segmentation_to_dict(result.segmentation)
    props = result.object
    settings = result.settings
    seam = (0.5 * result.gripper.press_depth if settings.seam_tolerance is None
            else settings.seam_tolerance)
    return {
        "schema_version": SCHEMA_VERSION,
        "units": u,
        "quantities": _quantities(u),
        "source": loaded.source,
        "mesh": loaded.summary(),
        "message": result.message,
        "gripper": result.gripper.to_dict(s),
        "object": {
            "center_of_mass": _vector(props.center_of_mass, k),
            "center_source": props.center_source,
            "volume": _num(props.volume * k**3),
            "mass": _num(props.mass),
            "density": _num(props.density),
            "torque_scale": _num(props.torque_scale * k),
            "torque_scale_definition": "largest distance from the centre of mass to a mesh "
                                       "vertex (GraspIt!'s convention)",
        },
        "evaluation": {
            "gravity": _vector(settings.gravity),
            "epsilon_norm": "L1",
            "epsilon_tol": settings.epsilon_tol,
            "epsilon_iterations": settings.epsilon_iterations,
            "epsilon_fc_edges": FC_EDGES,
            "patch_resolution": settings.resolution,
            "seam_tolerance": _num(seam * k),
            "contact_normal": "pad normal, pointing into the object",
        },
        "threshold": segments["threshold"],
        "segments": segments["segments"],
        "targets": list(result.targets),
        "counts": result.counts(),
        "statuses": list(STATUSES),
        "ranking": [c.index for c in result.ranked],
        "candidates": [candidate_to_dict(c, result) for c in result.candidates],
        "timings_s": {key: round(v, 4) for key, v in result.timings.items()},
    }


# --------------------------------------------------------------------------------------
# Figures
# --------------------------------------------------------------------------------------

_BOX_FACES = np.array([[0, 1, 3, 2], [4, 6, 7, 5], [0, 4, 5, 1], [2, 3, 7, 6], [0, 2, 6, 4],
                       [1, 5, 7, 3]])
_CORNERS = np.array([[x, y, z] for x in (-0.5, 0.5) for y in (-0.5, 0.5) for z in (-0.5, 0.5)])


def _box_quads(extents, transform, k):
    corners = (_CORNERS * extents) @ transform[:3, :3].T + transform[:3, 3]
    return corners[_BOX_FACES] * k


def _patch_points(contact, k):
    patch = contact.patch
    if not patch.in_contact:
        return np.zeros((0, 3)), np.zeros(0)
    xi, eta = np.meshgrid(patch.grid_x, patch.grid_y)
    delta = patch.interpenetration
    mask = delta > 0
    along = patch.slide_offset + patch.depth - delta[mask]
    points = patch.pad.to_world(xi[mask], eta[mask], along)
    return points * k, delta[mask] / patch.depth


def _view_direction(candidate: Candidate) -> np.ndarray:
    """Look along the pads' width (so both pads and the gap between them show), from the
    side nearer to +z, tilted toward the fingertips so the palm does not hide the object."""
    across = candidate.posture.across
    side = across if across[2] >= -1e-9 else -across
    view = side + 0.35 * candidate.approach + np.array([0.0, 0.0, 0.35])
    if np.linalg.norm(view) < 1e-6:
        view = np.array([1.0, -1.0, 0.6])
    return view / np.linalg.norm(view)


def _draw_candidate(ax, result: PlanResult, candidate: Candidate, colors, title):
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    loaded = result.loaded
    k = 1.0 / loaded.scale
    u = loaded.units
    mesh = result.segmentation.mesh
    labels = result.segmentation.face_labels
    cloud = getattr(loaded, "element", "face") == "point"
    # A point cloud is drawn as its points (labels are per point), a mesh as its faces.
    tri = loaded.points[:, None, :] * k if cloud else mesh.vertices[mesh.faces] * k
    face_colors = np.tile([0.82, 0.82, 0.8, 1.0], (len(tri), 1))
    face_colors[labels == candidate.segment_id] = colors
    view = _view_direction(candidate)
    light = view + np.array([0.2, 0.0, 0.6])
    light /= np.linalg.norm(light)
    normals = loaded.normals if cloud else mesh.face_normals
    shade = 0.45 + 0.55 * np.clip(normals @ light, 0, 1)
    face_colors[:, :3] *= shade[:, None]
    polys = [] if cloud else list(tri)
    poly_colors = [] if cloud else list(face_colors)
    if cloud:
        step = max(1, len(tri) // 8000)
        ax.scatter(*tri[::step, 0].T, c=face_colors[::step], s=1.5, depthshade=False)
    for name, extents, transform in candidate.boxes:
        color = (0.95, 0.55, 0.1, 0.55) if name.startswith("pad") else (0.35, 0.4, 0.5, 0.35)
        for quad in _box_quads(extents, transform, k):
            polys.append(quad)
            poly_colors.append(color)
    # Patches are drawn last and on top: they lie under the (translucent) pads.
    ax.computed_zorder = False
    # Limits are set explicitly below; matplotlib's autoscale of 3-D collections can
    # overflow on data it has kept from earlier axes (seen in fig10_results.py).
    ax.add_collection3d(
        Poly3DCollection(polys, facecolors=poly_colors, edgecolors="none"), autolim=False
    )
    for contact in candidate.contacts:
        points, pressure = _patch_points(contact, k)
        if len(points):
            step = max(1, len(points) // 1500)
            ax.scatter(*points[::step].T, c=pressure[::step], cmap="inferno", vmin=0, vmax=1,
                       s=3, depthshade=False, zorder=10)
    lo, hi = tri.reshape(-1, 3).min(axis=0), tri.reshape(-1, 3).max(axis=0)
    centre, half = (lo + hi) / 2, 0.62 * (hi - lo).max()
    for setter, c in zip((ax.set_xlim, ax.set_ylim, ax.set_zlim), centre, strict=True):
        setter(c - half, c + half)
    ax.set_box_aspect((1, 1, 1))
    ax.view_init(elev=math.degrees(math.asin(np.clip(view[2], -1, 1))),
                 azim=math.degrees(math.atan2(view[1], view[0])))
    ax.set_axis_off()
    lines = [title, f"#{candidate.index} {candidate.surface.replace('_', ' ')} "
             f"(region {candidate.segment_id}), {candidate.status}"
             + (f", rank {candidate.rank}" if candidate.rank else "")]
    q = candidate.quality
    if q is not None:
        lines.append(f"epsilon {q.epsilon:.4f}  ciocarlie {q.epsilon_ciocarlie:.4f}")
        lines.append(f"fc {q.epsilon_fc:.4f}  point {q.epsilon_point:.3f}  "
                     f"F_min {q.min_grip_force:.2f} N")
    for i, contact in enumerate(candidate.contacts, start=1):
        if contact.in_contact:
            lines.append(f"pad {i}: A {contact.area * k * k:.1f} {u}²  "
                         f"e_n {contact.en * k:.2f} {u} (8/15√(A/π) "
                         f"{contact.en_ciocarlie * k:.2f})")
    ax.set_title("\n".join(lines), fontsize=7.5, loc="left")


def plot_candidates(result: PlanResult, candidates, path: str, titles=None,
                    suptitle: str | None = None, columns: int | None = None) -> None:
    """Draw grasps side by side like the paper's Fig. 10 and save the figure.

    Parameters
    ----------
    result : PlanResult
    candidates : sequence of Candidate
        Drawn in order; an empty sequence draws the object alone with a note.
    path : str
        Output file (PNG, PDF, SVG by suffix).
    titles : sequence of str, optional
        A first title line per panel.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from .viz import segment_colors

    candidates = list(candidates)
    n = max(1, len(candidates))
    columns = columns or min(n, 3)
    rows = math.ceil(n / columns)
    fig = plt.figure(figsize=(4.2 * columns, 4.6 * rows))
    colors = segment_colors(result.segmentation)
    for i in range(n):
        ax = fig.add_subplot(rows, columns, i + 1, projection="3d")
        if candidates:
            c = candidates[i]
            title = titles[i] if titles else f"candidate {c.index}"
            _draw_candidate(ax, result, c, colors[c.segment_id], title)
        else:
            ax.set_axis_off()
            ax.set_title(f"{result.loaded.source}: no grasp passed\n{result.message}",
                         fontsize=8, loc="left", wrap=True)
    if suptitle:
        fig.suptitle(suptitle, fontsize=10, y=0.995)
    fig.tight_layout(rect=(0, 0, 1, 0.96 if suptitle else 1))
    fig.savefig(path, dpi=130)
    plt.close(fig)


def distinct_grasps(candidates) -> list:
    """Drop candidates that repeat an earlier one with the closing direction reversed.

    Turning the closing direction by 180 degrees only swaps the two (identical) fingers:
    the same physical grasp, with the same quality.
    """
    seen, out = set(), []
    for c in candidates:
        key = (c.posture.geometry_key, tuple(np.round(c.approach, 9)))
        if key not in seen:
            seen.add(key)
            out.append(c)
    return out


def plot_plan(result: PlanResult, path: str, top: int = 3) -> None:
    """The ``top`` best distinct grasps of a plan (or a note that none passed)."""
    best = distinct_grasps(result.ranked)[:top]
    titles = [f"rank {c.rank}" for c in best]
    plot_candidates(result, best, path, titles=titles,
                    suptitle=f"{result.loaded.source}: {result.message}")
