"""Grasp quality with soft contacts: conic programs on the exact friction cones.

Pipeline stage: after contact mechanics (which gives each pad's eccentricity ``en``) and grasp
postures; before the planner. Units are SI (m, N, N·m).

- :class:`Contact`: position, pushing normal (into the object), ``mu``, ``en``, model.
- :func:`min_effort`: least normal force resisting an external wrench (one SOCP).
- :func:`wrench_ball`: Ferrari–Canny epsilon on the exact cones with certified bounds
  (two soft contacts: closed-form facets of an inscribed polytope, ``method="facet_pairs"``;
  any grasp: 6-D qhull refinement, ``method="qhull"``).
- :func:`ferrari_canny`: the classical polyhedral epsilon (linearized cones, qhull).
- :func:`point_contact_epsilon`: the baseline's epsilon of hard point contacts in the
  wrench subspace they span (5-D for two fingers, where the 6-D value is always 0).

All three take a wrench centre that may be far from the contacts, and any scale: badly
conditioned frames are solved at the contacts' centroid and mapped back exactly
(:mod:`softgrasp.quality.conditioning`).
"""

from softgrasp.quality.contact import CONTACT_MODELS, Contact, unit_wrench_sets, wrench_maps
from softgrasp.quality.effort import OBJECTIVES, EffortResult, min_effort
from softgrasp.quality.epsilon import METHODS, NORMS, EpsilonResult, wrench_ball
from softgrasp.quality.point_pair import PointEpsilon, point_contact_epsilon
from softgrasp.quality.polyhedral import PolyhedralResult, ferrari_canny

__all__ = [
    "CONTACT_MODELS",
    "METHODS",
    "NORMS",
    "OBJECTIVES",
    "Contact",
    "EffortResult",
    "EpsilonResult",
    "PointEpsilon",
    "PolyhedralResult",
    "ferrari_canny",
    "min_effort",
    "point_contact_epsilon",
    "unit_wrench_sets",
    "wrench_ball",
    "wrench_maps",
]
