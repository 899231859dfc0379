"""Winkler soft-contact mechanics: eccentricity closed forms and the flat-pad patch model."""

from softgrasp.contact.eccentricity import (
    ELLIPSE_MODELS,
    eccentricity_ellipse,
    eccentricity_strip,
)

__all__ = ["ELLIPSE_MODELS", "eccentricity_ellipse", "eccentricity_strip"]
