"""Winkler soft-contact mechanics: eccentricity closed forms and the flat-pad patch model.

Pipeline stage: after segmentation (quadric regions), before grasp postures and quality.
Everything is in SI units (metres); see the submodules for the models.
"""

from softgrasp.contact.eccentricity import (
    ELLIPSE_MODELS,
    eccentricity_ellipse,
    eccentricity_polygon,
    eccentricity_rectangle,
    eccentricity_strip,
)
from softgrasp.contact.gap import INTERIOR_CHOICES, MeshGap, QuadricGap
from softgrasp.contact.pad import Pad
from softgrasp.contact.patch import (
    DEFAULT_DEPTH,
    ContactPatch,
    contact_patch,
    mesh_contact_patch,
    quadric_contact_patch,
)

__all__ = [
    "DEFAULT_DEPTH",
    "ELLIPSE_MODELS",
    "INTERIOR_CHOICES",
    "ContactPatch",
    "MeshGap",
    "Pad",
    "QuadricGap",
    "contact_patch",
    "eccentricity_ellipse",
    "eccentricity_polygon",
    "eccentricity_rectangle",
    "eccentricity_strip",
    "mesh_contact_patch",
    "quadric_contact_patch",
]
