"""Names of the surface types a region can be (the canonical forms of paper Eq. 11).

Shared by the quadric fit, which assigns them, and by every later stage that asks what a
region is; a module of its own so that the surface layer, below the fit, can read them.
"""

from __future__ import annotations

__all__ = ["ELLIPSOID", "ELLIPTIC_CYLINDER", "GRASPABLE_TYPES", "PLANE_TYPE", "SHAPE_TYPES"]

ELLIPSOID = "ellipsoid"
ELLIPTIC_CYLINDER = "elliptic_cylinder"
PLANE_TYPE = "plane"
GRASPABLE_TYPES = (ELLIPSOID, ELLIPTIC_CYLINDER)
"""The types that have grasp postures (paper Sec. V)."""
SHAPE_TYPES = (ELLIPSOID, ELLIPTIC_CYLINDER, PLANE_TYPE, "hyperboloid_of_one_sheet",
               "hyperboloid_of_two_sheets", "cone", "elliptic_paraboloid",
               "hyperbolic_paraboloid", "hyperbolic_cylinder", "parabolic_cylinder",
               "imaginary", "degenerate")
