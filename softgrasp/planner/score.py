"""The quality of a two-pad grasp: conic programs on the soft contacts (paper Sec. VII).

With the centre of mass and ``torque_scale`` = the largest distance from it to a surface
point (GraspIt!'s convention), the values are

* ``epsilon``: Ferrari-Canny (L1) on the exact soft cones with the measured ``en``,
  certified bounds (:func:`softgrasp.quality.wrench_ball`);
* ``epsilon_ciocarlie``: the same with ``en_ciocarlie``;
* ``epsilon_point``: hard point contacts (zero for two fingers: torsion about the closing
  axis is free);
* ``epsilon_fc``: the polyhedral Ferrari-Canny value with soft cones linearized by 20
  boundary points (GraspIt!'s count) as in the paper's Fig. 10;
* ``min_grip_force``: the least pad force (N) that holds the object's weight
  (``density · volume · g`` along ``gravity``) with soft contacts and the measured ``en``.
  The pad normals are exactly opposite, so equilibrium along them forces equal normal
  forces and minimising the larger one is the grip-force problem.

Epsilon is a wrench radius per unit total normal force (forces in N, torques divided by
``torque_scale``), hence dimensionless.

"The measured ``en``" and each contact's point (its centre of pressure) come from the patch
``settings.contact_model`` names (:func:`quality_contacts`): the Winkler patch on the real
surface (``"mesh"``, the default) or the fitted quadric's (``"quadric"``, the paper's closed
forms); ``en_ciocarlie`` is then that patch's area-only value. The contact normal is the
pad normal in both.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..quality import Contact, EpsilonResult, ferrari_canny, min_effort, wrench_ball
from ..surface import ObjectProperties
from .results import GraspQuality
from .settings import CONTACT_MODELS, FC_EDGES, STANDARD_GRAVITY, PlanSettings

__all__ = ["QualityContact", "grasp_quality", "quality_contacts", "ranking_key"]


@dataclass(frozen=True)
class QualityContact:
    """What the quality programs read of one contact (SI): its point (centre of
    pressure), normal (into the object), ``en`` and area-only ``en_ciocarlie``."""

    point: np.ndarray
    normal: np.ndarray
    en: float
    en_ciocarlie: float


def quality_contacts(contacts: Sequence[Any], contact_model: str) -> list:
    """Each contact's :class:`QualityContact` under ``contact_model``: ``"mesh"`` reads the
    contact's own patch (``point``, ``en``, ``en_ciocarlie``), ``"quadric"`` its fitted
    quadric's (``contact.quadric``), with the same pad normal."""
    if contact_model == "mesh":
        return [QualityContact(c.point, c.normal, c.en, c.en_ciocarlie) for c in contacts]
    if contact_model != "quadric":
        raise ValueError(f"contact_model: unknown value {contact_model!r}; expected one of "
                         f"{list(CONTACT_MODELS)}")
    out = []
    for c in contacts:
        q = c.quadric
        if q is None or q.point is None:
            raise ValueError("contact_model 'quadric': a contact has no quadric patch "
                             "(plan it again to compute one)")
        out.append(QualityContact(q.point, c.normal, q.en, q.en_ciocarlie))
    return out


def grasp_quality(contacts: Sequence[Any], props: ObjectProperties, mu: float,
                  settings: PlanSettings) -> GraspQuality:
    """The quality values of a two-pad grasp (see the module docstring)."""
    com, scale = props.center_of_mass, props.torque_scale
    contacts = quality_contacts(contacts, settings.contact_model)

    def ball(ens, model) -> EpsilonResult:
        chosen = [Contact(c.point, c.normal, mu, en, model)
                  for c, en in zip(contacts, ens, strict=True)]
        return wrench_ball(chosen, com, scale, norm="L1", tol=settings.epsilon_tol,
                           max_iterations=settings.epsilon_iterations)

    soft = [Contact(c.point, c.normal, mu, c.en, "soft") for c in contacts]
    weight = props.mass * STANDARD_GRAVITY * np.asarray(settings.gravity, dtype=float)
    return GraspQuality(
        epsilon=ball([c.en for c in contacts], "soft"),
        epsilon_ciocarlie=ball([c.en_ciocarlie for c in contacts], "soft"),
        epsilon_point=ball([0.0, 0.0], "hard"),
        epsilon_fc=ferrari_canny(soft, com, scale, norm="L1", edges=FC_EDGES),
        min_grip_force=min_effort(soft, np.r_[weight, 0.0, 0.0, 0.0], com,
                                  objective="max_normal"),
    )


TIE_DIGITS = 9
"""Significant digits to which qualities are compared when ranking: the solvers return
them to about 1e-9, so grasps equal to that precision (mirror-image twins on a symmetric
object) are ties, ordered by generation, and not by rounding noise."""


def _compared(value: float) -> float:
    # NaN (a solver error, a polyhedral hull qhull could not build) would make the order
    # depend on the input order; an unknown value ranks below every known one instead.
    if math.isnan(value):
        return -math.inf
    return float(f"{value:.{TIE_DIGITS}g}")


def ranking_key(candidate: Any) -> tuple:
    """Sort key of ``ok`` candidates: largest epsilon first, then largest polyhedral
    epsilon (each to :data:`TIE_DIGITS` significant digits; NaN last), then generation
    order."""
    q = candidate.quality
    return (-_compared(float(q.epsilon.value)), -_compared(float(q.epsilon_fc.value)),
            candidate.index)
