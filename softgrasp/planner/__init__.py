"""The grasp planner, as a pipeline of plain stages (paper Sec. III-VII).

- :mod:`~softgrasp.planner.settings` -- :class:`PlanSettings`, declared once (SI)
- :mod:`~softgrasp.planner.results` -- candidates, contacts, quality, the plan
- :mod:`~softgrasp.planner.pads` -- pads placed on the surface, their patches
- :mod:`~softgrasp.planner.collide` -- the collision rule
- :mod:`~softgrasp.planner.score` -- the quality programs of a two-pad grasp
- :mod:`~softgrasp.planner.stages` -- filter, place, collide, score, rank
- :mod:`~softgrasp.planner.plan` -- :func:`plan`, the stages in order
- :mod:`~softgrasp.planner.antipodal` -- the antipodal baseline (sampled point pairs)
  through the same stages, ranked by the point-contact epsilon
"""

from ..surface import ObjectProperties
from .collide import CollisionReport, check_gripper
from .pads import initial_pads, quadric_contact, surface_contact
from .plan import plan, select_targets
from .results import STATUSES, Candidate, ContactResult, GraspQuality, PlanResult, QuadricContact
from .score import grasp_quality
from .settings import CONTACT_MODELS, FC_EDGES, STANDARD_GRAVITY, WATER_DENSITY, PlanSettings
from .stages import MIN_SEEN_FRACTION

__all__ = [
    "CONTACT_MODELS",
    "FC_EDGES",
    "MIN_SEEN_FRACTION",
    "STANDARD_GRAVITY",
    "STATUSES",
    "WATER_DENSITY",
    "Candidate",
    "CollisionReport",
    "ContactResult",
    "GraspQuality",
    "ObjectProperties",
    "PlanResult",
    "PlanSettings",
    "QuadricContact",
    "check_gripper",
    "grasp_quality",
    "initial_pads",
    "plan",
    "quadric_contact",
    "select_targets",
    "surface_contact",
]
