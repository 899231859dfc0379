"""The planner's stages, in pipeline order, as plain functions.

postures (:mod:`softgrasp.postures`) → :func:`geometric_filter` → :func:`place_pads` →
:func:`collide` → :func:`score` → :func:`rank`. Postures that put both pads on the same
patches (the same region, axes and height; only the approach sign or the closing sign
differs) are evaluated as one group: the pads are placed once, the collision test runs
once per approach sign and the quality once per group.

Statuses, tested in this order (the first that applies):

``"too_wide"``
    The pads, slid from the quadric onto the real surface, touch it further apart than
    ``gripper.max_opening`` (the quadric's own width does not decide: a fitted ellipsoid
    can be far wider than the object it fits).
``"too_sharp"``
    A principal curvature of the quadric at the contact exceeds
    ``1 / gripper.min_contact_radius``.
``"no_contact"``
    A pad, placed on the quadric and moved along its normal, meets no surface.
``"collision"``
    A pad, finger or the palm overlaps an element other than the pads' pressed patches
    (:mod:`softgrasp.planner.collide`), tested on the real surface in the pressed pose.
``"ok"``
    Evaluated and ranked.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from ..gripper import Gripper, gripper_boxes
from ..postures import Posture
from ..surface import Collider, ObjectProperties, Surface
from .collide import CollisionReport, check_gripper
from .pads import (
    CROP_FACES,
    FaceBounds,
    initial_pads,
    planned_contacts,
    surface_contact,
    with_quadric,
)
from .results import Candidate, GraspQuality
from .score import grasp_quality, ranking_key
from .settings import PlanSettings

if TYPE_CHECKING:
    from ..segmentation import Segment

__all__ = ["MIN_SEEN_FRACTION", "Evaluation", "PadPlacement", "collide", "evaluate",
           "geometric_filter", "place_pads", "rank", "region_of", "score"]

MIN_SEEN_FRACTION = 0.5
"""A contact whose patch has less than this fraction of its load on observed surface is
flagged ``"unseen_contact"``."""


@dataclass
class Evaluation:
    """What the stages of one plan share: the inputs, the collider (built on first use)
    and the seconds spent per stage."""

    surface: Surface
    segments: list
    gripper: Gripper
    settings: PlanSettings
    props: ObjectProperties
    support: np.ndarray | None = None
    timings: dict = field(default_factory=lambda: {"patches": 0.0, "collision": 0.0,
                                                   "quality": 0.0})
    _collider: Collider | None = None
    _face_bounds: FaceBounds | None = None

    @property
    def seam(self) -> float:
        return self.settings.seam(self.gripper.press_depth)

    @property
    def face_bounds(self) -> FaceBounds | None:
        """The contact mesh's face bounds (built on first use; None without a mesh, or
        for a mesh small enough not to be cropped, see :data:`pads.CROP_FACES`)."""
        mesh = self.surface.contact_mesh
        if mesh is not None and len(mesh.faces) <= CROP_FACES:
            return None
        if mesh is not None and (self._face_bounds is None or self._face_bounds.mesh
                                 is not mesh):
            self._face_bounds = FaceBounds(mesh)
        return self._face_bounds if mesh is not None else None

    @property
    def collider(self) -> Collider:
        if self._collider is None:
            t0 = time.perf_counter()
            self._collider = self.surface.collider()
            self.timings["collision"] += time.perf_counter() - t0
        return self._collider


@dataclass(frozen=True)
class PadPlacement:
    """The pads of a group placed on the surface, or why they could not be.

    ``faces`` are the signed distances along the first posture's closing direction from
    its centre to the pressed pad faces (finger 1, finger 2), m; None when no pad touched.
    """

    contacts: tuple
    faces: np.ndarray | None
    opening: float | None
    status: str
    reason: str


def _candidate(index: int, posture: Posture, status: str, reason: str, **fields) -> Candidate:
    return Candidate(index=index, rank=None, segment_id=posture.segment_id,
                     surface=posture.surface, status=status, reason=reason,
                     position=fields.pop("position", posture.position.copy()),
                     approach=posture.approach.copy(), closing=posture.closing.copy(),
                     height=float(posture.height),
                     opening=float(fields.pop("opening", posture.opening)),
                     curvatures=posture.curvatures, partner_id=posture.partner_id,
                     posture=posture, **fields)


def geometric_filter(postures: Sequence[Posture], members: Iterable[int],
                     gripper: Gripper) -> tuple[list, list]:
    """``too_sharp`` judged on the quadric alone (how wide the object is where the pads
    land is the surface's business: :func:`place_pads`).

    Returns ``(rejected, pending)``: ``(index, Candidate)`` pairs, and the indices that
    pass on to the pads.
    """
    limit = 1.0 / gripper.min_contact_radius
    rejected, pending = [], []
    for index in members:
        p = postures[index]
        curvature = float(np.max(p.curvatures))
        if curvature <= limit:
            pending.append(index)
            continue
        reason = (f"the contact's radius of curvature is {1e3 / curvature:.3g} mm; the pads "
                  f"need at least min_contact_radius = {gripper.min_contact_radius * 1e3:.3g} "
                  f"mm")
        rejected.append((index, _candidate(index, p, "too_sharp", reason,
                                           contacts=planned_contacts(p, gripper))))
    return rejected, pending


def place_pads(ev: Evaluation, segment: Segment | None, first: Posture) -> PadPlacement:
    """Slide both pads of ``first`` onto the surface and press them (the patches);
    ``segment`` None for a posture on no region (the surface must have a contact mesh)."""
    g = ev.gripper
    t0 = time.perf_counter()
    segments = _pad_segments(ev, segment, first)
    bounds = ev.face_bounds
    contacts = tuple(surface_contact(ev.surface, own, first, pad, g, ev.settings.resolution,
                                     bounds)
                     for own, pad in zip(segments, initial_pads(first, g), strict=True))
    ev.timings["patches"] += time.perf_counter() - t0
    if not all(ct.in_contact for ct in contacts):
        missing = [i + 1 for i, ct in enumerate(contacts) if not ct.in_contact]
        return PadPlacement(contacts, None, None, "no_contact",
                            f"pad {' and '.join(map(str, missing))} meets no surface of the "
                            f"object")
    slide = [float(ct.slide_offset or 0.0) for ct in contacts]  # set once in contact
    touch = np.array([first.half_width - slide[0], -first.half_width + slide[1]])
    opening = float(touch[0] - touch[1])
    faces = touch + np.array([-g.press_depth, g.press_depth])
    if opening > g.max_opening:
        return PadPlacement(contacts, faces, opening, "too_wide",
                            f"the pads touch the surface {opening * 1e3:.3g} mm apart; the "
                            f"gripper opens {g.max_opening * 1e3:.3g} mm")
    return PadPlacement(contacts, faces, opening, "ok", "")


def collide(ev: Evaluation, segment: Segment | None, first: Posture, placement: PadPlacement,
            approach_sign: float) -> tuple[CollisionReport, list]:
    """The gripper's bodies in the pressed pose against the surface (one approach sign)."""
    t0 = time.perf_counter()
    boxes = gripper_boxes(ev.gripper, first.position, approach_sign * first.approach,
                          first.closing, placement.faces)
    report = check_gripper(ev.collider, boxes, ev.gripper.press_depth, ev.seam, ev.support)
    ev.timings["collision"] += time.perf_counter() - t0
    return report, boxes


def _pad_segments(ev: Evaluation, segment: Segment | None, first: Posture) -> tuple:
    """Each pad's region: a plane pair's second pad presses its own face."""
    return (segment, segment if first.partner_id is None else ev.segments[first.partner_id])


def add_quadric(ev: Evaluation, segment: Segment, first: Posture,
                placement: PadPlacement) -> PadPlacement:
    """The placement with each contact's quadric patch (for the grasps that are scored)."""
    t0 = time.perf_counter()
    contacts = tuple(with_quadric(ev.surface, own, first, contact, ev.gripper,
                                  ev.settings.resolution)
                     for own, contact in zip(_pad_segments(ev, segment, first),
                                             placement.contacts, strict=True))
    ev.timings["patches"] += time.perf_counter() - t0
    return dataclasses.replace(placement, contacts=contacts)


def score(ev: Evaluation, placement: PadPlacement) -> GraspQuality:
    """The grasp's quality values (see :mod:`softgrasp.planner.score`)."""
    t0 = time.perf_counter()
    quality = grasp_quality(placement.contacts, ev.props, ev.gripper.mu, ev.settings)
    ev.timings["quality"] += time.perf_counter() - t0
    return quality


def _collision_reason(parts: tuple, element_name: str) -> str:
    bodies = [p for p in parts if p != "support"]
    said = []
    if bodies:
        said.append(f"{', '.join(bodies)} {'meets' if len(bodies) == 1 else 'meet'} the "
                    f"object's {element_name} beyond the pads' press")
    if "support" in parts:
        said.append("the gripper passes below the support plane")
    return "; ".join(said)


def _swap_finger(name: str) -> str:
    return {"pad1": "pad2", "pad2": "pad1", "finger1": "finger2",
            "finger2": "finger1"}.get(name, name)


def _placed(ev: Evaluation, index: int, posture: Posture, first: Posture,
            placement: PadPlacement, status: str, reason: str, parts: tuple = (),
            quality: GraspQuality | None = None) -> Candidate:
    """A candidate from its group's shared pads (swapped when its closing is reversed)."""
    c = first.closing
    flipped = posture.closing @ c < 0
    contacts = tuple(reversed(placement.contacts)) if flipped else placement.contacts
    fields: dict = {}
    if placement.faces is not None:
        fields["position"] = first.position + 0.5 * float(np.sum(placement.faces)) * c
        fields["opening"] = placement.opening
        own_faces = -placement.faces[::-1] if flipped else placement.faces
        fields["boxes"] = gripper_boxes(ev.gripper, first.position, posture.approach,
                                        posture.closing, own_faces)
    unseen = any(ct.seen_fraction is not None and ct.seen_fraction < MIN_SEEN_FRACTION
                 for ct in contacts)
    return _candidate(index, posture, status, reason, contacts=contacts,
                      collision_parts=parts, quality=quality,
                      flags=("unseen_contact",) if unseen else (), **fields)


def region_of(ev: Evaluation, posture: Posture) -> Segment | None:
    """The region a posture was generated on; None for ``segment_id < 0`` (postures on no
    region, such as :mod:`softgrasp.planner.antipodal`'s: their pads press the contact
    mesh and they get no quadric patch)."""
    return ev.segments[posture.segment_id] if posture.segment_id >= 0 else None


def _evaluate_group(ev: Evaluation, postures, members) -> list:
    results, pending = geometric_filter(postures, members, ev.gripper)
    if not pending:
        return results
    first = postures[members[0]]
    segment = region_of(ev, first)
    placement = place_pads(ev, segment, first)
    if placement.status != "ok":
        return results + [(i, _placed(ev, i, postures[i], first, placement,
                                      placement.status, placement.reason))
                          for i in pending]
    reports: dict = {}
    quality, scored = None, placement
    for index in pending:
        p = postures[index]
        sign = 1.0 if p.approach @ first.approach > 0 else -1.0
        if sign not in reports:
            reports[sign] = collide(ev, segment, first, placement, sign)[0]
        report = reports[sign]
        if report.collided:
            parts = report.parts
            if p.closing @ first.closing < 0:  # the fingers swap
                parts = tuple(_swap_finger(n) for n in parts)
            reason = _collision_reason(parts, ev.collider.element_name)
            results.append((index, _placed(ev, index, p, first, placement, "collision",
                                           reason, parts)))
            continue
        if quality is None:
            # A posture on no region has no quadric patch beside the surface's.
            scored = placement if segment is None else add_quadric(ev, segment, first,
                                                                   placement)
            quality = score(ev, scored)
        results.append((index, _placed(ev, index, p, first, scored, "ok", "evaluated",
                                       quality=quality)))
    return results


def evaluate(ev: Evaluation, postures: Sequence[Posture], progress: bool = False) -> list:
    """Every posture's candidate, in generation order (see the module docstring)."""
    groups: dict = {}
    for index, posture in enumerate(postures):
        groups.setdefault(posture.geometry_key, []).append(index)
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=len(postures), desc="evaluating grasps", unit="grasp", leave=False)
    out: list = [None] * len(postures)
    for members in groups.values():
        for index, candidate in _evaluate_group(ev, postures, members):
            out[index] = candidate
        if bar is not None:
            bar.update(len(members))
    if bar is not None:
        bar.close()
    return out


def rank(candidates: Sequence[Candidate],
         key: Callable[[Candidate], Any] = ranking_key) -> tuple[list, list]:
    """Rank the ``ok`` candidates (best first: smallest ``key``, by default
    :func:`softgrasp.planner.score.ranking_key`).

    Returns ``(candidates, ranked)``: every candidate in generation order with its rank
    set, and the ranked ones.
    """
    ok = sorted((c for c in candidates if c.status == "ok"), key=key)
    rank_of = {c.index: r for r, c in enumerate(ok, start=1)}
    candidates = [dataclasses.replace(c, rank=rank_of.get(c.index)) for c in candidates]
    return candidates, [candidates[c.index] for c in ok]
