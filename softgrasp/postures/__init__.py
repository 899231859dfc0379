"""Grasp posture candidates (paper Sec. V): on quadric regions, and on pairs of flat faces.

- :mod:`~softgrasp.postures.quadrics` -- the paper's postures on ellipsoids and elliptic
  cylinders, and :class:`Posture` itself;
- :mod:`~softgrasp.postures.plane_pairs` -- postures across two planar regions that face
  away from each other (a box's opposite sides), in the spirit of Sec. V.
"""

from .plane_pairs import PlaneFace, plane_faces, plane_pair_postures
from .quadrics import GRASPABLE_TYPES, Posture, generate_postures, postures_for_segment

__all__ = ["GRASPABLE_TYPES", "PlaneFace", "Posture", "generate_postures", "plane_faces",
           "plane_pair_postures", "postures_for_segment"]
