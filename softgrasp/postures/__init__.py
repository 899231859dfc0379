"""Grasp posture candidates (paper Sec. V): on quadric regions, and on pairs of flat faces.

- :mod:`~softgrasp.postures.quadrics` -- the paper's postures on ellipsoids and elliptic
  cylinders, and :class:`Posture` itself;
- :mod:`~softgrasp.postures.plane_pairs` -- postures across two planar regions that face
  away from each other (a box's opposite sides), in the spirit of Sec. V.
"""

from .plane_pairs import PlaneFace, plane_faces, plane_pair_postures
from .quadrics import GRASPABLE_TYPES, Posture, generate_postures, postures_for_segment

__all__ = ["GRASPABLE_TYPES", "PlaneFace", "Posture", "drop_repeats", "generate_postures",
           "plane_faces", "plane_pair_postures", "postures_for_segment"]


def drop_repeats(postures: list, distance: float, angle_deg: float = 10.0,
                 pad_swaps: bool = False) -> list:
    """The postures in order, without those that repeat an earlier one: the same kind of
    surface, centres within ``distance`` (m), approach directions and closing lines within
    ``angle_deg`` (the finger swap is no change, unless ``pad_swaps`` asks for both).
    Regions of several hierarchy levels often give the same grasp; the first (finest) is
    kept."""
    import numpy as np

    cosine = float(np.cos(np.radians(angle_deg)))
    kept: list = []
    for p in postures:
        if not any(q.surface == p.surface and np.linalg.norm(q.position - p.position) < distance
                   and q.approach @ p.approach > cosine
                   and (q.closing @ p.closing if pad_swaps else abs(q.closing @ p.closing))
                   > cosine for q in kept):
            kept.append(p)
    return kept
