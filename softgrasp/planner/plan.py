"""The grasp planner: candidates on quadric regions, filtered, evaluated and ranked.

Pipeline (paper Sec. III): decompose the surface into quadric regions; take the ellipsoids
and elliptic cylinders; generate 24 postures on each (:mod:`softgrasp.postures`); give
every posture a status and evaluate those that pass (:mod:`softgrasp.planner.stages`);
rank them by ``epsilon``. Everything inside is in SI units (m, N, N·m);
:mod:`softgrasp.plan_json` writes lengths in the input's units.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Iterable, Sequence
from typing import Any

import numpy as np

from ..gripper import DEFAULT_GRIPPER, Gripper
from ..postures import drop_repeats, generate_postures, plane_faces, plane_pair_postures
from ..segmentation import (
    Segment,
    Segmentation,
    decompose,
    hierarchy_segments,
    orient_round_axes,
)
from ..shapes import GRASPABLE_TYPES, PLANE_TYPE
from ..surface import Surface, load_surface, object_radius
from ..units import UNITS_TO_METRES
from .results import STATUSES, PlanResult
from .settings import PlanSettings
from .stages import Evaluation, evaluate, rank
from .support import lift_postures

__all__ = ["PLANNED_TYPES", "REPEAT_DISTANCE", "all_postures", "plan", "select_targets"]

PLANNED_TYPES = (*GRASPABLE_TYPES, PLANE_TYPE)
"""Region types postures are generated on (planes in pairs)."""
REPEAT_DISTANCE = 0.1
"""Postures whose centres are closer than this fraction of the pad width (and agree in
direction) are the same grasp."""


def select_targets(segments: Sequence[Segment], targets: Iterable[int] | None = None) -> list:
    """The regions to plan on: every ellipsoid, elliptic cylinder and plane (planes grasped
    in pairs), or the ids given."""
    if targets is None:
        return [s for s in segments if s.type in GRASPABLE_TYPES or s.type == PLANE_TYPE]
    ids = []
    for t in targets:
        if isinstance(t, bool) or not isinstance(t, int | np.integer) or not (
                0 <= t < len(segments)):
            raise ValueError(f"targets: {t!r} is not a region id (0..{len(segments) - 1})")
        ids.append(int(t))
    return [segments[i] for i in dict.fromkeys(ids)]


def _gripper(gripper: Gripper | None, mu: float | None, depth: float | None) -> Gripper:
    gripper = gripper or DEFAULT_GRIPPER
    if not isinstance(gripper, Gripper):
        raise ValueError(f"gripper: must be a softgrasp.gripper.Gripper, got {gripper!r}")
    changes = {}
    if mu is not None:
        changes["mu"] = mu
    if depth is not None:
        changes["press_depth"] = depth
    return gripper.replace(**changes) if changes else gripper


def all_postures(surface: Surface, segments: Sequence[Segment], chosen: Sequence[Segment],
                 gripper: Gripper, settings: PlanSettings) -> tuple[list, tuple]:
    """The postures on the chosen quadric regions and on every plane pair with a chosen
    plane; and the ids of the regions they are on."""
    quadric_postures = generate_postures(chosen, settings.pad_swaps)
    normals = surface.element_normals()
    faces = plane_faces(segments, lambda s: surface.element_points(s.elements),
                        lambda s: normals[s.elements].mean(axis=0))
    chosen_ids = {s.id for s in chosen}
    pairs = [p for p in plane_pair_postures(faces, gripper.max_opening, gripper.pad_width,
                                            gripper.pad_height)
             if p.segment_id in chosen_ids or p.partner_id in chosen_ids]
    postures = drop_repeats(quadric_postures + pairs, REPEAT_DISTANCE * gripper.pad_width,
                            pad_swaps=settings.pad_swaps)
    ids = [s.id for s in chosen if s.type in GRASPABLE_TYPES]
    ids += [i for p in pairs for i in (p.segment_id, p.partner_id)]
    used = {p.segment_id for p in postures} | {p.partner_id for p in postures}
    return postures, tuple(i for i in dict.fromkeys(ids) if i in used)


def with_hierarchy(segmentation: Segmentation, levels: int) -> Segmentation:
    """The segmentation with the plannable regions of ``levels - 1`` coarser cuts of its
    merge tree appended (:func:`softgrasp.segmentation.hierarchy_segments`)."""
    extra = hierarchy_segments(segmentation, levels, PLANNED_TYPES)
    return dataclasses.replace(segmentation, segments=list(segmentation.segments) + extra)


def _nothing_to_plan(segments: Sequence[Segment], targeted: bool) -> str:
    kinds = sorted({s.type for s in segments})
    return (f"no graspable region: the decomposition found {len(segments)} regions "
            f"({', '.join(kinds)}) but no ellipsoid, elliptic cylinder or pair of opposite "
            f"flat faces within the gripper's opening"
            + (" among the targets" if targeted else "") + "; nothing to plan")


def size_warnings(surface: Surface, gripper: Gripper) -> tuple:
    """A warning when the object's size is implausible for its units and the gripper:
    under a millimetre or over ten metres across (a file in metres read as millimetres,
    or the other way round)."""
    _, radius = object_radius(surface.points)
    across = 2.0 * radius
    if across < 1e-3 or across > 10.0:
        better = min(UNITS_TO_METRES, key=lambda u: abs(math.log10(
            across / surface.scale * UNITS_TO_METRES[u] / 0.1)))
        return (f"the object is {across * 1e3:.3g} mm across for a gripper that opens "
                f"{gripper.max_opening * 1e3:.3g} mm: are its units {surface.units!r}? "
                f"(did you mean --units {better}?)",)
    return ()


def _summary(candidates, n_targets: int) -> str:
    counts = {s: sum(c.status == s for c in candidates) for s in STATUSES}
    message = (f"{len(candidates)} candidates on {n_targets} regions: "
               + ", ".join(f"{n} {s}" for s, n in counts.items() if n))
    if not any(c.status == "ok" for c in candidates):
        message += "; no candidate passed"
    unseen = sum("unseen_contact" in c.flags for c in candidates if c.status == "ok")
    if unseen:
        message += f"; {unseen} ok candidates touch mostly unseen surface (flagged)"
    return message


def plan(
    source: Any,
    units: str | None = None,
    gripper: Gripper | None = None,
    mu: float | None = None,
    depth: float | None = None,
    threshold: float | None = None,
    targets: Iterable[int] | None = None,
    settings: PlanSettings | None = None,
    progress: bool = False,
) -> PlanResult:
    """Plan grasps of a parallel soft-pad gripper on a surface (paper Sec. III-VII).

    Parameters
    ----------
    source : Segmentation, Surface, path, built-in object name, trimesh.Trimesh or points
        A Segmentation is used as it is (no new decomposition); anything else goes
        through :func:`softgrasp.surface.load_surface`.
    units : {'m', 'cm', 'mm'}, optional
        Units of the input (default: m for files and meshes, mm for built-in objects).
    gripper : Gripper, optional
        Default :data:`softgrasp.gripper.DEFAULT_GRIPPER`.
    mu : float, optional
        Friction coefficient; overrides ``gripper.mu``.
    depth : float, optional
        Press depth, m; overrides ``gripper.press_depth``.
    threshold : float, optional
        Decomposition threshold (mean squared distance, m²); see
        :func:`softgrasp.segmentation.decompose`.
    targets : sequence of int, optional
        Region ids to plan on; default every ellipsoid and elliptic cylinder. Ids of other
        types are ignored (they have no postures).
    settings : PlanSettings, optional
    progress : bool
        Show progress bars (decomposition and evaluation).

    Returns
    -------
    PlanResult
        Candidates (all statuses) and the ranked ``ok`` ones. A surface without graspable
        regions gives no candidates and a message saying so; that is not an error.
    """
    start = time.perf_counter()
    if isinstance(source, Segmentation):
        segmentation = source
    else:
        segmentation = decompose(load_surface(source, units), threshold=threshold,
                                 progress=progress)
    timings = {"decompose": time.perf_counter() - start}
    gripper = _gripper(gripper, mu, depth)
    settings = settings or PlanSettings()
    surface = segmentation.surface
    if targets is None and segmentation.settings.threshold is None:
        segmentation = with_hierarchy(segmentation, settings.levels)
    segmentation = orient_round_axes(segmentation, settings.gravity)
    segments = segmentation.segments
    chosen = select_targets(segments, targets)
    postures, target_ids = all_postures(surface, segments, chosen, gripper, settings)

    support = settings.support_plane(surface.points)
    t0 = time.perf_counter()
    props = surface.mass_properties(settings.density, settings.bodies, settings.mass,
                                    settings.center_of_mass)
    timings["mass_properties"] = time.perf_counter() - t0
    if not postures:
        timings["total"] = time.perf_counter() - start
        return PlanResult(segmentation, gripper, settings, props, [], [], target_ids,
                          _nothing_to_plan(segments, targets is not None), timings, support,
                          size_warnings(surface, gripper) + props.notes)

    postures = lift_postures(postures, gripper, support, settings.support_clearance)
    ev = Evaluation(surface, segments, gripper, settings, props, support)
    candidates, ranked = rank(evaluate(ev, postures, progress))
    timings.update(ev.timings)
    timings["total"] = time.perf_counter() - start
    return PlanResult(segmentation, gripper, settings, props, candidates, ranked, target_ids,
                      _summary(candidates, len(target_ids)), timings, support,
                      size_warnings(surface, gripper) + props.notes)
