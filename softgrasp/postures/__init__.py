"""Grasp posture candidates (paper Sec. V): on quadric regions, and on pairs of flat faces.

- :mod:`~softgrasp.postures.quadrics` -- the paper's postures on ellipsoids and elliptic
  cylinders, and :class:`Posture` itself;
- :mod:`~softgrasp.postures.plane_pairs` -- postures across two planar regions that face
  away from each other (a box's opposite sides), in the spirit of Sec. V.
"""

from .plane_pairs import PlaneFace, plane_faces, plane_pair_postures
from .quadrics import ANTIPODAL, GRASPABLE_TYPES, Posture, generate_postures, postures_for_segment

__all__ = ["ANTIPODAL", "GRASPABLE_TYPES", "PlaneFace", "Posture", "drop_repeats",
           "generate_postures", "plane_faces", "plane_pair_postures", "postures_for_segment"]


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
    # The kept postures' fields as arrays, so each new posture is compared with all of
    # them at once (the pairwise Python loop was quadratic in interpreted calls).
    count = len(postures)
    surfaces = np.empty(count, dtype=object)
    positions, approaches, closings = (np.empty((count, 3)) for _ in range(3))
    for p in postures:
        n = len(kept)
        if n:
            near = ((surfaces[:n] == p.surface)
                    & (np.linalg.norm(positions[:n] - p.position, axis=1) < distance)
                    & (approaches[:n] @ p.approach > cosine))
            if near.any():
                lines = closings[:n][near] @ p.closing
                if np.any((lines if pad_swaps else np.abs(lines)) > cosine):
                    continue
        surfaces[n], positions[n], approaches[n], closings[n] = (p.surface, p.position,
                                                                 p.approach, p.closing)
        kept.append(p)
    return kept
